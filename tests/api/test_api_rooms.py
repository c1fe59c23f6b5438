"""Classroom rooms through the app: REST (create, info, QR code), the member websocket, and a bounded load run.

The websocket tests use the TestClient; the load test runs the app under
uvicorn on 127.0.0.1 (tests/api/support.LiveServer) with 50 students of
tests/classroom/load.py, one stalled student and one that leaves midway, and
asserts delivery only (no timing: the benchmark measures that).
"""

from __future__ import annotations

import asyncio
import json
import re
import socket
import time
import xml.etree.ElementTree as ET
from typing import Any

import anyio
import pytest
from starlette.websockets import WebSocketDisconnect

from app.api.routes import rooms as rooms_route
from app.classroom.rooms import ALPHABET, IDLE_TIMEOUT_S, ManualClock, RoomRegistry
from tests.classroom import load

from .support import LiveServer, assert_problem, make_app, open_client

RECEIVE_TIMEOUT = 10.0
PROBLEM_KEYS = {"type", "title", "status", "detail", "errors"}


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    with open_client(tmp_path_factory.mktemp("rooms") / "cache") as c:
        yield c


def receive(ws, timeout: float = RECEIVE_TIMEOUT) -> dict[str, Any]:
    """The next message; WebSocketDisconnect once the server closed; a failure after ``timeout`` seconds
    (the TestClient's own receive waits forever).  Reads the session's stream on its event loop."""
    async def next_message():
        with anyio.fail_after(timeout):
            return await ws._send_rx.receive()

    try:
        message = ws.portal.call(next_message)
    except TimeoutError:
        raise AssertionError(f"no message within {timeout} s") from None
    if message["type"] == "websocket.close":
        raise WebSocketDisconnect(code=message.get("code", 1000), reason=message.get("reason", ""))
    return json.loads(message["text"])


def receive_until(ws, kind: str, limit: int = 50) -> dict[str, Any]:
    for _ in range(limit):
        message = receive(ws)
        if message["type"] == kind:
            return message
    raise AssertionError(f"no {kind} message")


def problem_of(ws, status: int, loc: list | None = None) -> dict[str, Any]:
    message = receive_until(ws, "problem")
    body = message["problem"]
    assert set(body) >= PROBLEM_KEYS and body["status"] == status, body
    if loc is not None:
        assert loc in [e["loc"] for e in body["errors"]], body
    return body


def closed_with(ws, code: int) -> None:
    with pytest.raises(WebSocketDisconnect) as closed:
        for _ in range(50):
            receive(ws)
    assert closed.value.code == code


def new_room(client) -> dict[str, Any]:
    response = client.post("/api/rooms")
    assert response.status_code == 201, response.text
    return response.json()


def join(ws, role: str = "student", **fields) -> dict[str, Any]:
    ws.send_json({"type": "join", "role": role, **fields})
    return receive_until(ws, "welcome")


# -- REST ---------------------------------------------------------------------------------------------------
def test_create_and_describe(client):
    room = new_room(client)
    assert set(room) >= {"code", "title", "join_url", "token", "expires_at", "idle_timeout_s", "qr_svg", "socket"} and room["title"] is None
    assert re.fullmatch(f"[{ALPHABET}]{{3}}-[{ALPHABET}]{{3}}", room["code"])
    assert room["join_url"] == f"/?room={room['code']}" and room["socket"] == f"/ws/room/{room['code']}"
    assert len(room["token"]) >= 22 and re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", room["expires_at"])
    info = client.get(f"/api/rooms/{room['code'].lower().replace('-', '')}").json()  # typed in lower case, no dash
    assert info["code"] == room["code"] and info["students"] == 0 and info["instructor_connected"] is False
    assert "token" not in json.dumps(info) and room["token"] not in json.dumps(info)
    assert_problem(client.get("/api/rooms/ZZZ-ZZZ"), 404, loc=["path", "code"])
    assert_problem(client.get("/api/rooms/not-a-code"), 404)
    titled = client.post("/api/rooms", json={"title": " Lecture 5:\n the Jacobian "}).json()
    assert titled["title"] == "Lecture 5: the Jacobian" and client.get(f"/api/rooms/{titled['code']}").json()["title"] == titled["title"]
    with client.websocket_connect(titled["socket"]) as ws:
        assert join(ws)["title"] == "Lecture 5: the Jacobian"
    assert_problem(client.post("/api/rooms", json={"title": "x" * 101}), 422, loc=["title"])
    assert_problem(client.post("/api/rooms", json={"colour": "red"}), 422, loc=["colour"])
    assert_problem(client.post("/api/rooms", content=b"{", headers={"content-type": "application/json"}), 400)


