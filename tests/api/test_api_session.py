"""The page's session websocket (/ws/session), the scene read-back and the viser relay, through a TestClient.

Expectations come from the contract (problem details, locations), from the REST API answering the same
question (/api/evaluate, /api/robots/{id}) and from closed forms (the 6R wrist distance tan θ5).
"""

from __future__ import annotations

import json
import math
import re
import threading
from typing import Any

import msgspec
import numpy as np
import pytest
import viser
from starlette.websockets import WebSocketDisconnect

from app.model import load_robot
from app.numeric.evaluate import evaluate

from .support import assert_same_answer, open_client

RECEIVE_TIMEOUT = 10.0
BANNER_TIMEOUT = 90.0  # the 6R kinematics derivation runs cold in a worker process (~1–2 s, more on a busy machine)


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    with open_client(tmp_path_factory.mktemp("session") / "cache") as c:
        yield c


def receive(ws, timeout: float = RECEIVE_TIMEOUT) -> dict[str, Any]:
    """The next message, or fail after ``timeout`` seconds (the TestClient's receive has no timeout)."""
    box: dict[str, Any] = {}

    def run():
        try:
            box["message"] = ws.receive_json()
        except BaseException as error:  # noqa: BLE001 - reported below
            box["error"] = error

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(timeout)
    if "error" in box:
        raise box["error"]
    if "message" not in box:
        raise AssertionError(f"no message within {timeout} s")
    return box["message"]


def receive_until(ws, predicate, timeout: float = RECEIVE_TIMEOUT, limit: int = 50) -> list[dict]:
    """Messages up to and including the first one for which predicate holds."""
    seen = []
    for _ in range(limit):
        message = receive(ws, timeout)
        seen.append(message)
        if predicate(message):
            return seen
    raise AssertionError(f"no matching message in {seen}")


def is_push(message: dict) -> bool:
    """A message the server sends on its own: the viewer's state, the banner refreshed once the derivation is
    known (``seq`` None, or ``refresh`` true with the last state's seq), or the IK solutions refreshed then."""
    if message["type"] == "ik_solutions":
        return bool(message.get("refresh"))
    return message["type"] == "viewer" or (message["type"] == "numbers" and (message.get("seq") is None or bool(message.get("refresh"))))


def reply_to(ws, timeout: float = RECEIVE_TIMEOUT) -> dict:
    """The next message that answers one of ours (pushes skipped)."""
    return receive_until(ws, lambda m: not is_push(m), timeout)[-1]


def send(ws, message: dict | str) -> None:
    ws.send_text(message if isinstance(message, str) else json.dumps(message))


def hello(ws) -> dict:
    message = receive(ws)
    assert message["type"] == "hello"
    return message


def set_robot(ws, robot, request=1) -> dict:
    send(ws, {"type": "robot", "request": request, "robot": robot})
    reply = receive_until(ws, lambda m: m["type"] in ("robot", "problem"))[-1]
    return reply


def state(ws, q, seq=1, **extra) -> dict:
    send(ws, {"type": "state", "seq": seq, "q": q, **extra})
    return receive_until(ws, lambda m: m["type"] == "problem" or (m["type"] == "numbers" and m.get("seq") == seq and not m.get("refresh")))[-1]


def assert_problem(message: dict, status: int, loc: list | None = None) -> dict:
    assert message["type"] == "problem", message
    problem = message["problem"]
    assert set(problem) >= {"type", "title", "status", "detail", "errors"}
    assert problem["status"] == status, problem
    assert isinstance(problem["detail"], str) and problem["detail"]
    assert all(isinstance(e["loc"], list) and isinstance(e["msg"], str) and e["msg"] for e in problem["errors"])
    if loc is not None:
        assert loc in [e["loc"] for e in problem["errors"]], problem
    return problem


