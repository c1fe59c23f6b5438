"""Switching the DH convention in the editor (issue 20): the 3D view follows the accepted robot both ways.

Oracle: the frames T0^k(q) are products of the textbook DH matrices written in ``tests/oracles.py`` (standard
A_i = Rz Tz Tx Rx, modified A_i = Rx Tx Rz Tz) from the robot file's numbers, never the app's kinematics; what the
3D view shows is read back from the server's scene for the tab (GET /api/sessions/{sid}/scene).
"""

from __future__ import annotations

import numpy as np
from PIL import Image  # Pillow comes with matplotlib (dev dependencies)

from app.model import load_robot
from tests.oracles import NumericDHRobot, first_principles_link_frames

from .support import SCREENSHOTS, rotation_of, scene_of, wait_until
from .test_page import open_page, sid_of, wait_for_robot

TIMEOUT = 60_000
P = {name: float(value) for name, value in load_robot("planar-2r").parameters.items()}
Q = [0.3, 0.9]


def planar_cells(convention: str) -> NumericDHRobot:
    """The 2R's cells (a = l1, l2; α = d = θ offset = 0) read in ``convention``: modified puts l1 before joint 1."""
    zeros = [0.0, 0.0]
    return NumericDHRobot(convention, ["R", "R"], [P["l1"], P["l2"]], zeros, zeros, zeros, [1.0, 1.0],
                          [[0.0] * 3] * 2, [np.eye(3).tolist()] * 2)


def wait_for_frames(page, frames: list[np.ndarray], timeout: float = 30.0) -> dict:
    """The tab's 3D scene holds exactly these frames (positions and orientations, 1e-6)."""
    def matches():
        scene = scene_of(page.base_url, sid_of(page))
        shown = scene["frames"]
        if not scene["connected"] or len(shown) != len(frames):
            return None
        for k, T in enumerate(frames, start=1):
            pose = shown[f"frame {k}"]
            if not np.allclose(pose["position"], T[:3, 3], atol=1e-6) or not np.allclose(rotation_of(pose["wxyz"]), T[:3, :3], atol=1e-6):
                return None
        return scene

    return wait_until(matches, timeout)


def accepted_convention(page, convention: str) -> None:
    page.wait_for_function("c => window.dhlab.robot && window.dhlab.robot.convention === c", arg=convention, timeout=TIMEOUT)


def viewer_shot(page, name: str) -> None:
    page.wait_for_timeout(1500)  # let viser draw the new scene
    page.locator("#viewer").screenshot(path=str(SCREENSHOTS / name))


def test_the_3d_view_follows_a_reinterpreted_convention_both_ways(page):
    open_page(page, f"#robot=planar-2r&q={Q[0]},{Q[1]}")
    wait_for_robot(page, "Planar 2R", 2)
    wait_for_frames(page, first_principles_link_frames(planar_cells("standard"), Q))
    viewer_shot(page, "convention-0-standard.png")
    page.select_option("#spec-convention", "modified")
    accepted_convention(page, "modified")
    modified = first_principles_link_frames(planar_cells("modified"), Q)
    assert not np.allclose(modified[-1], first_principles_link_frames(planar_cells("standard"), Q)[-1])
    wait_for_frames(page, modified)
    viewer_shot(page, "convention-1-modified.png")
    page.select_option("#spec-convention", "standard")
    accepted_convention(page, "standard")
    wait_for_frames(page, first_principles_link_frames(planar_cells("standard"), Q))
    viewer_shot(page, "convention-2-standard-again.png")
    # what the scene endpoint does not report, the joint axes' cylinders: back to standard, the view is drawn as it was
    # before the switch (a stale joint-1 cylinder left at the modified a_0 = l1 would differ near frame 1)
    assert changed_pixels("convention-0-standard.png", "convention-2-standard-again.png") < 0.002
    assert page.errors == []


def changed_pixels(first: str, second: str) -> float:
    """The fraction of pixels of two screenshots that differ visibly (by more than 40 of 255 in a channel)."""
    a = np.asarray(Image.open(SCREENSHOTS / first).convert("RGB"), dtype=int)
    b = np.asarray(Image.open(SCREENSHOTS / second).convert("RGB"), dtype=int)
    return float((np.abs(a - b).max(axis=2) > 40).mean()) if a.shape == b.shape else 1.0
