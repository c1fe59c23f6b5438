"""The IK solutions of a page session and their ghost arms in its 3D view (a real ViewerHub, a raw websocket as the browser).

Oracle: the PUMA 560's DH table written out here, multiplied by tests.oracles (never the app): every solution
reaches the pose at q, and each ghost viser holds passes through its solution's frame origins with its tool
triad at that solution's T0^6.
"""

from __future__ import annotations

import contextlib
import math
import time

import numpy as np
from scipy.spatial.transform import Rotation

from app.model import load_robot
from app.viewer.scene import quaternion_wxyz
from tests.oracles import NumericDHRobot, first_principles_link_frames

from .support import FakeViserClient, wait_for
from .test_hub import attached, open_tab, url

PUMA = NumericDHRobot("standard", ["R"] * 6, a=[0, 0.4318, 0.0203, 0, 0, 0], alpha=[math.pi / 2, 0, -math.pi / 2, math.pi / 2, -math.pi / 2, 0],
                      d=[0, 0, 0.15005, 0.4318, 0, 0], theta=[0] * 6, mass=[0] * 6, com=[[0, 0, 0]] * 6, inertia=[np.zeros((3, 3))] * 6)
Q = [0.3, -0.4, 0.5, 0.6, 0.7, 0.8]


def same_rotation(wxyz, R) -> bool:
    w = np.asarray(wxyz)
    return bool(min(np.abs(w - quaternion_wxyz(R)).max(), np.abs(w + quaternion_wxyz(R)).max()) < 1e-6)


@contextlib.contextmanager
def puma_in_view(hub):
    """A page session showing the PUMA at Q, its 3D view attached: (session, page, browser, client)."""
    session, page = open_tab(hub)
    try:
        session.set_robot(load_robot("puma560"))
        session.set_state(Q)
        with FakeViserClient(url(hub, session.sid)) as browser:
            client = attached(session)
            wait_for(lambda: session.scene is not None, what="the scene")
            yield session, page, browser, client
    finally:
        hub.close_session(session)


def test_every_other_solution_is_a_ghost_at_its_own_pose(hub):
    session, _page = open_tab(hub)
    try:
        session.set_robot(load_robot("puma560"))
        session.set_state(Q)
        with FakeViserClient(url(hub, session.sid)):
            attached(session)
            wait_for(lambda: session.scene_state()["frames"], what="the scene")
            assert session.scene_state()["ik_ghosts"] == []  # not until asked
            body = session.show_ik_solutions(True)
            target = first_principles_link_frames(PUMA, Q)[-1]
            assert body["shown"] and body["method"] == "closed-form" and len(body["solutions"]) == 8 and body["degenerate"] == []
            for solution in body["solutions"]:
                assert np.abs(first_principles_link_frames(PUMA, solution["q"])[-1] - target).max() < 1e-9
            current = body["current"]
            assert np.abs(np.array(body["solutions"][current]["q"]) - Q).max() < 1e-9
            ghosts = session.scene_state()["ik_ghosts"]
            assert sorted(g["index"] for g in ghosts) == [i for i in range(8) if i != current]
            for ghost in ghosts:
                frames = first_principles_link_frames(PUMA, body["solutions"][ghost["index"]]["q"])
                points = np.array(ghost["points"])
                for T in frames:  # every frame origin is an end of one of the ghost's link tubes
                    assert np.linalg.norm(points - T[:3, 3], axis=1).min() < 1e-6  # viser keeps vertices in float32
                assert np.abs(np.array(ghost["tool"]["position"]) - frames[-1][:3, 3]).max() < 1e-9
                assert same_rotation(ghost["tool"]["wxyz"], frames[-1][:3, :3])
                assert 0 < ghost["opacity"] < 1
            assert session.show_ik_solutions(False) == {"shown": False}
            assert session.scene_state()["ik_ghosts"] == []
    finally:
        hub.close_session(session)