def assert_alive(ws, robot_dof: int = 2) -> None:
    """The session still answers: a valid state gets its numbers."""
    reply = state(ws, [0.1] * robot_dof, seq="alive")
    assert reply["type"] == "numbers" and reply["seq"] == "alive"


# --------------------------------------------------------------------------------------------
# hello, robot
# --------------------------------------------------------------------------------------------


def test_hello_names_the_session_and_the_viewer(client):
    with client.websocket_connect("/ws/session") as ws:
        message = hello(ws)
        assert set(message) == {"type", "sid", "viewer_path", "viewer_socket"}
        assert re.fullmatch(r"[0-9a-f]{32}", message["sid"])
        assert message["viewer_path"] == "/viser/"
        assert message["viewer_socket"] == f"/viser-ws/{message['sid']}"
        scene = client.get(f"/api/sessions/{message['sid']}/scene")
        assert scene.status_code == 200
        assert scene.json()["connected"] is False and scene.json()["robot"] is None
    # the session ends with its websocket
    assert client.get(f"/api/sessions/{message['sid']}/scene").status_code == 404


def test_two_sockets_get_two_sessions(client):
    with client.websocket_connect("/ws/session") as a, client.websocket_connect("/ws/session") as b:
        assert hello(a)["sid"] != hello(b)["sid"]


@pytest.mark.parametrize("robot_id", ["planar-2r", "stanford", "scara", "cartesian-3p"])
def test_robot_by_id(client, robot_id):
    spec = client.get(f"/api/robots/{robot_id}").json()
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        reply = set_robot(ws, robot_id, request="r-1")
        assert reply["type"] == "robot" and reply["request"] == "r-1"
        info = reply["robot"]
        assert info["name"] == spec["name"] and info["convention"] == spec["convention"]
        assert info["dof"] == len(spec["joints"])
        assert [j["type"] for j in info["joints"]] == [j["type"] for j in spec["joints"]]
        assert [j["name"] for j in info["joints"]] == [j.get("q", f"q{i}") for i, j in enumerate(spec["joints"], start=1)]
        for joint, given in zip(info["joints"], spec["joints"]):
            expected = given.get("limits") or ([-math.pi, math.pi] if given["type"] == "R" else [0.0, 1.0])
            assert joint["limits"] == pytest.approx(expected)
        assert info["has_dynamics"] == bool(spec.get("links"))
        for name, value in spec.get("parameters", {}).items():
            assert info["parameters"][name] == pytest.approx(value)


INLINE = {
    "name": "inline RP", "convention": "modified",
    "joints": [
        {"type": "R", "q": "t", "a": "0", "alpha": "0", "d": "h", "theta": "t", "limits": [-1.0, 2.0]},
        {"type": "P", "q": "s", "a": "0.2", "alpha": "pi/2", "d": "s", "theta": "0", "limits": [0.1, 0.6]},
    ],
    "parameters": {"h": 0.3},
}


def test_robot_by_inline_spec_and_its_numbers(client):
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        reply = set_robot(ws, INLINE)
        info = reply["robot"]
        assert info["name"] == "inline RP" and info["dof"] == 2 and info["convention"] == "modified"
        assert [(j["name"], j["type"], j["limits"]) for j in info["joints"]] == [("t", "R", [-1.0, 2.0]), ("s", "P", [0.1, 0.6])]
        assert info["has_dynamics"] is False and info["parameters"]["h"] == 0.3  # (and the default g)
        numbers = state(ws, [0.5, 0.4])["numbers"]
        # by hand: Rz(t) Tz(h), then Rx(π/2) Tx(0.2) Tz(s): o2 = (0.2 cos t, 0.2 sin t, h) + s · (R_z(t) R_x(π/2) e_z)
        t, s = 0.5, 0.4
        expected = np.array([0.2 * math.cos(t) + s * math.sin(t), 0.2 * math.sin(t) - s * math.cos(t), 0.3])
        np.testing.assert_allclose(np.array(numbers["T"])[:3, 3], expected, atol=1e-12)