def test_qr_code_of_the_join_url(client):
    import segno

    code = new_room(client)["code"]
    response = client.get(f"/api/rooms/{code}/qr.svg", params={"base": "https://Dhlab.Example.org:8443/"})
    assert response.status_code == 200 and response.headers["content-type"] == "image/svg+xml"
    url = f"https://dhlab.example.org:8443/?room={code}"
    assert response.headers["x-join-url"] == url
    svg = ET.fromstring(response.content)
    assert svg.tag.endswith("svg") and code in response.text  # the title names the room
    modules = segno.make(url, error="m").symbol_size(scale=1, border=4)[0]
    assert float(svg.get("width")) == modules * 10  # 10 px a module, a 4-module quiet zone
    forwarded = client.get(f"/api/rooms/{code}/qr.svg", headers={"x-forwarded-proto": "https", "x-forwarded-host": "class.example.org, proxy"})
    assert forwarded.headers["x-join-url"] == f"https://class.example.org/?room={code}"
    assert client.get(f"/api/rooms/{code}/qr.svg").headers["x-join-url"] == f"http://testserver/?room={code}"
    for bad in ("javascript:alert(1)", "https://user@evil.example", "https://a.example/path", "https://a.example/?x=1", "ftp://a.example", "https://a.example:99999"):
        assert_problem(client.get(f"/api/rooms/{code}/qr.svg", params={"base": bad}), 422, loc=["query", "base"])
    assert_problem(client.get(f"/api/rooms/{code}/qr.svg", headers={"x-forwarded-host": "bad host/"}), 422)
    assert_problem(client.get("/api/rooms/ZZZ-ZZZ/qr.svg"), 404)


# -- joining ------------------------------------------------------------------------------------------------
def test_unknown_room_is_4404(client):
    for code in ("ZZZ-ZZZ", "nonsense"):
        with client.websocket_connect(f"/ws/room/{code}") as ws:
            problem_of(ws, 404, ["path", "code"])
            closed_with(ws, 4404)


def test_wrong_token_is_4403(client):
    room = new_room(client)
    with client.websocket_connect(room["socket"]) as ws:
        ws.send_json({"type": "join", "role": "instructor", "token": room["token"] + "x"})
        problem_of(ws, 403, ["token"])
        closed_with(ws, 4403)


def test_bad_messages_before_and_after_join(client):
    room = new_room(client)
    with client.websocket_connect(room["socket"]) as ws:
        ws.send_text("{not json")
        problem_of(ws, 400, ["body"])
        ws.send_json({"type": "state", "q": [0, 0]})
        problem_of(ws, 422, ["type"])
        ws.send_bytes(b"\x00\x01")
        problem_of(ws, 415)
        ws.send_json({"type": "join", "role": "teacher", "request": 7})
        assert receive_until(ws, "problem")["request"] == 7
        welcome = join(ws, name="x" * 100)
        assert welcome["role"] == "student" and len(welcome["name"]) == 40
        for text, status in (("[1, 2]", 422), ("NaN", 400), ('{"type": "join"}', 409), ('{"type": "dance"}', 422),
                             ('{"type": "follow", "on": "yes"}', 422), ('{"type": "take_back"}', 403),
                             ('{"type": "hand", "to": "x"}', 403), ('{"type": "end"}', 403), ("x" * 70_000, 413),
                             ('{"a":' * 10_000 + "1" + "}" * 10_000, 400)):
            ws.send_text(text)
            problem_of(ws, status)
        ws.send_json({"type": "ping", "request": "still-here"})
        assert receive_until(ws, "pong")["request"] == "still-here"


def test_join_timeout_is_4408(client, monkeypatch):
    monkeypatch.setattr(rooms_route, "JOIN_TIMEOUT_S", 0.3)
    with client.websocket_connect(new_room(client)["socket"]) as ws:
        problem_of(ws, 408)
        closed_with(ws, 4408)


