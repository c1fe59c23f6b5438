"""Classroom rooms in two browser contexts, an instructor and a student (issue 6's "Must show").

The student's page must show what the instructor's shows (robot, joint values, the opened derivation step, the
3D camera), computed by the student's own page session: the numbers are checked against the planar 3R's closed
form, the camera against what the student's viser holds on the server. A student who steps out explores alone
(nothing reaches the room); the instructor can hand control to the student and take it back.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from .support import SCREENSHOTS, local_only, scene_of, wait_until
from .test_page import numbers_T, open_page, set_joint, wait_for_robot

L1, L2, L3 = 1.0, 0.8, 0.5  # robots/planar-3r.yaml


def planar_3r_T(q) -> np.ndarray:
    """T0^3 of a planar 3R from first principles: rotation about z by q1+q2+q3, the tool at Σ l_i (c_1..i, s_1..i)."""
    angles = np.cumsum(q)
    T = np.eye(4)
    T[:2, :2] = [[math.cos(angles[2]), -math.sin(angles[2])], [math.sin(angles[2]), math.cos(angles[2])]]
    T[0, 3] = sum(length * math.cos(a) for length, a in zip((L1, L2, L3), angles))
    T[1, 3] = sum(length * math.sin(a) for length, a in zip((L1, L2, L3), angles))
    return T


@pytest.fixture
def student_context(browser):
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    context.set_default_timeout(60_000)
    local_only(context)
    yield context
    context.close()


def new_tab(context, base_url):
    tab = context.new_page()
    tab.errors = []
    tab.on("pageerror", lambda error: tab.errors.append(str(error)))
    tab.base_url = base_url
    return tab


def start_room(page, title: str = "") -> str:
    page.click("#room-start")
    page.fill("#room-title", title)
    page.press("#room-title", "Enter")  # the title field has the focus: Enter starts the room, as Start does
    code = page.locator("#room-card-code").inner_text()
    # the QR code is an image the server drew for this room's absolute join URL
    page.wait_for_function("document.querySelector('.room-card-qr').complete && document.querySelector('.room-card-qr').naturalWidth > 100")
    assert page.locator(".room-card-url").inner_text() == f"{page.base_url}/?room={code}"
    return code


def q_of(page) -> list[float]:
    return page.evaluate("window.dhlab.state.q.slice()")


def wait_for_q(page, q, timeout: float = 30.0) -> None:
    try:
        wait_until(lambda: np.allclose(q_of(page), q, atol=1e-9), timeout)
    except AssertionError:
        raise AssertionError(f"q stayed {q_of(page)}, expected {q}; bar: {page.locator('#room-bar').inner_text()!r}") from None


def test_a_student_follows_the_instructor_and_explores_alone(page, student_context):
    open_page(page)
    code = start_room(page)
    page.screenshot(path=str(SCREENSHOTS / "room-join-card.png"))
    page.click(".room-card button")

    student = new_tab(student_context, page.base_url)
    open_page(student, f"?room={code}")
    student.wait_for_selector("#room-bar[data-mode=following]")
    page.wait_for_function("document.querySelector('.room-members-count').textContent.includes('1 student, 1 following')")
    student.fill("#room-name", "Ada")
    student.dispatch_event("#room-name", "change")
    page.click(".room-members > summary")
    page.wait_for_selector(".room-member-list li:has-text('Ada')")
    page.wait_for_function("document.querySelector('.room-members-count').textContent.includes('1 student, 1 following')")
    page.click(".room-members > summary")

    # the instructor picks a robot and moves a joint: the student's own session computes the same arm
    page.select_option("#robot-picker", "planar-3r")
    wait_for_robot(page, "Planar 3R", 3)
    for index, value in enumerate((0.4, -0.9, 1.2)):
        set_joint(page, index, value)
    wait_for_q(page, [0.4, -0.9, 1.2])
    wait_for_robot(student, "Planar 3R", 3)
    wait_for_q(student, [0.4, -0.9, 1.2])
    wait_until(lambda: (T := numbers_T(student)) is not None and np.allclose(T, planar_3r_T([0.4, -0.9, 1.2]), atol=1e-9), 30)
    assert student.eval_on_selector_all("#sliders input[type=range]", "els => els.map(e => Number(e.value))") == pytest.approx([0.4, -0.9, 1.2])

    # the step the instructor opens is highlighted on the student's page
    page.wait_for_selector("section[data-kind=kinematics] details.step >> nth=2")
    page.locator("section[data-kind=kinematics] details.step").nth(2).locator("summary").click()
    title = page.locator("section[data-kind=kinematics] details.step").nth(2).locator(".step-name").inner_text()
    student.wait_for_function(
        "title => { const s = document.querySelector('#derivation details.step.current'); return s && s.open && s.querySelector('.step-name').textContent === title; }",
        arg=title,
    )

    # the instructor's camera reaches the student's 3D view (the student's viser holds it on the server)
    page.wait_for_function("window.dhlab.lastNumbers !== null")
    page.evaluate("window.dhlab.send({type: 'camera', position: [0.3, -3.2, 1.9], look_at: [0.2, 0.1, 0.0]})")
    wait_until(lambda: np.allclose(scene_of(student.base_url, student.evaluate("window.dhlab.sid"))["camera"]["position"], [0.3, -3.2, 1.9], atol=1e-3), 30)

    # stepping out: the student's own moves stay on the student's page, the room's go on without being applied
    student.click("#room-step-out")
    student.wait_for_selector("#room-bar[data-mode=exploring]")
    page.wait_for_function("document.querySelector('.room-members-count').textContent.includes('0 following')")
    set_joint(student, 0, -1.1)
    set_joint(page, 2, 0.3)
    wait_for_q(page, [0.4, -0.9, 0.3])
    wait_for_q(student, [-1.1, -0.9, 1.2])
    student.wait_for_timeout(1500)  # time for a leak to show
    assert q_of(page) == pytest.approx([0.4, -0.9, 0.3])
    assert q_of(student) == pytest.approx([-1.1, -0.9, 1.2])
    student.screenshot(path=str(SCREENSHOTS / "room-student-exploring.png"))

    # stepping back in applies the room's latest state
    student.click("#room-step-in")
    student.wait_for_selector("#room-bar[data-mode=following]")
    wait_for_q(student, [0.4, -0.9, 0.3])
    wait_until(lambda: (T := numbers_T(student)) is not None and np.allclose(T, planar_3r_T([0.4, -0.9, 0.3]), atol=1e-9), 30)
    student.screenshot(path=str(SCREENSHOTS / "room-student-following.png"))
    assert not page.errors and not student.errors


def test_control_handed_to_a_student_and_taken_back(page, student_context):
    open_page(page, "#robot=planar-3r&q=0.2,0.3,0.4")
    wait_for_robot(page, "Planar 3R", 3)
    code = start_room(page)
    page.click(".room-card button")
    student = new_tab(student_context, page.base_url)
    open_page(student, f"?room={code}")
    wait_for_robot(student, "Planar 3R", 3)
    wait_for_q(student, [0.2, 0.3, 0.4])

    page.click(".room-members > summary")
    page.locator(".room-hand").first.click()
    student.wait_for_selector("#room-bar[data-mode=driving]")
    page.wait_for_selector("#room-take-back")
    set_joint(student, 1, -0.7)
    wait_for_q(page, [0.2, -0.7, 0.4])  # the instructor's (projected) page follows the student's move
    wait_until(lambda: (T := numbers_T(page)) is not None and np.allclose(T, planar_3r_T([0.2, -0.7, 0.4]), atol=1e-9), 30)
    page.screenshot(path=str(SCREENSHOTS / "room-instructor-handed-control.png"))

    page.click("#room-take-back")
    student.wait_for_selector("#room-bar[data-mode=following]")
    # the former delegate's own controls are the room's again: greyed, inert, saying so
    student.wait_for_selector("#follow-lock:has-text('Step out to explore')")
    assert student.evaluate("document.querySelector('#q-1-value').closest('[inert]') !== null")
    assert q_of(student) == pytest.approx([0.2, -0.7, 0.4])
    set_joint(page, 0, -0.5)  # and the instructor drives again
    wait_for_q(student, [-0.5, -0.7, 0.4])
    assert not page.errors and not student.errors


def test_ended_and_unknown_rooms_say_so(page, student_context):
    open_page(page)
    code = start_room(page)
    page.click(".room-card button")
    student = new_tab(student_context, page.base_url)
    open_page(student, f"?room={code}")
    student.wait_for_selector("#room-bar[data-mode=following]")
    page.click("#room-end")
    page.click("#room-end-confirm")
    student.wait_for_selector("#room-bar[data-mode=ended]")
    assert "The instructor has ended the room." in student.locator("#room-bar").inner_text()
    page.wait_for_selector("#room-start")

    late = new_tab(student_context, page.base_url)
    open_page(late, "?room=ZZZ-ZZZ")
    late.wait_for_selector("#room-bar[data-mode=ended]")
    assert "has ended" in late.locator("#room-bar").inner_text()
    assert late.evaluate("window.dhlab.robot.name") == "Planar 2R"  # the page works on its own