def test_a_bad_cell_is_a_located_problem(client):
    spec = client.get("/api/robots/planar-2r").json()
    spec["joints"][1]["theta"] = "frobnicate(q2)"
    rest = client.post("/api/evaluate", json={"robot": spec, "q": [0.0, 0.0]})
    assert rest.status_code == 422
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        reply = set_robot(ws, spec, request=41)
        assert reply["request"] == 41
        problem = assert_problem(reply, 422, ["joints", 1, "theta"])
        assert problem["errors"] == rest.json()["errors"]
        assert "frobnicate" in json.dumps(problem["errors"])
        # the session is still usable: a good robot next
        assert set_robot(ws, "planar-2r")["type"] == "robot"
        assert_alive(ws)


@pytest.mark.parametrize("robot", [7, None, ["planar-2r"]])
def test_robot_of_the_wrong_kind_is_a_problem(client, robot):
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        assert_problem(set_robot(ws, robot), 422, ["robot"])


def test_unknown_robot_id_is_404(client):
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        assert_problem(set_robot(ws, "no-such-robot"), 404)


# --------------------------------------------------------------------------------------------
# state
# --------------------------------------------------------------------------------------------

BAD_STATES = [
    ({"q": [0.1]}, ["q"]),
    ({"q": [0.1, 0.2, 0.3]}, ["q"]),
    ({"q": [0.1, True]}, ["q", 1]),
    ({"q": [0.1, "0.2"]}, ["q", 1]),
    ({"q": [0.1, None]}, ["q", 1]),
    ({"q": "0.1,0.2"}, ["q"]),
    ({}, ["q"]),
    ({"q": [0.1, 0.2], "qd": [1.0]}, ["qd"]),
    ({"q": [0.1, 0.2], "qdd": [0.0, False]}, ["qdd", 1]),
]


@pytest.mark.parametrize("fields, loc", BAD_STATES)
def test_bad_states_are_located_422_problems(client, fields, loc):
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        set_robot(ws, "planar-2r")
        send(ws, {"type": "state", "seq": 9, **fields})
        reply = reply_to(ws)
        assert reply["request"] == 9
        assert_problem(reply, 422, loc)
        assert_alive(ws)


@pytest.mark.parametrize("text, loc", [
    ('{"type": "state", "seq": 3, "q": [0.1, 1e999]}', ["q", 1]),
    ('{"type": "state", "seq": 3, "q": [-1e999, 0.2]}', ["q", 0]),
    ('{"type": "state", "seq": 3, "q": [0.1, 0.2], "qd": [0.0, 1e400]}', ["qd", 1]),
])
def test_non_finite_values_are_located_422_problems(client, text, loc):
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        set_robot(ws, "planar-2r")
        send(ws, text)
        reply = reply_to(ws)
        assert_problem(reply, 422, loc)
        assert reply["request"] == 3
        assert_alive(ws)


@pytest.mark.parametrize("constant", ["NaN", "Infinity", "-Infinity"])
def test_nan_literals_are_not_json(client, constant):
    """NaN and Infinity are not JSON (RFC 8259): the message is malformed, 400, and the session goes on."""
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        set_robot(ws, "planar-2r")
        send(ws, f'{{"type": "state", "seq": 4, "q": [0.1, {constant}]}}')
        assert_problem(reply_to(ws), 400, ["body"])
        assert_alive(ws)


def test_state_before_robot_is_a_problem(client):
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        send(ws, {"type": "state", "seq": 1, "q": [0.0, 0.0]})
        reply = receive(ws)
        problem = assert_problem(reply, 409, ["type"])
        assert "robot" in problem["detail"]
        assert reply["request"] == 1


