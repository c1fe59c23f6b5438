"""Switching the DH convention in the editor (issue 20): it asks whether to reinterpret the cells or convert the
robot, does what was chosen, and the 3D view follows the accepted robot both ways.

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


def switch_convention(page, to: str, choice: str, shot: str | None = None) -> None:
    """Pick ``to`` in the editor's convention select and answer the dialog with ``choice`` (reinterpret / convert)."""
    page.select_option("#spec-convention", to)
    dialog = page.locator("dialog.convention-switch")
    dialog.wait_for(timeout=TIMEOUT)
    assert f"Reinterpret the cells as {to} parameters" in dialog.locator(".switch-reinterpret").inner_text()
    assert "Convert the robot (same arm, new table)" in dialog.locator(".switch-convert").inner_text()
    if shot:
        page.screenshot(path=str(SCREENSHOTS / shot))
    dialog.locator(f".switch-{choice}").click()
    dialog.wait_for(state="detached", timeout=TIMEOUT)


def numbers_T(page, expected: np.ndarray, timeout: float = 30.0) -> np.ndarray:
    """The numbers panel's T0^n once it equals ``expected`` (1e-9)."""
    def matches():
        T = page.evaluate("window.dhlab.lastNumbers && window.dhlab.lastNumbers.numbers.T")
        return T if T is not None and np.allclose(T, expected, atol=1e-9) else None

    return np.array(wait_until(matches, timeout))


def viewer_shot(page, name: str) -> None:
    page.wait_for_timeout(1500)  # let viser draw the new scene
    page.locator("#viewer").screenshot(path=str(SCREENSHOTS / name))


def test_the_3d_view_follows_a_reinterpreted_convention_both_ways(page):
    open_page(page, f"#robot=planar-2r&q={Q[0]},{Q[1]}")
    wait_for_robot(page, "Planar 2R", 2)
    wait_for_frames(page, first_principles_link_frames(planar_cells("standard"), Q))
    viewer_shot(page, "convention-0-standard.png")
    switch_convention(page, "modified", "reinterpret", shot="convention-dialog.png")
    accepted_convention(page, "modified")
    assert page.evaluate("window.dhlab.state.spec.joints.map((j) => j.a)") == ["l1", "l2"]  # the cells as typed
    modified = first_principles_link_frames(planar_cells("modified"), Q)
    assert not np.allclose(modified[-1], first_principles_link_frames(planar_cells("standard"), Q)[-1])
    wait_for_frames(page, modified)
    viewer_shot(page, "convention-1-modified.png")
    switch_convention(page, "standard", "reinterpret")
    accepted_convention(page, "standard")
    wait_for_frames(page, first_principles_link_frames(planar_cells("standard"), Q))
    viewer_shot(page, "convention-2-standard-again.png")
    assert page.errors == []
    # what the scene endpoint does not report, the joint axes' cylinders: back to standard, the view should be drawn as
    # it was before the switch (a stale joint-1 cylinder left at the modified a_0 = l1 differs near frame 1)
    changed = changed_pixels("convention-0-standard.png", "convention-2-standard-again.png")
    assert changed < 0.002, f"the view differs from the one before the switch in {changed:.2%} of its pixels"


def changed_pixels(first: str, second: str) -> float:
    """The fraction of pixels of two screenshots that differ visibly (by more than 40 of 255 in a channel)."""
    a = np.asarray(Image.open(SCREENSHOTS / first).convert("RGB"), dtype=int)
    b = np.asarray(Image.open(SCREENSHOTS / second).convert("RGB"), dtype=int)
    return float((np.abs(a - b).max(axis=2) > 40).mean()) if a.shape == b.shape else 1.0


# the articulated 6R's numbers (robots/articulated-6r-spherical-wrist.yaml), written out: a6 = α6 = 0, so its modified
# table needs no fixed tool transform and the converted robot's T0^6 is the original's
SIX = {"d1": 0.4, "a2": 0.5, "a3": 0.4, "d6": 0.1}
SIX_A = [0.0, SIX["a2"], SIX["a3"], 0.0, 0.0, 0.0]
SIX_ALPHA = [np.pi / 2, 0.0, 0.0, -np.pi / 2, np.pi / 2, 0.0]
SIX_D = [SIX["d1"], 0.0, 0.0, 0.0, 0.0, SIX["d6"]]
SIX_Q = [0.3, -0.5, 0.8, 0.4, 0.7, -0.2]


