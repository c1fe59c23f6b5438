"""The drive-train lab tab (textbook problem 7): three drives side by side, the five-bar's decoupling, "Show in 3D".

The expected numbers are the closed forms of the five-bar, written here:
d12 = (m3 lc3 l2 − m4 lc4 l1) cos(q2 − q1), c112 = K sin(q2 − q1), c221 = −K sin(q2 − q1) (K the bracket),
every other c_ijk = 0; Decouple sets lc4 = m3 lc3 l2 / (m4 l1).
"""

from __future__ import annotations

import math

import numpy as np

from app.model import load_robot
from app.numeric.numeric_robot import NumericRobot

from .support import SCREENSHOTS, scene_of, wait_until
from .test_page import open_page, sid_of, wait_for_robot, wait_for_scene

TIMEOUT = 60_000
FIVE_BAR = "five-bar-parallelogram"
DRIVES = ("direct", "remote", "five-bar")


def knob(page, name: str) -> float:
    return float(page.get_attribute(f".lab-readout[data-knob={name}]", "data-value"))


def set_knob(page, name: str, value: float) -> None:
    """Move a lab slider as a student would (input while dragging, change on release)."""
    page.eval_on_selector(f"#lab-{name}", """(input, value) => {
        input.value = String(value);
        input.dispatchEvent(new Event('input', {bubbles: true}));
        input.dispatchEvent(new Event('change', {bubbles: true}));
    }""", value)


def closed_form(p: dict, q) -> tuple[float, np.ndarray]:
    k12 = p["m3"] * p["lc3"] * p["l2"] - p["m4"] * p["lc4"] * p["l1"]
    c = np.zeros((2, 2, 2))
    c[0, 0, 1] = k12 * math.sin(q[1] - q[0])
    c[1, 1, 0] = -k12 * math.sin(q[1] - q[0])
    return k12 * math.cos(q[1] - q[0]), c


def lab_parameters(page) -> dict:
    p = dict(load_robot(FIVE_BAR).parameters)  # l1, l2 as in the robot file; the knobs as shown
    p.update({name: knob(page, name) for name in ("m3", "lc3", "m4", "lc4")})
    return p


def shown_five_bar(page) -> tuple[float, np.ndarray, str]:
    """d12 and every c_ijk as the five-bar controls display them (full-precision data-value), and d12's text."""
    d12 = float(page.get_attribute("[data-five=d12]", "data-value"))
    c = np.zeros((2, 2, 2))
    for i in (1, 2):
        for j in (1, 2):
            for k in (1, 2):
                c[i - 1, j - 1, k - 1] = float(page.get_attribute(f"[data-five=c{i}{j}{k}]", "data-value"))
    return d12, c, page.inner_text("[data-five=d12]")


def wait_for_closed_form(page, q) -> tuple[float, np.ndarray]:
    """The lab shows the closed form at q and its current knob values (it re-evaluates after each change)."""
    def matches():
        if page.locator("[data-five=d12]").count() == 0:
            return None
        p = lab_parameters(page)
        d12, c = closed_form(p, q)
        shown_d12, shown_c, text = shown_five_bar(page)
        column = float(page.get_attribute(".lab-drive[data-drive=five-bar] .lab-d td[data-d='1,2']", "data-value"))
        ok = (math.isclose(shown_d12, d12, rel_tol=1e-9, abs_tol=1e-12) and math.isclose(column, d12, rel_tol=1e-9, abs_tol=1e-12)
              and np.allclose(shown_c, c, rtol=1e-9, atol=1e-12))
        return (d12, c, text) if ok else None

    d12, c, text = wait_until(matches, 30)
    assert math.isclose(float(text.split("=")[1].replace("−", "-")), d12, rel_tol=5e-4, abs_tol=1e-12), (text, d12)
    return d12, c