@pytest.mark.parametrize("robot_id, q, qd, qdd", [
    ("planar-2r", [0.3, 1.2], [0.5, -0.2], [1.0, 0.3]),
    ("puma560", [0.1, -0.5, 0.3, 0.4, 0.9, 0.6], None, None),
    ("cartesian-3p", [0.2, 0.5, 0.7], [0.1, 0.0, 0.0], None),
])
def test_numbers_are_the_evaluate_answer(client, robot_id, q, qd, qdd):
    extra = {k: v for k, v in (("qd", qd), ("qdd", qdd)) if v is not None}
    rest = client.post("/api/evaluate", json={"robot": robot_id, "q": q, **extra})
    assert rest.status_code == 200
    direct = evaluate(load_robot(robot_id), q, qd, qdd)
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        set_robot(ws, robot_id)
        reply = state(ws, q, seq=12, **extra)
        assert reply["type"] == "numbers" and reply["seq"] == 12
        assert set(reply) >= {"type", "seq", "numbers", "singularity", "severity"}
        assert_same_answer(reply["numbers"], direct)  # to round-off: either may come from the compiled kernel
        assert_same_answer(reply["numbers"], rest.json())
        assert 0.0 <= reply["severity"] <= 1.0


def test_the_scene_endpoint_reports_the_session_state(client):
    with client.websocket_connect("/ws/session") as ws:
        sid = hello(ws)["sid"]
        set_robot(ws, "stanford")
        q = [0.2, 0.9, 0.7, -0.4, 0.6, 0.1]
        state(ws, q)
        scene = client.get(f"/api/sessions/{sid}/scene").json()
        assert scene["robot"] == "Stanford arm" and scene["q"] == pytest.approx(q)
        assert scene["connected"] is False and scene["frames"] == {}


def test_unknown_session_scene_is_a_404_problem(client):
    response = client.get("/api/sessions/0123456789abcdef0123456789abcdef/scene")
    assert response.status_code == 404
    assert response.headers["content-type"].startswith("application/problem+json")
    body = response.json()
    assert body["status"] == 404 and ["sid"] in [e["loc"] for e in body["errors"]]


def test_the_scene_endpoint_documents_its_404():
    """Regression: the 404 was not in the OpenAPI document (schemathesis: undocumented status code)."""
    from app.main import create_app

    responses = create_app({"warm_builtins": False}).openapi()["paths"]["/api/sessions/{sid}/scene"]["get"]["responses"]
    assert "404" in responses
    assert "application/problem+json" in responses["404"]["content"]


# --------------------------------------------------------------------------------------------
# message framing
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("text", ['{"type": "state", "q": [0, 0]', "not json", "", '{"type": "robot", "robot": "planar-2r",}'])
def test_malformed_json_is_400(client, text):
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        set_robot(ws, "planar-2r")
        send(ws, text)
        assert_problem(reply_to(ws), 400, ["body"])
        assert_alive(ws)


def test_deeply_nested_json_is_400_and_the_session_survives(client):
    """Regression: json.loads raised RecursionError (not a ValueError) and the session socket died."""
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        set_robot(ws, "planar-2r")
        send(ws, "[" * 20000 + "]" * 20000)
        assert_problem(reply_to(ws), 400, ["body"])
        send(ws, '{"type": "state", "seq": 1, "q": ' + "[" * 20000 + "]" * 20000 + "}")
        assert_problem(reply_to(ws), 400, ["body"])
        assert_alive(ws)


@pytest.mark.parametrize("text", ["[1, 2]", '"robot"', "42", "null"])
def test_a_message_that_is_not_an_object_is_422(client, text):
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        send(ws, text)
        assert_problem(receive(ws), 422, ["body"])


@pytest.mark.parametrize("message", [{"type": "teleport"}, {"type": None}, {"robot": "planar-2r"}, {"type": ["robot"]}])
def test_unknown_message_type_is_422(client, message):
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        send(ws, {**message, "request": "x"})
        reply = receive(ws)
        assert_problem(reply, 422, ["type"])
        assert reply["request"] == "x"