# -- driving ------------------------------------------------------------------------------------------------
def test_late_joiner_members_follow_and_refused_states(client):
    room = new_room(client)
    with client.websocket_connect(room["socket"]) as teacher, client.websocket_connect(room["socket"]) as alice:
        me = join(teacher, "instructor", token=room["token"])
        assert me["role"] == "instructor" and me["delegate"] is None
        alice_id = join(alice, name="Alice")["member"]
        members = receive_until(teacher, "members")
        while members["students"] < 1:
            members = receive_until(teacher, "members")
        assert [(m["name"], m["role"]) for m in members["members"]] == [("Instructor", "instructor"), ("Alice", "student")]
        alice.send_json({"type": "state", "robot": "planar-2r", "q": [0, 0], "request": "r1"})
        refused = receive_until(alice, "problem")
        assert refused["request"] == "r1" and refused["problem"]["status"] == 403
        camera = {"position": [1.5, -1.8, 1.1], "look_at": [0, 0, 0.2], "up": [0, 0, 1]}
        teacher.send_json({"type": "state", "robot": "planar-2r", "q": [0.3, 0.6], "step": "A-matrices", "camera": camera, "view": {"frames": True}})
        state = receive_until(alice, "state")  # the refused state was never broadcast: the first one is the instructor's
        assert state["seq"] == 1 and state["driver"] == me["member"] and state["q"] == [0.3, 0.6] and state["camera"] == camera
        assert isinstance(state["sent_at"], float) and abs(state["sent_at"] / 1000 - time.time()) < 60
        with client.websocket_connect(room["socket"]) as late:
            join(late, name="Late")
            first = receive(late)
            assert first["type"] == "state" and first["seq"] == 1 and first["robot"] == "planar-2r" and first["step"] == "A-matrices"
        alice.send_json({"type": "follow", "on": False})
        members = receive_until(teacher, "members")
        while members["following"] != 0:
            members = receive_until(teacher, "members")
        assert {m["id"]: m["follow"] for m in members["members"]}[alice_id] is False
        info = client.get(f"/api/rooms/{room['code']}").json()
        assert info["students"] == 1 and info["instructor_connected"] and info["seq"] == 1


def test_hand_off_and_take_back(client):
    room = new_room(client)
    with client.websocket_connect(room["socket"]) as teacher, client.websocket_connect(room["socket"]) as alice, \
            client.websocket_connect(room["socket"]) as bob:
        join(teacher, "instructor", token=room["token"])
        alice_id = join(alice, name="Alice")["member"]
        join(bob, name="Bob")
        teacher.send_json({"type": "hand", "to": "nobody"})
        problem_of(teacher, 404, ["to"])
        teacher.send_json({"type": "hand", "to": alice_id})
        control = receive_until(bob, "control")
        assert control == {"type": "control", "delegate": alice_id, "delegate_name": "Alice"}
        bob.send_json({"type": "state", "robot": "planar-2r"})
        problem_of(bob, 403)
        alice.send_json({"type": "state", "robot": "planar-2r", "q": [1, 1]})
        state = receive_until(bob, "state")
        assert state["driver"] == alice_id and state["q"] == [1.0, 1.0]
        teacher.send_json({"type": "take_back"})
        assert receive_until(alice, "control")["delegate"] == alice_id  # (sent before her state)
        assert receive_until(alice, "control")["delegate"] is None
        alice.send_json({"type": "state", "q": [0, 0]})
        problem_of(alice, 403)


def test_state_validation(client):
    room = new_room(client)
    with client.websocket_connect(room["socket"]) as teacher:
        join(teacher, "instructor", token=room["token"])
        teacher.send_json({"type": "state", "q": [0, 0]})
        problem_of(teacher, 409, ["q"])  # no robot yet
        spec = client.get("/api/robots/planar-2r").json()
        spec["joints"][1]["theta"] = "q1 + foo(3)"
        cases = [
            ({"robot": spec}, 422, ["joints", 1, "theta"]),
            ({"robot": "no-such-robot"}, 404, ["robot"]),
            ({"robot": 12}, 422, ["robot"]),
            ({"robot": "planar-2r", "q": [0, 0, 0]}, 422, ["q"]),
            ({"robot": "planar-2r", "q": [0, True]}, 422, ["q", 1]),
            ({"camera": {"position": [0, 0]}}, 422, ["camera", "position"]),
            ({"camera": {"zoom": 2}}, 422, ["camera", "zoom"]),
            ({"camera": {"fov": 5}}, 422, ["camera", "fov"]),
            ({"view": {"frames": [1]}}, 422, ["view", "frames"]),
            ({"step": {"title": "x"}}, 422, ["step"]),
            ({"step": -1}, 422, ["step"]),
            ({}, 422, ["type"]),
        ]
        for fields, status, loc in cases:
            teacher.send_json({"type": "state", **fields})
            problem_of(teacher, status, loc)
        spec["joints"][1]["theta"] = "q2"
        teacher.send_json({"type": "state", "robot": spec, "q": [0.1, 0.2]})  # a custom spec, validated, broadcast as sent
        state = receive_until(teacher, "state")
        assert state["seq"] == 1 and state["robot"] == spec
        teacher.send_json({"type": "state", "q": [0.2, 0.2]})
        state = receive_until(teacher, "state")
        assert state["seq"] == 2 and "robot" not in state and state["robot_rev"] == 1  # this member has that robot