def test_lab_three_drives_decouple_and_show_in_3d(page):
    q = [0.4, 1.3]
    open_page(page, f"#robot=planar-2r&q={q[0]},{q[1]}")
    wait_for_robot(page, "Planar 2R", 2)
    assert page.locator(".lab-drive").count() == 0  # nothing is loaded before the tab is first shown
    page.click("#tab-lab")
    for key in DRIVES:
        column = page.locator(f".lab-drive[data-drive={key}]")
        column.locator(".lab-tau-row").nth(1).wait_for(timeout=TIMEOUT)
        column.locator(".lab-d td").nth(3).wait_for(timeout=TIMEOUT)
        assert column.locator(".lab-dh tbody tr").count() == 2
        assert column.locator(".lab-symbolic .katex").count() > 4
        # coupling terms are highlighted: d12 in D, every nonzero c_ijk, and τ terms of the other joint
        assert column.locator(".lab-terms li.lab-coupling[data-entry='1,2']").count() == 1
        assert column.locator(".lab-terms li.lab-coupling[data-christoffel]").count() >= 2
        assert column.locator(".lab-tau-row .lab-term.lab-coupling").count() >= 2
    assert page.locator(".lab-drive[data-drive=five-bar] .lab-bodies li").count() == 2
    # the remote drive's diagonal is constant; the direct drive's d11 depends on q2
    assert page.locator(".lab-drive[data-drive=direct] li.lab-varies[data-entry='1,1']").count() == 1
    assert page.locator(".lab-drive[data-drive=remote] li.lab-varies").count() == 0
    assert page.locator(".katex-error").count() == 0

    # numbers at the page's q: the direct drive's d12 = m2 (lc2² + l1 lc2 c2) + I2 (problem 8)
    assert page.evaluate("window.dhlab.state.q") == q
    v = load_robot("planar-2r").parameters
    direct_d12 = v["m2"] * (v["lc2"] ** 2 + v["l1"] * v["lc2"] * math.cos(q[1])) + v["I2"]
    wait_until(lambda: math.isclose(float(page.get_attribute(".lab-drive[data-drive=direct] .lab-d td[data-d='1,2']", "data-value") or "nan"),
                                    direct_d12, rel_tol=1e-9), 30)
    d12, c = wait_for_closed_form(page, q)
    assert abs(d12) > 1e-3 and np.abs(c).max() > 1e-3
    assert page.get_attribute(".lab-verdict", "data-verdict") == "coupled"
    assert "coupled" in page.inner_text(".lab-verdict")
    page.locator("#view-lab").screenshot(path=str(SCREENSHOTS / "lab-coupled.png"))

    # a slider and the main view's q both reach the numbers
    set_knob(page, "m3", 3.2)
    assert knob(page, "m3") == 3.2
    wait_for_closed_form(page, q)
    q = [-0.3, 0.8]
    page.click("#tab-derivation")  # moved while the lab is hidden: it catches up when shown again
    assert page.evaluate(f"window.dhlab.page.setJointValues({{q: {q}}})")
    # the main view has the new q (planar-2r: T0^1 has x = l1 c1, l1 = 1)
    page.wait_for_function(f"Math.abs(window.dhlab.lastNumbers.numbers.frames[0][0][3] - Math.cos({q[0]})) < 1e-12", timeout=TIMEOUT)
    page.click("#tab-lab")
    wait_for_closed_form(page, q)

    # Decouple: lc4 = m3 lc3 l2 / (m4 l1), then d12 and every c_ijk read 0 and the verdict says so
    p = lab_parameters(page)
    page.click(".lab-decouple")
    page.wait_for_function("document.querySelector('.lab-verdict').dataset.verdict === 'decoupled'", timeout=TIMEOUT)
    assert math.isclose(knob(page, "lc4"), p["m3"] * p["lc3"] * p["l2"] / (p["m4"] * p["l1"]), rel_tol=1e-12)
    assert "lc4" in page.inner_text(".lab-solve-note")
    d12, c = wait_for_closed_form(page, q)
    shown_d12, shown_c, text = shown_five_bar(page)
    assert shown_d12 == 0.0 and not shown_c.any() and text.split("=")[1].strip() == "0"
    assert all(t.split("=")[1].strip() == "0" for t in page.locator(".lab-five-numbers .lab-num").all_inner_texts())
    assert page.locator(".lab-drive[data-drive=five-bar] .lab-d td[data-d='1,2']").inner_text() == "0"
    assert "decoupled" in page.inner_text(".lab-verdict")
    assert page.locator(".lab-drive[data-drive=five-bar].lab-vanished").count() == 1
    page.locator("#view-lab").screenshot(path=str(SCREENSHOTS / "lab-decoupled.png"))

    # when lc4 would leave its slider's range (0 … 2 l4), Decouple solves for lc3 instead
    set_knob(page, "m4", 0.1)
    page.wait_for_function("document.querySelector('.lab-verdict').dataset.verdict === 'coupled'", timeout=TIMEOUT)
    p = lab_parameters(page)
    assert p["m3"] * p["lc3"] * p["l2"] / (p["m4"] * p["l1"]) > 2 * p["l4"]
    page.click(".lab-decouple")
    page.wait_for_function("document.querySelector('.lab-verdict').dataset.verdict === 'decoupled'", timeout=TIMEOUT)
    assert page.get_attribute(".lab-solve-note", "data-changed") == "lc3" and "lc3" in page.inner_text(".lab-solve-note")
    assert math.isclose(knob(page, "lc3"), p["m4"] * p["lc4"] * p["l1"] / (p["m3"] * p["l2"]), rel_tol=1e-12)
    assert knob(page, "lc4") == p["lc4"]
    wait_for_closed_form(page, q)
    set_knob(page, "m4", 1.5)
    set_knob(page, "lc3", 0.3)  # back to the decoupled set of the first Decouple (lc4 unchanged)
    page.wait_for_function("document.querySelector('.lab-verdict').dataset.verdict === 'decoupled'", timeout=TIMEOUT)

    # Show in 3D: the main view loads this five-bar, with the lab's parameters
    page.click(".lab-show")
    wait_for_robot(page, load_robot(FIVE_BAR).name, 2)
    spec = page.evaluate("window.dhlab.state.spec")
    assert spec["parameters"]["lc4"] == knob(page, "lc4") and spec["parameters"]["m3"] == 3.2
    page.wait_for_function("window.dhlab.lastNumbers.numbers.D && window.dhlab.lastNumbers.numbers.D[0][1] === 0", timeout=TIMEOUT)
    robot = NumericRobot.from_robot(load_robot(spec))
    wait_for_scene(page, robot, page.evaluate("window.dhlab.state.q"))
    before = scene_of(page.base_url, sid_of(page))["frames"]["frame 2"]["position"]
    moved = [0.9, 2.0]
    assert page.evaluate(f"window.dhlab.page.setJointValues({{q: {moved}}})")
    scene = wait_for_scene(page, robot, moved)
    assert not np.allclose(scene["frames"]["frame 2"]["position"], before, atol=1e-3)  # the parallelogram moved
    # the far corner of the parallelogram: l1 u(q1) + l2 u(q2)
    l1, l2 = spec["parameters"]["l1"], spec["parameters"]["l2"]
    corner = [l1 * math.cos(moved[0]) + l2 * math.cos(moved[1]), l1 * math.sin(moved[0]) + l2 * math.sin(moved[1])]
    assert np.allclose(scene["frames"]["frame 2"]["position"][:2], corner, atol=1e-6)
    wait_for_closed_form(page, moved)  # the lab follows the main view's q

    # a parameter changed in the lab reaches the main view's robot
    set_knob(page, "m4", 2.5)
    page.wait_for_function("window.dhlab.state.spec.parameters.m4 === 2.5 && window.dhlab.robot && window.dhlab.lastNumbers"
                           " && window.dhlab.lastNumbers.numbers.D[0][1] !== 0", timeout=TIMEOUT)
    d12, _ = wait_for_closed_form(page, moved)
    served = page.evaluate("window.dhlab.lastNumbers.numbers.D[0][1]")
    assert math.isclose(served, d12, rel_tol=1e-9)
    page.click(".lab-decouple")
    page.wait_for_function("document.querySelector('.lab-verdict').dataset.verdict === 'decoupled'", timeout=TIMEOUT)
    page.wait_for_function("window.dhlab.lastNumbers.numbers.D[0][1] === 0 && window.dhlab.state.spec.parameters.m4 === 2.5", timeout=TIMEOUT)
    assert page.locator(".katex-error").count() == 0
    assert page.errors == []
    figure(page, corner)