def test_an_over_long_message_is_413(client):
    limit = client.app.state.settings.max_body_bytes
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        set_robot(ws, "planar-2r")
        padding = "x" * (limit + 10)
        send(ws, {"type": "state", "seq": 5, "q": [0.0, 0.0], "padding": padding})
        assert_problem(reply_to(ws), 413, ["body"])
        assert_alive(ws)


@pytest.mark.parametrize("text", [
    '{"type": "state", "seq": 1e999, "q": [0.1, 0.2]}',
    '{"type": "robot", "request": -1e999, "robot": "planar-2r"}',
    '{"type": "state", "seq": NaN, "q": [0.1, 0.2]}',
    '{"type": "teleport", "request": Infinity}',
])
def test_a_non_finite_request_id_does_not_silence_the_session(client, text):
    """Regression: the reply echoed seq/request = inf, json.dumps(allow_nan=False) failed in the sender task,
    and no message was ever sent on that socket again."""
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        set_robot(ws, "planar-2r", request=0)
        send(ws, text)
        # the reply (a robot, a problem, or numbers whose seq could not be echoed: None, like a banner refresh)
        reply = receive_until(ws, lambda m: m["type"] in ("robot", "problem", "numbers") and not m.get("refresh"))[-1]
        assert reply.get("seq", reply.get("request")) is None
        assert_alive(ws)


def test_view_messages_get_no_reply(client):
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        set_robot(ws, "planar-2r")
        send(ws, {"type": "view", "frames": False, "ellipsoid": True})
        send(ws, {"type": "state", "seq": "after-view", "q": [0.1, 0.1]})
        reply = reply_to(ws)
        assert reply["type"] == "numbers" and reply["seq"] == "after-view"


# --------------------------------------------------------------------------------------------
# the named singular set arrives once the derivation is known
# --------------------------------------------------------------------------------------------


def test_the_6r_wrist_banner_is_named_after_the_derivation(client):
    """Until the derivation is known the banner is the numeric estimate (factor σ_min); then the named set.

    The derivation runs in a worker; if it is done before the state arrives the state's own reply is named,
    else a second numbers message brings the named banner (seq None, or the state's seq with refresh)."""
    q = [0.3, 0.4, 1.0, 0.5, 0.02, 0.2]
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        set_robot(ws, "articulated-6r-spherical-wrist")
        send(ws, {"type": "state", "seq": 1, "q": q})
        reply = receive_until(ws, lambda m: m["type"] == "numbers" and m["seq"] == 1 and not m.get("refresh"))[-1]
        named = reply
        if not (reply["singularity"] and reply["singularity"]["factor_latex"] == "s_{5}"):
            named = receive_until(ws, is_push, timeout=BANNER_TIMEOUT)[-1]
            assert named["type"] == "numbers" and named["seq"] in (None, 1)
        banner = named["singularity"]
        assert banner["title"] == "wrist singularity"
        assert banner["factor_latex"] == "s_{5}"
        assert banner["distance"] == pytest.approx(math.degrees(math.tan(0.02)), rel=0.01)
        assert banner["distance_unit"] == "°"
        assert named["severity"] == pytest.approx(1 - math.tan(0.02) / math.radians(10), rel=1e-6)
        assert_same_answer(named["numbers"], evaluate(load_robot("articulated-6r-spherical-wrist"), q))
        # later states use the named sets at once
        far = state(ws, [0.3, 0.4, 1.0, 0.5, 1.2, 0.2], seq=2)
        assert far["singularity"] is None
        near = state(ws, [0.3, 0.4, 1.0, 0.5, -0.05, 0.2], seq=3)
        assert near["singularity"]["title"] == "wrist singularity"
        assert near["singularity"]["distance"] == pytest.approx(math.degrees(math.tan(0.05)), rel=0.01)


# --------------------------------------------------------------------------------------------
# the viser relay
# --------------------------------------------------------------------------------------------


