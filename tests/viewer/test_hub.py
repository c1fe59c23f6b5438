"""A real ViewerHub (viser on 127.0.0.1, a free port) with raw websocket clients standing in for browser tabs.

Guards the one private access of app.viewer.hub (viser's connection table, read by ``session_id_of``),
the attach/detach life cycle of a page session, that the poses viser holds are the DH frames of
``NumericRobot.frames(q)``, that two tabs' scenes are independent, and the gizmo → IK → page path.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from app.model import load_robot
from app.numeric import NumericRobot
from app.viewer.hub import ViewerHub, session_id_of

from .support import FakeViserClient, camera_message, wait_for


class Page:
    """What a page session pushed to its tab."""

    def __init__(self):
        self.messages: list[dict] = []

    def __call__(self, message: dict) -> None:
        self.messages.append(message)

    def of_type(self, kind: str) -> list[dict]:
        return [m for m in list(self.messages) if m.get("type") == kind]


def open_tab(hub: ViewerHub):
    page = Page()
    session = hub.open_session(page)
    return session, page


def url(hub: ViewerHub, sid: str | None) -> str:
    return f"ws://127.0.0.1:{hub.port}/" + (f"?sid={sid}" if sid is not None else "")


def attached(session, timeout=10.0):
    return wait_for(lambda: session.client, timeout, f"session {session.sid} to attach")


def assert_scene_shows(session, arm: NumericRobot, q) -> None:
    frames = session.scene_state()["frames"]
    expected = arm.frames(q)
    assert sorted(frames) == sorted(f"frame {k}" for k in range(1, arm.n + 1))
    for k, T in enumerate(expected, start=1):
        pose = frames[f"frame {k}"]
        np.testing.assert_allclose(pose["position"], T[:3, 3], atol=1e-9)
        R = Rotation.from_quat(pose["wxyz"], scalar_first=True).as_matrix()
        np.testing.assert_allclose(R, T[:3, :3], atol=1e-9)
        assert abs(np.linalg.norm(pose["wxyz"]) - 1.0) < 1e-9


def test_session_id_of_reads_the_sid_of_the_websocket_request(hub):
    session, page = open_tab(hub)
    try:
        with FakeViserClient(url(hub, session.sid)):
            client = attached(session)
            assert session_id_of(hub.server, client) == session.sid
            assert page.of_type("viewer") == [{"type": "viewer", "connected": True}]
            assert session.scene_state()["connected"] is True
    finally:
        hub.close_session(session)


def test_clients_without_a_known_sid_attach_to_nothing(hub):
    session, page = open_tab(hub)
    try:
        before = set(hub.server.get_clients())
        with FakeViserClient(url(hub, "not-a-session")), FakeViserClient(url(hub, None)):
            clients = wait_for(lambda: {i: c for i, c in hub.server.get_clients().items() if i not in before}
                               if len(set(hub.server.get_clients()) - before) == 2 else None, what="two viser clients")
            assert sorted(session_id_of(hub.server, c) or "" for c in clients.values()) == ["", "not-a-session"]
            assert session.client is None and page.messages == []
    finally:
        hub.close_session(session)


def test_session_id_of_an_unknown_client_is_none(hub):
    class Gone:
        client_id = 10**9

    assert session_id_of(hub.server, Gone()) is None


def test_set_state_moves_the_frames_viser_holds(hub):
    session, page = open_tab(hub)
    robot = load_robot("puma560")
    arm = NumericRobot.from_robot(robot)
    try:
        session.set_robot(robot)  # robot first, then the viewer: the scene is built on attach
        with FakeViserClient(url(hub, session.sid)):
            attached(session)
            wait_for(lambda: session.scene_state()["frames"], what="the scene")
            assert_scene_shows(session, arm, session.q)
            rng = np.random.default_rng(4)
            for _ in range(4):
                q = np.array([rng.uniform(lo, hi) for lo, hi in arm.limits])
                session.set_state(list(q))
                assert_scene_shows(session, arm, q)
                assert session.scene_state()["q"] == pytest.approx(list(q))
                gizmo = session.scene_state()["gizmo"]  # the tool gizmo follows the tool
                np.testing.assert_allclose(gizmo["position"], arm.end_pose(q)[:3, 3], atol=1e-9)
    finally:
        hub.close_session(session)


def test_two_sessions_have_independent_scenes(hub):
    (a, _), (b, _) = open_tab(hub), open_tab(hub)
    arm_a = NumericRobot.from_robot(load_robot("planar-2r"))
    arm_b = NumericRobot.from_robot(load_robot("stanford"))
    try:
        with FakeViserClient(url(hub, a.sid)), FakeViserClient(url(hub, b.sid)):
            client_a, client_b = attached(a), attached(b)
            assert client_a.client_id != client_b.client_id
            a.set_robot(load_robot("planar-2r"))  # robot after the viewer attached: the scene is rebuilt
            b.set_robot(load_robot("stanford"))
            qa, qb = [0.3, -0.8], [0.2, 0.9, 0.7, -0.4, 0.6, 0.1]
            a.set_state(qa)
            b.set_state(qb)
            assert_scene_shows(a, arm_a, qa)
            assert_scene_shows(b, arm_b, qb)
            frames_b = b.scene_state()["frames"]
            a.set_state([1.1, 0.4])  # moving one tab's arm leaves the other's alone
            assert_scene_shows(a, arm_a, [1.1, 0.4])
            assert b.scene_state()["frames"] == frames_b
            assert a.scene.scene is client_a.scene and b.scene.scene is client_b.scene
            assert a.scene.scene is not b.scene.scene
    finally:
        hub.close_session(a)
        hub.close_session(b)


def test_disconnect_detaches_and_reconnect_attaches_again(hub):
    session, page = open_tab(hub)
    session.set_robot(load_robot("planar-2r"))
    try:
        browser = FakeViserClient(url(hub, session.sid))
        attached(session)
        browser.close()
        wait_for(lambda: session.client is None, what="detach")
        state = session.scene_state()
        assert state["connected"] is False and state["frames"] == {}
        assert page.of_type("viewer") == [{"type": "viewer", "connected": True}, {"type": "viewer", "connected": False}]
        session.set_state([0.5, 0.5])  # no viewer: the numbers still come
        with FakeViserClient(url(hub, session.sid)):
            attached(session)
            assert_scene_shows(session, NumericRobot.from_robot(load_robot("planar-2r")), [0.5, 0.5])
    finally:
        hub.close_session(session)


def test_a_closed_session_is_forgotten_and_its_client_let_go(hub):
    session, page = open_tab(hub)
    session.set_robot(load_robot("planar-2r"))
    with FakeViserClient(url(hub, session.sid)):
        client = attached(session)
        wait_for(lambda: session.scene is not None, what="the scene")
        assert "/arm/frames/1" in client.scene._handle_from_node_name
        hub.close_session(session)
        assert session.sid not in hub.sessions
        assert session.client is None and session.scene is None
        assert session.scene_state()["frames"] == {}
        assert "/arm/frames/1" not in client.scene._handle_from_node_name  # the client's scene was reset


def test_closing_a_session_while_its_viewer_attaches_leaves_no_scene(hub):
    """Regression: close_session did not take the session's lock, so a scene being built by attach (on
    viser's thread) was stored after the close, and drawn on the client after its reset."""
    robot = load_robot("puma560")  # a scene with many nodes: building it takes a while
    for _ in range(6):
        session, page = open_tab(hub)
        session.set_robot(robot)
        with FakeViserClient(url(hub, session.sid)):
            deadline = time.monotonic() + 10
            while session.client is None and time.monotonic() < deadline:
                pass  # no sleep: catch attach right after it set the client, while it builds the scene
            client = session.client
            assert client is not None
            hub.close_session(session)
            time.sleep(0.2)  # let an attach in progress on viser's thread finish
            assert session.scene is None and session.client is None
            assert "/arm/frames/1" not in client.scene._handle_from_node_name


