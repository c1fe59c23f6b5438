"""The reachable-workspace point cloud of a page session's 3D view (a real ViewerHub, a raw websocket as the browser).

Oracles: matplotlib's viridis for the colours, and the planar 2R's closed forms: every tool position lies in
the annulus |l1 − l2| ≤ r ≤ l1 + l2 of the arm's plane (z = 0), and r² = l1² + l2² + 2 l1 l2 cos q2 gives
|sin q2|, so the manipulability l1 l2 |sin q2| of each point, hence its colour, follows from its position alone.
"""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest

from app.model import load_robot
from app.viewer.scene import viridis

from .support import FakeViserClient, wait_for
from .test_hub import attached, open_tab, url

COLOUR_TOLERANCE = 3  # of 255: 33 anchors interpolated linearly against matplotlib's 256-entry table


def matplotlib_viridis(x) -> np.ndarray:
    return np.round(255 * matplotlib.colormaps["viridis"](np.asarray(x, dtype=float))[:, :3]).astype(int)


def test_viridis_follows_matplotlib():
    x = np.linspace(0.0, 1.0, 401)
    ours = viridis(x * 7.5 - 2.0, -2.0, 5.5).astype(int)  # any range maps onto [0, 1]
    assert np.abs(ours - matplotlib_viridis(x)).max() <= COLOUR_TOLERANCE
    np.testing.assert_array_equal(viridis(np.array([-1.0, 0.0]), 0.0, 1.0), matplotlib_viridis([0.0, 0.0]))  # clipped below
    np.testing.assert_array_equal(viridis(np.array([1.0, 9.0]), 0.0, 1.0), matplotlib_viridis([1.0, 1.0]))  # and above
    assert viridis(np.array([0.3, 0.3]), 0.3, 0.3).tolist() == matplotlib_viridis([0.0, 0.0]).tolist()  # one value: no division by 0
    assert viridis(np.array([np.nan]), 0.0, 1.0).tolist() == matplotlib_viridis([0.0]).tolist()
    assert viridis(np.zeros(0), 0.0, 1.0).shape == (0, 3)


def planar_2r():
    robot = load_robot("planar-2r")
    return robot, float(robot.parameters["l1"]), float(robot.parameters["l2"])


def test_the_cloud_viser_holds_is_the_planar_2r_workspace(hub):
    session, page = open_tab(hub)
    robot, l1, l2 = planar_2r()
    try:
        session.set_robot(robot)
        with FakeViserClient(url(hub, session.sid)):
            attached(session)
            wait_for(lambda: session.scene_state()["frames"], what="the scene")
            assert session.scene_state()["workspace"] is None  # not until asked
            summary = session.show_workspace(3000, seed=2)
            cloud = session.scene_state(points=True)["workspace"]
            assert cloud["points"] == summary["points"] == 3000
            assert summary["samples"] == 3000 and summary["seed"] == 2 and summary["colormap"] == "viridis"
            positions, colours = np.array(cloud["positions"]), np.array(cloud["colors"])
            assert positions.shape == (3000, 3) and colours.shape == (3000, 3)
            r = np.linalg.norm(positions[:, :2], axis=1)
            np.testing.assert_allclose(positions[:, 2], 0.0, atol=1e-7)
            assert r.max() <= l1 + l2 + 1e-6 and r.min() >= abs(l1 - l2) - 1e-6
            assert r.max() > l1 + l2 - 0.02 and r.min() < abs(l1 - l2) + 0.02  # 3000 samples fill the annulus
            # manipulability from the position alone: |sin q2| = sqrt(1 − cos² q2), cos q2 from the law of cosines
            cos_q2 = np.clip((r**2 - l1**2 - l2**2) / (2 * l1 * l2), -1.0, 1.0)
            mu = l1 * l2 * np.sqrt(1.0 - cos_q2**2)
            assert summary["manipulability"]["max"] == pytest.approx(mu.max(), abs=1e-5)
            assert summary["manipulability"]["min"] == pytest.approx(mu.min(), abs=1e-5)
            # yellow at the 95th percentile of the samples' μ (docs/simulation.md), here computed from the closed form
            top = np.percentile(mu, 95)
            assert summary["color_range"] == pytest.approx([0.0, top], abs=1e-5)
            expected = matplotlib_viridis(np.clip(mu / top, 0.0, 1.0))
            assert np.abs(colours - expected).max() <= COLOUR_TOLERANCE + 1  # + 1: μ from float32 positions
            np.testing.assert_allclose(summary["bounds"]["max"][:2], positions[:, :2].max(axis=0), atol=1e-6)
            assert cloud["point_size"] > 0
    finally:
        hub.close_session(session)


def test_the_same_seed_draws_the_same_points(hub):
    session, _ = open_tab(hub)
    robot, _, _ = planar_2r()
    try:
        session.set_robot(robot)
        with FakeViserClient(url(hub, session.sid)):
            attached(session)
            wait_for(lambda: session.scene_state()["frames"], what="the scene")
            session.show_workspace(200, seed=7)
            first = session.scene_state(points=True)["workspace"]["positions"]
            session.show_workspace(200, seed=7)
            again = session.scene_state(points=True)["workspace"]
            assert again["positions"] == first and again["points"] == 200  # replaced, not added
            session.show_workspace(150, seed=8)
            other = session.scene_state(points=True)["workspace"]["positions"]
            assert len(other) == 150 and other != first[:150]
    finally:
        hub.close_session(session)


def test_clear_a_new_robot_and_a_reconnecting_viewer(hub):
    session, _ = open_tab(hub)
    robot, l1, l2 = planar_2r()
    try:
        session.set_robot(robot)
        summary = session.show_workspace(400, seed=1)  # no viewer yet: sampled and kept for when one attaches
        assert summary["points"] == 400 and session.scene_state()["workspace"] is None
        browser = FakeViserClient(url(hub, session.sid))
        attached(session)
        assert wait_for(lambda: session.scene_state()["workspace"], what="the cloud on attach")["points"] == 400
        browser.close()
        wait_for(lambda: session.client is None, what="detach")
        with FakeViserClient(url(hub, session.sid)):  # the iframe reloaded: the cloud comes back
            attached(session)
            assert wait_for(lambda: session.scene_state()["workspace"], what="the cloud again")["points"] == 400
            assert session.clear_workspace() == {"shown": False, "points": 0}
            assert session.scene_state()["workspace"] is None
            assert session.clear_workspace() == {"shown": False, "points": 0}  # clearing twice is harmless
            session.show_workspace(300, seed=1)
            assert session.scene_state()["workspace"]["points"] == 300
            session.set_robot(load_robot("scara"))  # another robot: its scene starts without the old cloud
            assert session.scene_state()["workspace"] is None and session.workspace is None
            session.set_state(list(session.q))
            assert session.scene_state()["workspace"] is None
    finally:
        hub.close_session(session)


def test_a_workspace_before_a_robot_is_refused(hub):
    session, _ = open_tab(hub)
    try:
        with pytest.raises(ValueError, match="robot"):
            session.show_workspace(10)
    finally:
        hub.close_session(session)