def test_relay_with_an_unknown_session_closes_with_4404(client):
    with pytest.raises(WebSocketDisconnect) as closed, client.websocket_connect(
            "/viser-ws/0123456789abcdef0123456789abcdef", subprotocols=[f"viser-v{viser.__version__}"]):
        pass
    assert closed.value.code == 4404


def test_relay_attaches_the_tabs_viewer_through_the_apps_port(client):
    """The browser's viser socket, relayed on the app's port, attaches to its page session (sid upstream)."""
    camera = {"type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0], "position": [2.0, -2.0, 1.5], "fov": 1.0,
              "near": 0.01, "far": 100.0, "image_height": 480, "image_width": 640, "look_at": [0.0, 0.0, 0.0],
              "up_direction": [0.0, 0.0, 1.0]}
    q = [0.4, -0.9]
    with client.websocket_connect("/ws/session") as ws:
        sid = hello(ws)["sid"]
        set_robot(ws, "planar-2r")
        state(ws, q)
        protocol = f"viser-v{viser.__version__}"
        with client.websocket_connect(f"/viser-ws/{sid}", subprotocols=[protocol]) as viewer:
            assert viewer.accepted_subprotocol == protocol
            viewer.send_bytes(msgspec.msgpack.encode(camera))
            connected = receive_until(ws, lambda m: m["type"] == "viewer")[-1]
            assert connected == {"type": "viewer", "connected": True}
            scene = client.get(f"/api/sessions/{sid}/scene").json()
            assert scene["connected"] is True
            frames = evaluate(load_robot("planar-2r"), q)["frames"]
            for k, T in enumerate(frames, start=1):
                np.testing.assert_allclose(scene["frames"][f"frame {k}"]["position"], np.array(T)[:3, 3], atol=1e-9)
            assert isinstance(viewer.receive_bytes(), bytes)  # viser's scene messages come back through the relay
        disconnected = receive_until(ws, lambda m: m["type"] == "viewer")[-1]
        assert disconnected == {"type": "viewer", "connected": False}


def test_a_binary_frame_is_415_and_the_session_survives(client):
    """Regression: receive_text raised KeyError('text') on a binary frame and the session socket died."""
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        set_robot(ws, "planar-2r")
        ws.send_bytes(b"\x00\x01")
        assert_problem(reply_to(ws), 415, ["body"])
        assert_alive(ws)


@pytest.mark.parametrize("field, value", [("position", [1, 2]), ("look_at", [0, "x", 0]), ("up", [0, 0, True]), ("position", "up")])
def test_camera_vectors_are_checked(client, field, value):
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        set_robot(ws, "planar-2r")
        send(ws, json.dumps({"type": "camera", field: value}))
        assert_problem(reply_to(ws), 422, [field])
        assert_alive(ws)


# --------------------------------------------------------------------------------------------
# the reachable workspace in the tab's 3D view
# --------------------------------------------------------------------------------------------


def test_a_workspace_message_samples_the_planar_2r_annulus(client):
    """The reply describes what was drawn; the planar 2R's tool stays within |l1 − l2| ≤ r ≤ l1 + l2 (robot file)."""
    parameters = load_robot("planar-2r").parameters
    l1, l2 = float(parameters["l1"]), float(parameters["l2"])
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        set_robot(ws, "planar-2r")
        send(ws, {"type": "workspace", "samples": 800, "seed": 3})
        reply = reply_to(ws)
        assert reply["type"] == "workspace" and reply["shown"] is True
        assert reply["points"] == reply["samples"] == 800 and reply["seed"] == 3 and reply["colormap"] == "viridis"
        low, high = np.array(reply["bounds"]["min"]), np.array(reply["bounds"]["max"])
        assert np.all(np.abs(low[:2]) <= l1 + l2 + 1e-9) and np.all(np.abs(high[:2]) <= l1 + l2 + 1e-9)
        assert low[2] == pytest.approx(0.0, abs=1e-12) and high[2] == pytest.approx(0.0, abs=1e-12)
        assert 0.0 <= reply["manipulability"]["min"] <= reply["manipulability"]["max"] <= l1 * l2 + 1e-12
        assert reply["manipulability"]["max"] > 0.99 * l1 * l2  # 800 samples come close to |sin q2| = 1
        assert reply["color_range"][0] == 0.0 and 0.0 < reply["color_range"][1] <= reply["manipulability"]["max"]
        send(ws, {"type": "workspace", "clear": True})
        assert reply_to(ws) == {"type": "workspace", "shown": False, "points": 0}
        assert_alive(ws)


