"""The teaching page in Debian's Chromium against a live ``dhlab serve`` on 127.0.0.1 (issue 4's "Must show").

What the 3D view shows is checked on the server side: the frame poses the
server's viser holds for that tab's client (``GET /api/sessions/{sid}/scene``),
compared with the numeric forward kinematics at the slider values.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from app.model import load_robot
from app.model.spec import builtin_robot_ids
from app.numeric.numeric_robot import NumericRobot

from .support import SCREENSHOTS, project, rotation_of, scene_of, wait_until

READY_TIMEOUT = 60_000  # ms: the first robot compiles and the scene connects while the server warms its cache


def open_page(page, fragment: str = "") -> None:
    page.goto(page.base_url + "/" + fragment)
    page.wait_for_function("document.body.dataset.ready === '1'", timeout=READY_TIMEOUT)


def wait_for_robot(page, name: str, dof: int) -> None:
    """The server accepted the robot, its sliders are built and numbers for it are shown."""
    page.wait_for_function(
        """([name, dof]) => window.dhlab.robot && window.dhlab.robot.name === name
             && document.querySelectorAll('#sliders input[type=range]').length === dof
             && window.dhlab.lastNumbers && window.dhlab.lastNumbers.numbers.frames.length === dof""",
        arg=[name, dof], timeout=READY_TIMEOUT)


def sid_of(page) -> str:
    return page.evaluate("window.dhlab.sid")


def slider_values(page) -> list[float]:
    return page.eval_on_selector_all("#sliders input[type=range]", "els => els.map(e => Number(e.value))")


def page_q(page) -> list[float]:
    """The page's joint values (the sliders show them rounded to their step: a Panda's home -0.785398 as -0.785)."""
    return page.evaluate("window.dhlab.state.q")


def set_joint(page, index: int, value: float) -> None:
    """Type a value into joint ``index``'s number box, as a student would."""
    box = page.locator(f"#q-{index}-value")
    box.fill(f"{value}")
    box.dispatch_event("change")


def wait_for_scene(page, robot: NumericRobot, q, timeout: float = 30.0) -> dict:
    """The server's scene for this tab holds T0^k(q) for every frame k (positions and orientations)."""
    expected = robot.frames(q)

    def matches():
        scene = scene_of(page.base_url, sid_of(page))
        frames = scene["frames"]
        if not scene["connected"] or len(frames) != robot.n:
            return None
        for k, T in enumerate(expected, start=1):
            pose = frames[f"frame {k}"]
            if not np.allclose(pose["position"], T[:3, 3], atol=1e-6) or not np.allclose(rotation_of(pose["wxyz"]), T[:3, :3], atol=1e-6):
                return None
        return scene

    return wait_until(matches, timeout)


def wait_for_numbers(page, T_expected, timeout: float = 30.0) -> None:
    """The numbers panel's last message holds T0^n = T_expected (the page has caught up with its sliders)."""
    wait_until(lambda: (T := numbers_T(page)) is not None and np.allclose(T, T_expected, atol=1e-9), timeout)


def numbers_T(page) -> list[list[float]]:
    return page.evaluate("window.dhlab.lastNumbers && window.dhlab.lastNumbers.numbers.T")


def test_page_loads_with_derivation_rendered_and_no_errors(page):
    open_page(page)
    page.wait_for_selector("#derivation .step", timeout=READY_TIMEOUT)
    assert page.locator("#derivation .step").count() >= 5
    assert page.locator(".katex").count() > 0
    assert page.locator(".katex-error").count() == 0
    assert page.locator("#numbers [data-number=T]").count() == 1
    page.screenshot(path=str(SCREENSHOTS / "page-planar-2r.png"))
    assert page.errors == []