def figure(page, corner) -> None:
    """docs/lab.md's figure: a wider window, the 3D camera facing the x–y plane of the arm (y up, as in the book: the
    view turns the base frame so that gravity, −y, points down, i.e. base (x, y, z) is drawn at (x, −z, y))."""
    page.set_viewport_size({"width": 1920, "height": 1080})
    centre = [corner[0] / 2 + 0.1, 0.0, corner[1] / 2 + 0.1]
    page.evaluate("c => window.dhlab.send({type: 'camera', position: [c[0] + 0.35, c[1] - 1.5, c[2] + 0.45], look_at: c, up: [0, 0, 1]})", centre)
    try:  # viser's notice about software WebGL (headless Chromium) covers part of the view
        page.frame_locator("#viewer").locator(".mantine-Notification-closeButton").first.evaluate("button => button.click()", timeout=3000)
    except Exception:
        pass
    page.wait_for_timeout(2500)  # let the camera settle and the 3D view draw
    page.screenshot(path=str(SCREENSHOTS / "lab-five-bar-page.png"))
    page.set_viewport_size({"width": 1920, "height": 2400})  # the whole lab, for a look at every section
    page.wait_for_timeout(500)
    page.locator("#view-lab").screenshot(path=str(SCREENSHOTS / "lab-whole.png"))


def test_the_lab_does_not_open_at_the_coincidence_q1_equals_q2(page):
    """The main view at q1 = q2: the five-bar's c_ijk (K sin(q2 − q1)) would all read 0 there by coincidence, so the
    lab opens at its own q = (0.5, 1.2), says why, and follows the main view's q once it moves."""
    open_page(page, "#robot=planar-2r&q=0.7,0.7")
    wait_for_robot(page, "Planar 2R", 2)
    page.click("#tab-lab")
    d12, c = wait_for_closed_form(page, [0.5, 1.2])
    assert np.abs(c).max() > 1e-3 and abs(d12) > 1e-3  # the closed form's K sin 0.7, K cos 0.7
    largest = page.inner_text(".lab-verdict").split("max |c")[1]
    assert page.get_attribute(".lab-verdict", "data-verdict") == "coupled" and float(largest.split("=")[1]) > 1e-3
    line = page.inner_text(".lab-q")
    assert "(0.5, 1.2)" in line and "coincidence" in line and "(0.7, 0.7)" in line
    page.locator("#view-lab .lab-q").screenshot(path=str(SCREENSHOTS / "lab-opening-q.png"))
    # the main view's q moves: the lab follows it, and no longer explains a q of its own
    q = [0.2, 0.9]
    assert page.evaluate(f"window.dhlab.page.setJointValues({{q: {q}}})")
    wait_for_closed_form(page, q)
    page.wait_for_function("!document.querySelector('.lab-q').textContent.includes('coincidence')", timeout=TIMEOUT)
    assert page.errors == []