def test_the_workspace_default_sample_count_is_the_rest_default(client):
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        set_robot(ws, "planar-2r")
        send(ws, {"type": "workspace"})
        reply = reply_to(ws)
        default = client.post("/api/workspace", json={"robot": "planar-2r"}).json()
        assert reply["points"] == default["samples"] and reply["seed"] == default["seed"]
        assert reply["bounds"] == default["bounds"]  # the same seed, the same points as POST /api/workspace


@pytest.mark.parametrize("fields, loc", [
    ({"samples": 0}, ["samples"]), ({"samples": 20001}, ["samples"]), ({"samples": 1.5}, ["samples"]),
    ({"samples": True}, ["samples"]), ({"samples": "100"}, ["samples"]), ({"samples": None}, ["samples"]),
    ({"samples": [5]}, ["samples"]), ({"samples": 10**30}, ["samples"]),
    ({"seed": -1}, ["seed"]), ({"seed": 2**63}, ["seed"]), ({"seed": 0.5}, ["seed"]),
    ({"clear": "yes"}, ["clear"]), ({"clear": 1}, ["clear"]),
])
def test_bad_workspace_messages_are_located_422_problems(client, fields, loc):
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        set_robot(ws, "planar-2r")
        send(ws, {"type": "workspace", **fields})
        assert_problem(reply_to(ws), 422, loc)
        assert_alive(ws)


def test_a_workspace_before_a_robot_is_409(client):
    with client.websocket_connect("/ws/session") as ws:
        hello(ws)
        send(ws, {"type": "workspace", "samples": 10})
        assert_problem(receive(ws), 409, ["type"])


def test_the_scene_endpoint_shows_the_cloud_with_its_points(client):
    """Through the relay, as the browser's viewer: the scene read-back has the cloud, its positions on request."""
    parameters = load_robot("planar-2r").parameters
    reach = float(parameters["l1"]) + float(parameters["l2"])
    with client.websocket_connect("/ws/session") as ws:
        sid = hello(ws)["sid"]
        set_robot(ws, "planar-2r")
        with client.websocket_connect(f"/viser-ws/{sid}", subprotocols=[f"viser-v{viser.__version__}"]) as viewer:
            viewer.send_bytes(msgspec.msgpack.encode({
                "type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0], "position": [2.0, -2.0, 1.5], "fov": 1.0,
                "near": 0.01, "far": 100.0, "image_height": 480, "image_width": 640, "look_at": [0.0, 0.0, 0.0],
                "up_direction": [0.0, 0.0, 1.0]}))
            receive_until(ws, lambda m: m["type"] == "viewer")
            send(ws, {"type": "workspace", "samples": 250, "seed": 5})
            assert reply_to(ws)["points"] == 250
            brief = client.get(f"/api/sessions/{sid}/scene").json()["workspace"]
            assert brief["points"] == 250 and "positions" not in brief
            full = client.get(f"/api/sessions/{sid}/scene?points=true").json()["workspace"]
            positions = np.array(full["positions"])
            assert positions.shape == (250, 3) and np.linalg.norm(positions, axis=1).max() <= reach + 1e-6
            set_robot(ws, "planar-2r", request=2)  # a robot message (even the same robot) clears the cloud
            assert client.get(f"/api/sessions/{sid}/scene").json()["workspace"] is None