def test_every_builtin_robot_moves_numbers_and_scene(page):
    """Pick each built-in robot in turn in one tab, as a student browsing them would."""
    open_page(page)
    for robot_id in builtin_robot_ids():
        page.select_option("#robot-picker", robot_id)
        robot = NumericRobot.from_robot(load_robot(robot_id))
        wait_for_robot(page, load_robot(robot_id).name, robot.n)
        q0 = page_q(page)
        wait_for_scene(page, robot, q0)
        lower, upper = robot.limits[0]
        target = round(q0[0] + 0.25 * (upper - lower), 2)
        set_joint(page, 0, target)
        q1 = page_q(page)
        assert q1[0] == pytest.approx(target, abs=1e-9) and q1[1:] == q0[1:], robot_id
        wait_for_numbers(page, robot.end_pose(q1))
        shown = [float(v) for v in re.findall(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?", page.locator("#numbers [data-number=T]").inner_text())]
        x = robot.end_pose(q1)[0, 3]
        assert any(abs(v - x) <= 1e-3 * max(1.0, abs(x)) for v in shown), robot_id  # the panel shows the new x
        wait_for_scene(page, robot, q1)
    assert page.locator(".katex-error").count() == 0
    assert page.errors == []


def test_bad_cell_shows_the_servers_message_and_keeps_the_rest(page):
    open_page(page)
    theta = page.locator('[data-loc=\'["joints",1,"theta"]\']')
    a = page.locator('[data-loc=\'["joints",0,"a"]\']')
    a_before = a.input_value()
    theta.fill("q2 + foo(1)")
    error = page.locator(".cell-error")
    error.first.wait_for(timeout=10_000)
    assert "unknown function 'foo'" in error.first.inner_text()
    assert theta.input_value() == "q2 + foo(1)"  # the student's text is kept for fixing
    assert a.input_value() == a_before
    assert page.locator("#sliders input[type=range]").count() == 2  # the last good robot stays usable
    page.screenshot(path=str(SCREENSHOTS / "page-bad-cell.png"))
    theta.fill("q2")
    page.wait_for_function("document.querySelectorAll('.cell-error').length === 0", timeout=10_000)


def test_wrist_singularity_banner_on_the_6r(page):
    open_page(page, "#robot=articulated-6r-spherical-wrist")
    page.wait_for_function("document.querySelectorAll('#sliders input[type=range]').length === 6", timeout=READY_TIMEOUT)
    for index, value in enumerate([0.2, 0.4, 0.6, 0.1, 0.8, 0.3]):
        set_joint(page, index, value)
    page.wait_for_function("document.querySelector('#banner').hidden", timeout=10_000)
    set_joint(page, 4, 0.0)
    banner = page.locator("#banner")
    banner.wait_for(state="visible", timeout=20_000)
    page.wait_for_function("document.querySelector('#banner').innerText.includes('wrist singularity')", timeout=30_000)
    text = banner.inner_text()
    assert "axes 4 and 6 are aligned" in text
    page.wait_for_selector("#derivation .step", timeout=READY_TIMEOUT)
    page.screenshot(path=str(SCREENSHOTS / "page-wrist-singularity.png"))
    set_joint(page, 4, 0.05)  # 0.05 rad = 2.86°: the banner says how far
    page.wait_for_function("document.querySelector('#banner').innerText.includes('2.9')", timeout=10_000)
    assert page.errors == []


def settled_camera(page) -> dict:
    """The scene once the browser reports a camera that has stopped moving (viser animates to a new pose): the
    same camera read four times over about a second (on a loaded machine the reports of a moving camera can be
    further apart than one interval)."""
    reads = []

    def settled():
        scene = scene_of(page.base_url, sid_of(page))
        camera = scene["camera"]
        reads.append(camera)
        still = camera and camera["image_width"] > 0 and len(reads) >= 4 and all(read == camera for read in reads[-4:])
        return still and scene

    return wait_until(settled, 30, interval=0.3)


def test_dragging_the_tool_gizmo_moves_the_sliders(page):
    open_page(page, "#robot=planar-2r&q=0.3,0.9")
    robot = NumericRobot.from_robot(load_robot("planar-2r"))
    scene = wait_for_scene(page, robot, [0.3, 0.9])
    scene = settled_camera(page)
    box = page.locator("#viewer").bounding_box()
    gizmo = scene["gizmo"]
    handle = np.asarray(gizmo["position"]) + 0.7 * gizmo["scale"] * rotation_of(gizmo["wxyz"])[:, 0]  # on its x arrow
    x, y = project(scene["camera"], rotation_of(gizmo["display_wxyz"]) @ handle)  # base frame → the screen's world
    before = slider_values(page)
    page.mouse.move(box["x"] + x, box["y"] + y)
    page.mouse.down()
    for step in range(1, 11):
        page.mouse.move(box["x"] + x - 6 * step, box["y"] + y + 4 * step)
        page.wait_for_timeout(40)
    page.mouse.up()

    def sliders_show_the_servers_q():  # the sliders show the configuration IK reached (to their step)
        server_q = scene_of(page.base_url, sid_of(page))["q"]
        after = slider_values(page)
        return np.allclose(after, server_q, atol=0.02) and max(abs(a - b) for a, b in zip(after, before)) > 0.05 and after

    after = wait_until(sliders_show_the_servers_q, 20)
    wait_for_scene(page, robot, scene_of(page.base_url, sid_of(page))["q"])
    assert robot.end_pose(after)[:2, 3] != pytest.approx(robot.end_pose(before)[:2, 3], abs=1e-3)


def test_reload_restores_the_robot_and_the_joint_values(page):
    open_page(page, "#robot=planar-3r")
    page.wait_for_function("document.querySelectorAll('#sliders input[type=range]').length === 3", timeout=READY_TIMEOUT)
    set_joint(page, 1, 0.7)
    set_joint(page, 2, -0.4)
    page.wait_for_timeout(600)  # the state is saved on a short debounce
    page.reload()
    page.wait_for_function("document.body.dataset.ready === '1'", timeout=READY_TIMEOUT)
    assert slider_values(page)[1:] == pytest.approx([0.7, -0.4])
    assert page.locator("#robot-picker").input_value() == "planar-3r"
    robot = NumericRobot.from_robot(load_robot("planar-3r"))
    wait_for_scene(page, robot, slider_values(page))


def test_a_link_reproduces_an_edited_robot_in_a_new_browser(page, browser, server):
    open_page(page)
    a = page.locator('[data-loc=\'["parameters","l1"]\']')
    a.fill("1.5")
    set_joint(page, 0, 0.0)
    set_joint(page, 1, 0.5)
    page.wait_for_function("location.hash.includes('spec=') && /[#&]q=0(\\.0+)?,0\\.5(&|$)/.test(location.hash)", timeout=20_000)
    link = page.evaluate("location.href")
    other = browser.new_context(viewport={"width": 1200, "height": 800})
    try:
        fresh = other.new_page()
        fresh.goto(link)
        fresh.wait_for_function("document.body.dataset.ready === '1'", timeout=READY_TIMEOUT)
        # T0^2 of the planar 2R with l1 = 1.5, l2 = 0.8 at q = (0, 0.5), from first principles (the first numbers
        # may be of the robot before the link's q is applied: the page's numbers at the end)
        wait_until(lambda: (T := numbers_T(fresh)) is not None and T[0][3] == pytest.approx(1.5 + 0.8 * math.cos(0.5))
                   and T[1][3] == pytest.approx(0.8 * math.sin(0.5)), 30)
        assert page_q(fresh) == pytest.approx([0.0, 0.5])
    finally:
        other.close()


def test_two_tabs_have_their_own_scenes(context, server):
    first, second = context.new_page(), context.new_page()
    for tab, fragment in ((first, "#robot=planar-2r"), (second, "#robot=puma560")):
        tab.base_url = server
        open_page(tab, fragment)
    planar = NumericRobot.from_robot(load_robot("planar-2r"))
    puma = NumericRobot.from_robot(load_robot("puma560"))
    wait_for_scene(first, planar, slider_values(first))
    wait_for_scene(second, puma, slider_values(second))
    set_joint(first, 0, 1.0)
    wait_for_scene(first, planar, slider_values(first))
    assert scene_of(server, sid_of(second))["robot"] == "PUMA 560" or len(scene_of(server, sid_of(second))["frames"]) == 6
    wait_for_scene(second, puma, slider_values(second), timeout=5)  # untouched by the first tab's move


def test_projector_mode_fills_the_screen_with_the_view_and_a_step(page):
    open_page(page, "#robot=articulated-6r-spherical-wrist")
    page.wait_for_selector("#derivation .step", timeout=READY_TIMEOUT)
    page.locator("body").press("p")
    assert page.evaluate("document.body.classList.contains('projector')")
    viewer = page.locator("#viewer").bounding_box()
    assert viewer["width"] * viewer["height"] > 0.3 * 1440 * 900
    current = page.locator("#derivation .step.current")
    current.locator(".katex").first.wait_for(timeout=10_000)  # the projected step is typeset, not LaTeX source
    assert "\\begin{" not in current.inner_text()
    page.screenshot(path=str(SCREENSHOTS / "page-projector.png"))
    page.keyboard.press("Escape")
    assert not page.evaluate("document.body.classList.contains('projector')")
