"""The "IK solutions" control under the 3D view (issue 17, part 3), in Chromium against a live ``dhlab serve``.

Oracles written here, not taken from the code under test: the PUMA 560's standard DH table (Corke's numbers,
as robots/puma560.yaml documents them) multiplied out by tests.oracles' first-principles product: every listed
q must reach the page's own T0^6, and each ghost the server's scene holds must pass through the frame origins
of its solution with its tool triad at that solution's T0^6.  On s5 = 0 the closed form loses one solution of
the wrist (θ4 ± θ6 only): the list is shorter and names it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.oracles import NumericDHRobot, first_principles_link_frames

from .support import SCREENSHOTS, rotation_of, scene_of, wait_until
from .test_page import open_page, page_q, sid_of, slider_values, wait_for_robot

TIMEOUT = 60_000
PUMA = NumericDHRobot("standard", ["R"] * 6, a=[0, 0.4318, 0.0203, 0, 0, 0],
                      alpha=[math.pi / 2, 0, -math.pi / 2, math.pi / 2, -math.pi / 2, 0], d=[0, 0, 0.15005, 0.4318, 0, 0],
                      theta=[0] * 6, mass=[0] * 6, com=[[0, 0, 0]] * 6, inertia=[np.zeros((3, 3))] * 6)
Q = [0.3, -0.4, 0.5, 0.6, 0.7, 0.8]
LISTED = "(window.dhlab.ik.answer ? window.dhlab.ik.answer.solutions.length : 0)"


def listed(page) -> dict:
    return page.evaluate("window.dhlab.ik.answer")


def rows(page) -> list[str]:
    return page.eval_on_selector_all("#ik-solutions .ik-solution", "els => els.map(e => e.innerText)")


def test_every_puma_solution_is_listed_ghosted_and_can_be_taken(page):
    open_page(page, "#robot=puma560&q=" + ",".join(map(str, Q)))
    wait_for_robot(page, "PUMA 560", 6)
    assert page.locator("#ik-solutions").is_hidden()  # off by default: the page looks as before
    assert not page.is_checked("#show-ik-solutions")
    assert scene_of(page.base_url, sid_of(page))["ik_ghosts"] == []

    page.check("#show-ik-solutions")
    page.wait_for_function(LISTED + " === 8", timeout=TIMEOUT)
    answer = listed(page)
    T_page = np.array(page.evaluate("window.dhlab.lastNumbers.numbers.T"), dtype=float)
    assert np.abs(T_page - first_principles_link_frames(PUMA, Q)[-1]).max() < 1e-9  # the page's T0^6 is the PUMA's at Q
    assert answer["target"] == "q" and answer["degenerate"] == []
    for solution in answer["solutions"]:
        assert np.abs(first_principles_link_frames(PUMA, solution["q"])[-1] - T_page).max() < 1e-9
        assert solution["residual"] < 1e-9
    assert len({tuple(sorted(s["branch"].items())) for s in answer["solutions"]}) == 8  # 8 distinct branches
    texts = rows(page)
    assert len(texts) == 8
    assert all(("within limits" in t) != ("outside limits" in t) for t in texts)
    assert not any("merging" in t for t in texts)  # general position: eight arms well apart
    for text, solution in zip(texts, answer["solutions"]):
        assert f"shoulder {solution['branch']['shoulder']}" in text and f"elbow {solution['branch']['elbow']}" in text
        assert ("within limits" in text) == solution["within_limits"]
    current = answer["current"]
    assert np.abs(np.array(answer["solutions"][current]["q"]) - Q).max() < 1e-9

    # one ghost per other solution, where an independent product of the DH matrices puts it
    def ghosts():
        found = scene_of(page.base_url, sid_of(page))["ik_ghosts"]
        return found if len(found) == 7 else None

    shown = wait_until(ghosts, timeout=30)
    assert sorted(g["index"] for g in shown) == [i for i in range(8) if i != current]
    for ghost in shown:
        frames = first_principles_link_frames(PUMA, answer["solutions"][ghost["index"]]["q"])
        points = np.array(ghost["points"])
        for T in frames:
            assert np.linalg.norm(points - T[:3, 3], axis=1).min() < 1e-6  # every frame origin ends a link of the ghost
        assert np.allclose(ghost["tool"]["position"], frames[-1][:3, 3], atol=1e-9)
        assert np.allclose(rotation_of(ghost["tool"]["wxyz"]), frames[-1][:3, :3], atol=1e-9)
    page.wait_for_timeout(1500)  # let the software renderer draw the ghosts
    page.screenshot(path=str(SCREENSHOTS / "ik-solutions-puma.png"))

    # take another solution within the limits: the sliders and the arm move to it, it becomes the arm's
    other = next(i for i, s in enumerate(answer["solutions"]) if s["within_limits"] and i != current)
    target = answer["solutions"][other]["q"]
    page.locator(f"#ik-solutions .ik-solution[data-index='{other}'] .ik-take").click()
    page.wait_for_function("q => window.dhlab.state.q.every((v, i) => Math.abs(v - q[i]) < 1e-9)", arg=target, timeout=TIMEOUT)
    assert np.allclose(slider_values(page), target, atol=0.01)  # the sliders show it (rounded to their step)
    page.wait_for_function("i => window.dhlab.ik.answer && window.dhlab.ik.answer.current === i", arg=other, timeout=TIMEOUT)
    assert np.abs(first_principles_link_frames(PUMA, page_q(page))[-1] - T_page).max() < 1e-9  # the same tool pose
    shown = wait_until(lambda: (g := ghosts()) and other not in [x["index"] for x in g] and g, timeout=30)
    assert current in [g["index"] for g in shown]  # the configuration left behind is a ghost now

    page.uncheck("#show-ik-solutions")
    wait_until(lambda: scene_of(page.base_url, sid_of(page))["ik_ghosts"] == [], timeout=30)
    assert page.locator("#ik-solutions").is_hidden()
    assert page.errors == []


def test_near_the_stretched_elbow_the_list_says_which_solutions_merge(page):
    # the PUMA's elbow is stretched where a3 s3 + d4 c3 = 0; 0.01 rad from there elbow up and down are 0.02 apart
    q3 = -math.atan(PUMA.d[3] / PUMA.a[2]) + 0.01
    q = [0.3, -0.4, q3, 0.6, 0.7, 0.8]
    open_page(page, "#robot=puma560&q=" + ",".join(map(str, q)))
    wait_for_robot(page, "PUMA 560", 6)
    page.check("#show-ik-solutions")
    page.wait_for_function(LISTED + " === 8", timeout=TIMEOUT)
    answer = listed(page)
    texts = rows(page)
    for index, (text, solution) in enumerate(zip(texts, answer["solutions"])):
        partner = min((j for j in range(8) if j != index),
                      key=lambda j: np.abs(np.array(answer["solutions"][j]["q"]) - solution["q"]).max())
        other = answer["solutions"][partner]
        assert {other["branch"]["elbow"], solution["branch"]["elbow"]} == {"up", "down"}  # its elbow twin
        assert f"merging with {partner + 1}" in text, text
    page.locator("#ik-solutions").screenshot(path=str(SCREENSHOTS / "ik-solutions-merging.png"))
    assert page.errors == []


def test_on_the_wrist_singular_set_the_list_is_shorter_and_names_it(page):
    q = [0.3, -0.4, 0.5, 0.6, 0.0, 0.8]  # s5 = 0: axes 4 and 6 aligned
    open_page(page, "#robot=puma560&q=" + ",".join(map(str, q)))
    wait_for_robot(page, "PUMA 560", 6)
    page.check("#show-ik-solutions")
    page.wait_for_function(LISTED + " > 0", timeout=TIMEOUT)
    answer = listed(page)
    assert len(answer["solutions"]) < 8
    note = page.inner_text("#ik-solutions .ik-degenerate")
    assert "s5 = 0" in note and "axes 4 and 6" in note
    T = first_principles_link_frames(PUMA, q)[-1]
    for solution in answer["solutions"]:
        assert np.abs(first_principles_link_frames(PUMA, solution["q"])[-1] - T).max() < 1e-9
    wrist = [s for s in answer["solutions"] if s["branch"].get("wrist") == "singular"]
    assert wrist and all(math.isclose(s["q"][3] + s["q"][5], q[3] + q[5], abs_tol=1e-9) for s in wrist)  # only θ4 + θ6 fixed
    page.wait_for_function("() => !document.querySelector('#banner').hidden", timeout=TIMEOUT)
    assert "wrist" in page.inner_text("#banner").lower()  # the banner names the same singular set
    # and the note says which set of the kinematics derivation this is, once the derivation is there
    named = page.locator("#ik-solutions .ik-degenerate .ik-set", has_text="found in the kinematics derivation")
    named.first.wait_for(timeout=TIMEOUT)
    assert "wrist singularity" in named.first.inner_text()
    page.locator("#ik-solutions .ik-degenerate").screenshot(path=str(SCREENSHOTS / "ik-degenerate-note.png"))

    # the derivation, collapsible, in KaTeX: the elbow's law of cosines with the PUMA's own numbers,
    # |u(θ3)|² = a2² + a3² + d4² + 2 a2 a3 c3 − 2 a2 d4 s3 (Spong §4.3 with the offset d4 of the forearm)
    a2, a3, d4 = PUMA.a[1], PUMA.a[2], PUMA.d[3]
    page.wait_for_function("document.querySelectorAll('#ik-solutions .ik-step').length === 6", timeout=TIMEOUT)
    assert not page.locator("#ik-solutions details.ik-steps").evaluate("e => e.open")  # collapsed until asked
    page.click("#ik-solutions .ik-steps-title")
    titles = page.eval_on_selector_all("#ik-solutions .ik-step .step-name", "els => els.map(e => e.textContent)")
    assert any("wrist centre" in t for t in titles) and any("law of cosines" in t for t in titles)
    elbow = page.locator("#ik-solutions .ik-step", has_text="law of cosines")
    elbow.locator("summary").click()
    elbow.locator(".katex").first.wait_for(timeout=TIMEOUT)
    tex = elbow.locator("annotation").first.text_content()
    for value in (2 * a2 * a3, a2 ** 2 + a3 ** 2 + d4 ** 2, -2 * a2 * d4):
        assert f"{value:.8f}" in tex, (value, tex)
    page.wait_for_timeout(1000)
    page.screenshot(path=str(SCREENSHOTS / "ik-solutions-wrist.png"))
    assert page.errors == []


SCARA = NumericDHRobot("standard", ["R", "R", "P", "R"], a=[0.35, 0.3, 0, 0], alpha=[0, math.pi, 0, 0], d=[0.4, 0, 0, 0],
                       theta=[0] * 4, mass=[0] * 4, com=[[0, 0, 0]] * 4, inertia=[np.zeros((3, 3))] * 4)  # robots/scara.yaml's modified table


def test_the_scara_lists_both_elbows_and_derives_its_lift_from_the_height(page):
    q = [0.5, -0.7, 0.1, 0.2]
    open_page(page, "#robot=scara&q=" + ",".join(map(str, q)))
    wait_for_robot(page, "SCARA", 4)
    page.check("#show-ik-solutions")
    page.wait_for_function(LISTED + " === 2", timeout=TIMEOUT)
    answer = listed(page)
    T = first_principles_link_frames(SCARA, q)[-1]
    for solution in answer["solutions"]:
        assert np.abs(first_principles_link_frames(SCARA, solution["q"])[-1] - T).max() < 1e-9
        assert solution["q"][2] == pytest.approx(0.1, abs=1e-12)  # one lift for both elbows
    texts = rows(page)
    assert sorted("elbow up" in t for t in texts) == [False, True] and all("outside limits" not in t for t in texts)
    page.wait_for_function("document.querySelectorAll('#ik-solutions .ik-step').length === 5", timeout=TIMEOUT)
    page.click("#ik-solutions .ik-steps-title")
    titles = page.eval_on_selector_all("#ik-solutions .ik-step .step-name", "els => els.map(e => e.textContent)")
    assert any("law of cosines" in t for t in titles) and any(t.startswith("Lift") for t in titles), titles
    lift = page.locator("#ik-solutions .ik-step", has_text="Lift")
    lift.locator("summary").click()
    lift.locator(".katex").first.wait_for(timeout=TIMEOUT)
    tex = lift.locator("annotation").first.text_content()
    assert "q_{3} = d_{1} - o_{z}" in tex, tex  # in its own symbols: the quill hangs from the height d1, pointing down (α2 = π)
    page.wait_for_timeout(1000)
    page.screenshot(path=str(SCREENSHOTS / "ik-solutions-scara.png"))
    assert page.errors == []
