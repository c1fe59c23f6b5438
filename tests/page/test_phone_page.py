"""A student's phone and a tablet (issue 19): Chromium's mobile emulation with touch against a live server.

What is checked is what a student holding the phone would see: the page never scrolls sideways on any built-in
robot, the 3D arm fills the width of the first screen with nothing of viser's over it, controls are big enough to
tap, a drag or a pinch in the 3D view turns the camera (the server's viser holds the new camera) and never scrolls
or zooms the page, and a room followed from the phone brings the instructor's robot, joint values (checked against
the planar 3R's closed form), step and camera.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.model import load_robot
from app.model.spec import builtin_robot_ids

from .support import SCREENSHOTS, local_only, scene_of, wait_until
from .test_page import READY_TIMEOUT, numbers_T, open_page, set_joint, wait_for_robot
from .test_rooms_page import new_tab, planar_3r_T, start_room, wait_for_q

PHONE = {"viewport": {"width": 390, "height": 844}, "is_mobile": True, "has_touch": True}   # a 6.1" phone in CSS px
TABLET = {"viewport": {"width": 820, "height": 1180}, "is_mobile": True, "has_touch": True}  # a 10.9" tablet, portrait
DEVICES = {"phone": PHONE, "tablet": TABLET}

# content wider than the screen, and the elements that stick out (not counting those inside a box that scrolls)
OVERFLOW = """() => {
  const width = document.documentElement.clientWidth;
  const scrolls = (e) => { for (let p = e.parentElement; p; p = p.parentElement) { const o = getComputedStyle(p).overflowX;
    if (o === 'auto' || o === 'scroll' || o === 'hidden') return true; } return false; };
  const out = [...document.querySelectorAll('body *')].filter((e) => { const r = e.getBoundingClientRect();
    return r.width > 0 && (r.right > width + 0.5 || r.left < -0.5) && !scrolls(e); });
  return {excess: document.documentElement.scrollWidth - width,
          offenders: out.slice(0, 8).map((e) => `${e.tagName.toLowerCase()}.${e.className} ${Math.round(e.getBoundingClientRect().right)}`)};
}"""

# visible controls a finger taps, smaller than 44 CSS px high
SMALL_TARGETS = """() => [...document.querySelectorAll('button, select, summary, a.button, [role=tab], input:not([type=checkbox]):not([type=radio]):not([type=file]), label:has(> input[type=checkbox])')]
  .filter((e) => { const r = e.getBoundingClientRect(); return r.width > 0 && r.height > 0 && getComputedStyle(e).visibility !== 'hidden'; })
  .filter((e) => e.getBoundingClientRect().height < 43.5)
  .map((e) => `${e.tagName.toLowerCase()}#${e.id}.${e.className} "${e.textContent.trim().slice(0, 30)}" ${e.getBoundingClientRect().height.toFixed(1)}px`)"""


@pytest.fixture
def device(browser, server, request):
    """A tab in a fresh mobile context; ``request.param`` names the device (phone unless parametrized)."""
    context = browser.new_context(**DEVICES[getattr(request, "param", "phone")])
    context.set_default_timeout(60_000)
    local_only(context)
    tab = new_tab(context, server)
    yield tab
    context.close()


def open_sections(tab) -> None:
    """Tap every closed labelled section open, as a student looking for the DH table would."""
    # only the sections shown: a toggle inside a part that is hidden (e.g. one that applies in a room) cannot be tapped
    closed = tab.locator(".section-toggle[aria-expanded=false]:visible")
    for _ in range(tab.locator(".section-toggle").count()):
        if closed.count() == 0:
            break
        closed.first.tap()
    tab.wait_for_function("[...document.querySelectorAll('.section-toggle')].every((t) => t.getAttribute('aria-expanded') === 'true' || !t.offsetParent)")


def viewer_frame(tab):
    return next(frame for frame in tab.frames if "/viser/" in frame.url)


def wait_for_canvas(tab):
    tab.wait_for_function("document.querySelector('#viewer').contentDocument?.querySelector('canvas')", timeout=READY_TIMEOUT)
    return viewer_frame(tab)


def camera_of(tab):
    return scene_of(tab.base_url, tab.evaluate("window.dhlab.sid")).get("camera")


@pytest.mark.parametrize("device", ["phone", "tablet"], indirect=True)
def test_nothing_scrolls_sideways_on_any_builtin_robot(device):
    tab = device
    open_page(tab)
    open_sections(tab)
    for robot_id in builtin_robot_ids():
        robot = load_robot(robot_id)
        tab.select_option("#robot-picker", robot_id)
        wait_for_robot(tab, robot.name, len(robot.joints))
        # the kinematics derivation typeset: its matrices are the widest things on the page
        tab.wait_for_function("document.querySelector('section[data-kind=kinematics] .step-math .katex')", timeout=120_000)
        tab.wait_for_timeout(300)
        overflow = tab.evaluate(OVERFLOW)
        assert overflow["excess"] <= 0 and not overflow["offenders"], (robot_id, overflow)
    for tab_name in ("conventions", "lab"):  # the other right-hand views, on the last robot
        tab.locator(f"[data-tab={tab_name}]").tap()
        tab.wait_for_timeout(1500)
        overflow = tab.evaluate(OVERFLOW)
        assert overflow["excess"] <= 0 and not overflow["offenders"], (tab_name, overflow)
    assert tab.evaluate("window.scrollX") == 0
    assert not tab.errors


def test_a_phone_shows_the_arm_first_with_controls_sized_for_a_finger(device):
    tab = device
    open_page(tab)
    frame = wait_for_canvas(tab)
    tab.wait_for_timeout(2000)  # viser lays out its panel after connecting
    height, width = tab.evaluate("[innerHeight, innerWidth]")
    viewer = tab.locator("#viewer").bounding_box()
    # the 3D view comes first, fills the width and sits wholly in the first screen
    assert viewer["y"] < 0.2 * height and viewer["y"] + viewer["height"] <= height
    assert viewer["width"] >= 0.95 * width and viewer["height"] >= 0.4 * height
    canvas = frame.evaluate("(() => { const r = document.querySelector('canvas').getBoundingClientRect(); return [r.width, r.height]; })()")
    assert canvas[0] >= 0.99 * viewer["width"] and canvas[1] >= 0.99 * viewer["height"]
    # nothing of viser's lies over the canvas (its phone layout opens a control sheet over the bottom)
    for fx, fy in ((0.5, 0.5), (0.5, 0.93), (0.85, 0.9), (0.15, 0.95), (0.85, 0.1), (0.3, 0.25)):  # (0.3, 0.25): its WebGL notice
        hit = frame.evaluate(f"document.elementFromPoint(innerWidth * {fx}, innerHeight * {fy})?.tagName")
        assert hit == "CANVAS", (fx, fy, hit)
    # then the numbers, then the joints; the DH editor behind a labelled section
    tops = {
        name: tab.locator(selector).bounding_box()["y"] for name, selector in (("numbers", ".panel-numbers"), ("joints", ".panel-joints"), ("dh", ".panel-dh"))
    }
    assert viewer["y"] < tops["numbers"] < tops["joints"] < tops["dh"]
    assert not tab.locator("#dh-editor").is_visible()
    assert tab.locator(".panel-dh .section-toggle").inner_text().startswith("DH table")
    tab.screenshot(path=str(SCREENSHOTS / "phone-first-screen.png"))

    # controls a finger taps are at least 44 px high, with everything opened; values bring up a numeric keypad
    open_sections(tab)
    small = tab.evaluate(SMALL_TARGETS)
    assert not small, small
    assert tab.evaluate("[...document.querySelectorAll('#sliders input:not([type=range])')].every((i) => i.type === 'number')")
    assert tab.evaluate("getComputedStyle(document.querySelector('.copy-latex')).opacity") == "1"  # no hover needed
    assert not tab.errors


def touch(cdp, kind: str, points) -> None:
    cdp.send("Input.dispatchTouchEvent", {"type": kind, "touchPoints": [{"x": x, "y": y, "id": i} for i, (x, y) in enumerate(points)]})


def test_dragging_and_pinching_the_3d_view_turn_the_camera_not_the_page(device):
    tab = device
    open_page(tab)
    wait_for_canvas(tab)
    tab.wait_for_timeout(2000)
    before = wait_until(lambda: camera_of(tab), 30)
    box = tab.locator("#viewer").bounding_box()
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    cdp = tab.context.new_cdp_session(tab)
    # one finger drags down and across the view: the page would scroll if the touches reached it (not as far as
    # the pole: there camera-controls ignores the pinch below)
    touch(cdp, "touchStart", [(cx, cy - 100)])
    for step in range(1, 11):
        touch(cdp, "touchMove", [(cx + 8 * step, cy - 100 + 6 * step)])
        tab.wait_for_timeout(30)
    touch(cdp, "touchEnd", [])
    turned = wait_until(lambda: (c := camera_of(tab)) and not np.allclose(c["position"], before["position"], atol=1e-4) and c, 30)
    assert tab.evaluate("[scrollX, scrollY]") == [0, 0]
    # two fingers spread apart: viser zooms, the page does not
    touch(cdp, "touchStart", [(cx - 30, cy)])  # as fingers land: one, then the second (camera-controls waits for it)
    touch(cdp, "touchStart", [(cx - 30, cy), (cx + 30, cy)])
    for step in range(1, 11):
        touch(cdp, "touchMove", [(cx - 30 - 8 * step, cy - 4 * step), (cx + 30 + 8 * step, cy + 4 * step)])
        tab.wait_for_timeout(30)
    touch(cdp, "touchEnd", [])
    wait_until(lambda: (c := camera_of(tab)) and not np.allclose(c["position"], turned["position"], atol=1e-4), 30)
    assert tab.evaluate("[scrollX, scrollY, visualViewport.scale]") == [0, 0, 1]
    assert not tab.errors


def test_a_room_followed_from_a_phone(page, device):
    """The instructor on a laptop, the student on a phone: robot, q, step and camera arrive; Step out is one tap."""
    student = device
    open_page(page)
    code = start_room(page, "Lecture 5: the Jacobian")
    page.click(".room-card button")
    page.select_option("#robot-picker", "planar-3r")
    wait_for_robot(page, "Planar 3R", 3)
    for index, value in enumerate((0.5, -0.8, 0.9)):
        set_joint(page, index, value)

    open_page(student, f"?room={code}")
    student.wait_for_selector("#room-bar[data-mode=following]")
    wait_for_robot(student, "Planar 3R", 3)
    wait_for_q(student, [0.5, -0.8, 0.9])
    wait_until(lambda: (T := numbers_T(student)) is not None and np.allclose(T, planar_3r_T([0.5, -0.8, 0.9]), atol=1e-9), 30)
    assert "Lecture 5: the Jacobian" in student.locator("#room-bar").inner_text()

    # the instructor opens a step: on the phone it opens right under the 3D view, which stays where it was
    page.wait_for_selector("section[data-kind=kinematics] details.step >> nth=3")
    step = page.locator("section[data-kind=kinematics] details.step").nth(3)
    step.locator("summary").click()
    title = step.locator(".step-name").inner_text()
    student.wait_for_function(
        "title => { const s = document.querySelector('#derivation details.step.current'); return s && s.open && s.querySelector('.step-name').textContent === title; }",
        arg=title,
    )
    height = student.evaluate("innerHeight")
    viewer = student.locator("#viewer").bounding_box()
    shown = student.locator("#derivation details.step.current .step-title").bounding_box()
    assert student.evaluate("scrollY") == 0 and viewer["y"] >= 0
    assert viewer["y"] + viewer["height"] <= shown["y"] < height  # the step is in the first screen, below the view
    bar = student.locator("#room-bar").bounding_box()
    assert bar["y"] + bar["height"] <= height + 0.5 and bar["y"] > viewer["y"] + viewer["height"]  # the bar is on screen

    # the instructor's camera reaches the phone's 3D view
    page.evaluate("window.dhlab.send({type: 'camera', position: [0.4, -3.0, 2.1], look_at: [0.3, 0.1, 0.0]})")
    wait_until(lambda: (c := camera_of(student)) and np.allclose(c["position"], [0.4, -3.0, 2.1], atol=1e-3), 30)
    wait_for_canvas(student)
    student.wait_for_timeout(1000)
    student.screenshot(path=str(SCREENSHOTS / "phone-following.png"))

    # the bar stays on screen when the student scrolls down to the joints
    student.evaluate("window.scrollTo(0, document.documentElement.scrollHeight)")
    student.wait_for_timeout(300)
    bar = student.locator("#room-bar").bounding_box()
    assert student.evaluate("scrollY") > 0 and 0 <= bar["y"] and bar["y"] + bar["height"] <= height + 0.5

    # one tap steps out: the phone's own moves then stay on the phone
    student.locator("#room-step-out").tap()
    student.wait_for_selector("#room-bar[data-mode=exploring]")
    set_joint(student, 0, -1.0)
    wait_for_q(student, [-1.0, -0.8, 0.9])
    student.wait_for_timeout(1000)
    assert page.evaluate("window.dhlab.state.q[0]") == pytest.approx(0.5)
    assert not page.errors and not student.errors