def test_instructor_ends_the_room(client):
    room = new_room(client)
    with client.websocket_connect(room["socket"]) as teacher, client.websocket_connect(room["socket"]) as alice:
        join(teacher, "instructor", token=room["token"])
        join(alice)
        teacher.send_json({"type": "end"})
        assert receive_until(alice, "ended")["reason"] == "closed"
        closed_with(alice, 1000)
    assert_problem(client.get(f"/api/rooms/{room['code']}"), 404)
    with client.websocket_connect(room["socket"]) as again:
        closed_with(again, 4404)


def test_idle_expiry_on_a_fake_clock(tmp_path):
    with open_client(tmp_path / "cache") as client:
        clock = ManualClock()
        registry = RoomRegistry(clock=clock)
        client.portal.call(client.app.state.rooms.stop)
        client.app.state.rooms = registry
        room = new_room(client)
        with client.websocket_connect(room["socket"]) as alice:
            join(alice)
            clock.advance(IDLE_TIMEOUT_S - 5)
            assert client.portal.call(registry.sweep) == []
            clock.advance(10)  # no instructor ever joined: 20 min after creation
            assert client.portal.call(registry.sweep) == [room["code"]]
            assert receive_until(alice, "ended")["reason"] == "idle"
            closed_with(alice, 1000)
        with client.websocket_connect(room["socket"]) as again:
            problem_of(again, 404)
            closed_with(again, 4404)


# -- load -----------------------------------------------------------------------------------------------------
def test_fifty_students_get_every_state(tmp_path):
    """50 students × 4 s at 30 Hz with a stalled student and one leaving: no gaps, everyone gets the final state.

    The server's sockets get a small kernel send buffer (accepted sockets inherit it from the listening one)
    and the states carry 1.5 KB of view settings, so the stalled student's socket fills within the run and
    the room conflates its outbox (on loopback the kernel would otherwise absorb megabytes first)."""
    students, seconds, rate = 50, 4.0, 30.0
    live = LiveServer(make_app(tmp_path / "cache"))
    live._socket.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 8192)
    with live as server:
        room = load.create_room(server.url)

        async def classroom():
            teacher = await load.instructor_connect(server.url, room)
            stalled = await asyncio.to_thread(load.StalledStudent, server.url, room["code"])
            try:
                until = time.time() + 60
                names = [f"s{i}" for i in range(students)] + ["leaver"]
                followers = asyncio.create_task(load.students_until(server.url, room["code"], names, until, leaver="leaver", leave_after_s=1.0))
                seen = await load.wait_for_students(teacher, students + 2, 45)
                assert seen == students + 2
                before = await asyncio.to_thread(load.room_info, server.url, room["code"])
                sent = await load.drive(teacher, seconds, rate, pad=1500)
                logs = await followers
                await asyncio.sleep(0.2)
                return sent, logs, before, await asyncio.to_thread(load.room_info, server.url, room["code"])
            finally:
                stalled.close()
                await teacher.close()

        sent, logs, before, after = asyncio.run(classroom())
    healthy = [log for log in logs if log.name != "leaver"]
    for log in healthy:
        assert log.error is None and log.final, log.summary()
        assert log.seqs == list(range(log.seqs[0], log.seqs[0] + len(log.seqs))), f"{log.name} missed states"
        assert log.seqs[-1] == after["seq"]  # the last state broadcast (a late send merges into the next, at 60 Hz)
    leaver = next(log for log in logs if log.name == "leaver")
    assert leaver.seqs and not leaver.final
    assert before["students"] == students + 2 and before["following"] == students + 2
    assert after["students"] == 1 and sent["sent"] // 2 < after["seq"] <= sent["sent"] + 1  # only the stalled one is still connected
    assert after["conflated"] > 0  # the stalled student's outbox reached its bound: the latest state won