def six_r(convention: str) -> NumericDHRobot:
    """Standard: row i holds a_i, α_i; modified (Craig): row i holds a_{i−1}, α_{i−1} (a_0 = α_0 = 0)."""
    a, alpha = (SIX_A, SIX_ALPHA) if convention == "standard" else ([0.0, *SIX_A[:-1]], [0.0, *SIX_ALPHA[:-1]])
    return NumericDHRobot(convention, ["R"] * 6, a, alpha, SIX_D, [0.0] * 6, [1.0] * 6, [[0.0] * 3] * 6, [np.eye(3).tolist()] * 6)


def cell_values(page, key: str) -> list[float]:
    """The editor's column ``key`` as numbers (its names replaced by the robot file's values)."""
    cells = page.evaluate(f"window.dhlab.state.spec.joints.map((j) => j['{key}'])")
    names = {**SIX, "pi": np.pi}
    return [float(eval(cell.replace("^", "**"), {"__builtins__": {}}, names)) for cell in cells]  # noqa: S307 (test's own data)


def test_converting_the_robot_keeps_the_arm_both_ways(page):
    open_page(page, "#robot=articulated-6r-spherical-wrist&q=" + ",".join(map(str, SIX_Q)))
    wait_for_robot(page, "Articulated 6R with spherical wrist", 6)
    original = first_principles_link_frames(six_r("standard"), SIX_Q)
    numbers_T(page, original[-1])
    switch_convention(page, "modified", "convert")
    accepted_convention(page, "modified")
    # the table is the converted one: a and α moved one row down (the row mapping written above)
    np.testing.assert_allclose(cell_values(page, "a"), six_r("modified").a, atol=1e-12)
    np.testing.assert_allclose(cell_values(page, "alpha"), six_r("modified").alpha, atol=1e-12)
    converted = first_principles_link_frames(six_r("modified"), SIX_Q)
    np.testing.assert_allclose(converted[-1], original[-1], atol=1e-12)  # the oracle's own check: the same arm
    T = numbers_T(page, original[-1])  # the page's numbers for the converted robot: T0^6 as before
    np.testing.assert_allclose(T, converted[-1], atol=1e-9)
    wait_for_frames(page, converted)
    assert "same T0^6" in page.locator(".convention-note").inner_text()
    assert page.locator("#spec-convention").input_value() == "modified"
    page.screenshot(path=str(SCREENSHOTS / "convention-converted.png"))

    switch_convention(page, "standard", "convert")
    accepted_convention(page, "standard")
    np.testing.assert_allclose(cell_values(page, "a"), SIX_A, atol=1e-12)
    np.testing.assert_allclose(cell_values(page, "alpha"), SIX_ALPHA, atol=1e-12)
    numbers_T(page, original[-1])
    wait_for_frames(page, original)
    # Undo goes back one conversion at a time
    page.click("#undo")
    accepted_convention(page, "modified")
    numbers_T(page, original[-1])
    assert page.errors == []


def test_converting_a_planar_2r_names_the_tool_transform_it_cannot_hold(page):
    """The 2R's last row has a2 = l2: a modified table ends at joint 2, and T0^2(standard) = T0^2(modified) · Tx(l2)."""
    open_page(page, f"#robot=planar-2r&q={Q[0]},{Q[1]}")
    wait_for_robot(page, "Planar 2R", 2)
    switch_convention(page, "modified", "convert")
    accepted_convention(page, "modified")
    zeros = [0.0, 0.0]
    converted = NumericDHRobot("modified", ["R", "R"], [0.0, P["l1"]], zeros, zeros, zeros, [1.0, 1.0], [[0.0] * 3] * 2,
                               [np.eye(3).tolist()] * 2)
    tool = np.eye(4)
    tool[0, 3] = P["l2"]
    expected = first_principles_link_frames(converted, Q)[-1]
    np.testing.assert_allclose(expected @ tool, first_principles_link_frames(planar_cells("standard"), Q)[-1], atol=1e-12)
    numbers_T(page, expected)
    note = page.locator(".convention-note").inner_text()
    assert "T_tool" in note and "l2" in note
    # Cancel leaves everything as it was
    page.select_option("#spec-convention", "standard")
    page.locator("dialog.convention-switch .switch-cancel").click()
    page.locator("dialog.convention-switch").wait_for(state="detached", timeout=TIMEOUT)
    assert page.locator("#spec-convention").input_value() == "modified"
    assert page.evaluate("window.dhlab.state.spec.convention") == "modified"
    assert page.errors == []