def test_dragging_the_gizmo_runs_ik_and_tells_the_page(hub):
    session, page = open_tab(hub)
    robot = load_robot("articulated-6r-spherical-wrist")
    arm = NumericRobot.from_robot(robot)
    session.set_robot(robot)
    try:
        with FakeViserClient(url(hub, session.sid)) as browser:
            client = attached(session)
            wait_for(lambda: session.scene is not None, what="the scene")
            q0 = np.array(session.q)
            q_target = q0 + np.array([0.05, -0.04, 0.03, 0.02, -0.05, 0.04])
            T = arm.end_pose(q_target)
            browser.drag_gizmo(client.client_id, T[:3, 3], Rotation.from_matrix(T[:3, :3]).as_quat(scalar_first=True))
            ik = wait_for(lambda: [m for m in page.of_type("ik") if m["ik"]["phase"] == "end"], what="the ik message at drag end")[0]
            q = np.array(ik["q"])
            reached = arm.end_pose(q)
            np.testing.assert_allclose(reached[:3, 3], T[:3, 3], atol=1e-5)
            assert Rotation.from_matrix(reached[:3, :3] @ T[:3, :3].T).magnitude() < 1e-5
            assert ik["ik"]["stalled"] is False
            np.testing.assert_allclose(ik["numbers"]["T"], reached, atol=1e-9)
            np.testing.assert_allclose(session.q, q)
            assert_scene_shows(session, arm, q)
    finally:
        hub.close_session(session)


def test_port_is_a_real_free_port_on_loopback(hub):
    assert 0 < hub.port < 65536
    stopped = ViewerHub()
    with pytest.raises(RuntimeError):
        _ = stopped.port


def test_the_camera_is_reported_to_the_page_and_can_be_pointed(hub):
    """An instructor's page learns where its camera is (to send it to a room); a student's can be pointed there."""
    session, page = open_tab(hub)
    try:
        session.set_robot(load_robot("planar-2r"))
        with FakeViserClient(url(hub, session.sid)) as viewer:
            attached(session)
            time.sleep(0.15)  # past the report throttle, so the next camera message is reported
            moved = {**camera_message(), "position": [0.5, -3.0, 2.0], "look_at": [0.1, 0.2, 0.3]}
            viewer.send(moved)
            report = wait_for(lambda: [m for m in page.of_type("camera") if m["position"] == [0.5, -3.0, 2.0]], what="a camera report")[-1]
            assert report["look_at"] == pytest.approx([0.1, 0.2, 0.3]) and report["up"] == pytest.approx([0.0, 0.0, 1.0])
            session.set_camera(position=[1.0, 1.0, 1.0], look_at=[0.0, 0.0, 0.0], up=[0.0, 0.0, 1.0])
            assert session.client.camera.position == pytest.approx([1.0, 1.0, 1.0])
    finally:
        hub.close_session(session)