def test_on_the_wrist_singular_set_the_list_is_shorter_and_says_so(hub):
    session, _page = open_tab(hub)
    try:
        session.set_robot(load_robot("puma560"))
        session.set_state([0.3, -0.4, 0.5, 0.6, 0.0, 0.8])
        body = session.show_ik_solutions(True)
        assert len(body["solutions"]) < 8
        assert any(note.startswith("s5 = 0") for note in body["degenerate"])
        assert body["target"] == "q"
        current = body["solutions"][body["current"]]  # the representative of q's family (θ4 + θ6 fixed) is the arm as drawn
        assert current["branch"]["wrist"] == "singular"
        assert math.isclose(current["q"][3] + current["q"][5], 0.6 + 0.8, abs_tol=1e-9)
    finally:
        hub.close_session(session)


def test_a_long_drag_ends_at_its_last_pose_whatever_order_the_callbacks_run_in(hub):
    """viser runs gizmo callbacks on other threads; the arm and the IK target must still follow the messages' order."""
    with puma_in_view(hub) as (session, page, browser, client):
        owner, name = str(client.client_id), "/arm/tool_gizmo"
        path = [first_principles_link_frames(PUMA, np.array(Q) + s * np.array([0.04, -0.03, 0.05, 0.02, -0.04, 0.03]))[-1]
                for s in np.linspace(0.05, 1.0, 30)]
        with session._lock:  # a busy session: the callbacks pile up behind it, as on a loaded server
            browser.send({"type": "TransformControlsDragStartMessage", "name": name, "owner": owner})
            for T in path:
                browser.send({"type": "TransformControlsUpdateMessage", "name": name, "owner": owner, "position": T[:3, 3].tolist(),
                              "wxyz": Rotation.from_matrix(T[:3, :3]).as_quat(scalar_first=True).tolist()})
                time.sleep(0.005)
            browser.send({"type": "TransformControlsDragEndMessage", "name": name, "owner": owner})
            time.sleep(0.5)
        end = wait_for(lambda: [m for m in page.of_type("ik") if m["ik"]["phase"] == "end"], what="the drag's end")[0]
        reached = first_principles_link_frames(PUMA, end["q"])[-1]
        assert np.abs(reached - path[-1]).max() < 1e-5  # the arm went to the last pose, not to one on the way
        body = session.show_ik_solutions(True)
        assert body["target"] == "gizmo"
        for solution in body["solutions"]:
            assert np.abs(first_principles_link_frames(PUMA, solution["q"])[-1] - path[-1]).max() < 1e-9
        time.sleep(0.3)  # anything still queued from the drag has run by now
        assert [m["ik"]["phase"] for m in page.of_type("ik")][-1] == "end"  # nothing moved the arm after the end
        np.testing.assert_allclose(session.q, end["q"])


def test_an_update_that_runs_after_its_drags_end_is_dropped(hub):
    """The failure a loaded server showed: the "end" ran first (and snapped the gizmo back), then the "update"."""
    session, page = open_tab(hub)
    try:
        session.set_robot(load_robot("puma560"))
        session.set_state(Q)
        with FakeViserClient(url(hub, session.sid)):
            attached(session)
            wait_for(lambda: session.scene is not None, what="the scene")
            early, last = (first_principles_link_frames(PUMA, np.array(Q) + s * np.array([0.04, -0.03, 0.05, 0.02, -0.04, 0.03]))[-1]
                           for s in (0.5, 1.0))
            session.scene._deliver_drag(2, last, "end")
            session.scene._deliver_drag(1, early, "update")  # an older pose, handed over late by its thread
            assert [m["ik"]["phase"] for m in page.of_type("ik")] == ["end"]
            assert np.abs(first_principles_link_frames(PUMA, session.q)[-1] - last).max() < 1e-5
            assert np.abs(session.ik_target - last).max() == 0
    finally:
        hub.close_session(session)


def test_after_a_drag_the_solutions_are_for_the_gizmo_target_and_a_ghost_click_picks_one(hub):
    with puma_in_view(hub) as (session, page, browser, client):
        q_target = np.array(Q) + [0.04, -0.03, 0.05, 0.02, -0.04, 0.03]
        T = first_principles_link_frames(PUMA, q_target)[-1]
        browser.drag_gizmo(client.client_id, T[:3, 3], Rotation.from_matrix(T[:3, :3]).as_quat(scalar_first=True))
        wait_for(lambda: any(m["ik"]["phase"] == "end" for m in page.of_type("ik")), what="the drag's end")
        body = session.show_ik_solutions(True)
        assert body["target"] == "gizmo" and len(body["solutions"]) == 8
        for solution in body["solutions"]:  # the dragged-to pose, not the pose the damped steps reached
            assert np.abs(first_principles_link_frames(PUMA, solution["q"])[-1] - T).max() < 1e-9
        ghost = next(g["index"] for g in session.scene_state()["ik_ghosts"])
        browser.send({"type": "SceneNodeClickMessage", "name": f"/arm/ik_ghosts/{ghost}/links", "instance_index": None,
                      "ray_origin": [0.0, 0.0, 2.0], "ray_direction": [0.0, 0.0, -1.0], "screen_pos": [0.5, 0.5], "modifier": None,
                      "owner": str(client.client_id)})
        pick = wait_for(lambda: page.of_type("ik_pick"), what="the ghost's click")[0]
        assert pick["index"] == ghost and pick["q"] == body["solutions"][ghost]["q"]
        session.set_state(Q)  # a slider move: the target is the pose at q again
        assert session.show_ik_solutions(True)["target"] == "q"


class SnapAtRead:
    """The tool gizmo as a drag step's snap-back (run in its thread once the drag is marked ended) would leave it if it
    landed the instant the end's pose is read: reading first moves the gizmo back to the tool."""

    def __init__(self, scene, tool):
        object.__setattr__(self, "_scene", scene)
        object.__setattr__(self, "_real", scene.gizmo)
        object.__setattr__(self, "_tool", tool)

    def _snap(self):
        if not self._scene._dragging:
            self._real.position, self._real.wxyz = self._tool[:3, 3], quaternion_wxyz(self._tool[:3, :3])

    @property
    def wxyz(self):
        self._snap()
        return self._real.wxyz

    @property
    def position(self):
        self._snap()
        return self._real.position

    def __getattr__(self, name):
        return getattr(self._real, name)

    def __setattr__(self, name, value):
        setattr(self._real, name, value)


def test_a_snap_back_as_a_drag_ends_does_not_become_its_target(hub):
    """A loaded server's failure: the end marked the drag over, a step still running snapped the gizmo back to the
    tool, and only then the end read the gizmo's pose: the IK solutions were for the tool, not the dragged-to pose."""
    import asyncio
    from types import SimpleNamespace

    with puma_in_view(hub) as (session, page, browser, client):
        scene = session.scene
        tool = first_principles_link_frames(PUMA, np.array(Q))[-1]
        dragged = first_principles_link_frames(PUMA, np.array(Q) + [0.04, -0.03, 0.05, 0.02, -0.04, 0.03])[-1]
        scene.gizmo.position, scene.gizmo.wxyz = dragged[:3, 3], quaternion_wxyz(dragged[:3, :3])  # as the drag's update left it
        scene._dragging = True
        scene.gizmo = SnapAtRead(scene, tool)
        try:
            asyncio.run(scene._gizmo_moved(SimpleNamespace(phase="end")))
        finally:
            scene.gizmo = scene.gizmo._real
        assert np.abs(session.ik_target - dragged).max() < 1e-9
        for solution in session.show_ik_solutions(True)["solutions"]:
            assert np.abs(first_principles_link_frames(PUMA, solution["q"])[-1] - dragged).max() < 1e-9
