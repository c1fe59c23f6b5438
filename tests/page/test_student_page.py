"""The student's path (issue 20): a new robot from an empty table, the book's star named, the checker's answer
cleared on a new entry, a font that tells I, l and 1 apart, viser's panel folded, and hand-typed robots kept."""

from __future__ import annotations

import json

from app.model import load_robot
from app.numeric.numeric_robot import NumericRobot

from .support import SCREENSHOTS
from .test_page import READY_TIMEOUT, open_page, slider_values, wait_for_robot, wait_for_scene

TIMEOUT = 60_000


def cell(page, joint: int, key: str):
    return page.locator(f"[data-loc='{json.dumps(['joints', joint, key], separators=(',', ':'))}']")


def editor_spec(page) -> dict:
    return page.evaluate("structuredClone(window.dhlab.state.spec)")


def test_new_robot_is_an_empty_table_with_nothing_inherited(page):
    open_page(page, "#robot=planar-2r")
    wait_for_robot(page, "Planar 2R", 2)
    page.select_option("#robot-picker", "new:")
    wait_for_robot(page, "New robot", 1)
    spec = editor_spec(page)
    assert [cell(page, 0, key).input_value() for key in ("q", "a", "alpha", "d", "theta")] == ["q1", "0", "0", "0", "q1"]
    assert page.locator("tbody.joint").count() == 1
    assert page.locator(".cell-param-name").count() == 0  # no l1, l2, m1, … left over from the 2R
    assert "description" not in spec and "links" not in spec and spec["parameters"] == {}
    assert "2R" not in page.locator("#robot-description").inner_text()
    assert page.evaluate("window.dhlab.robot.has_dynamics") is False
    # the 3D view shows this robot (one frame at the numeric FK), not the 2R
    wait_for_scene(page, NumericRobot.from_robot(load_robot(spec)), slider_values(page))
    page.screenshot(path=str(SCREENSHOTS / "student-new-robot.png"))
    assert page.errors == []


def test_the_books_star_gets_a_specific_message(page):
    open_page(page, "#robot=planar-2r")
    wait_for_robot(page, "Planar 2R", 2)
    cell(page, 1, "theta").fill("q2*")
    error = page.locator(".cell-error").first
    error.wait_for(timeout=TIMEOUT)
    assert "drop the *: the book marks the joint variable with it" in error.inner_text()
    assert "syntax error" not in error.inner_text()
    page.screenshot(path=str(SCREENSHOTS / "student-star.png"))


def test_a_hand_typed_robot_is_kept_to_return_to(page):
    open_page(page, "#robot=planar-2r")
    wait_for_robot(page, "Planar 2R", 2)
    page.fill("#spec-name", "My Cartesian")
    cell(page, 1, "a").fill("0.3")
    page.wait_for_function("window.dhlab.state.modified && window.dhlab.state.spec.joints[1].a === '0.3'")
    page.select_option("#robot-picker", "planar-3r")
    wait_for_robot(page, load_robot("planar-3r").name, 3)
    saved = page.locator("#robot-picker optgroup[label^='Your robots'] option")
    assert saved.count() == 1 and saved.first.inner_text().startswith("My Cartesian (2 DOF")
    page.select_option("#robot-picker", saved.first.get_attribute("value"))
    wait_for_robot(page, "My Cartesian", 2)
    assert cell(page, 1, "a").input_value() == "0.3"
    # the list survives a reload, one entry per table (picking it again did not add a second)
    page.select_option("#robot-picker", "planar-3r")
    wait_for_robot(page, load_robot("planar-3r").name, 3)
    page.reload()
    page.wait_for_function("document.body.dataset.ready === '1'", timeout=READY_TIMEOUT)
    assert page.locator("#robot-picker optgroup[label^='Your robots'] option").count() == 1
    assert page.errors == []


def test_a_reload_with_a_bad_cell_keeps_the_last_good_robot_and_the_draft(page):
    open_page(page, "#robot=planar-2r")
    wait_for_robot(page, "Planar 2R", 2)
    cell(page, 0, "a").fill("1.5")
    page.wait_for_function("window.dhlab.state.lastGood && window.dhlab.state.lastGood.spec.joints[0].a === '1.5'", timeout=TIMEOUT)
    cell(page, 1, "theta").fill("q2 + foo(1)")
    page.locator(".cell-error").first.wait_for(timeout=TIMEOUT)
    page.wait_for_timeout(600)  # the state is saved on a short debounce
    page.reload()
    page.wait_for_function("document.body.dataset.ready === '1'", timeout=READY_TIMEOUT)
    # the draft is back with its error, over the last robot the server accepted: sliders, derivation, Undo
    page.locator(".cell-error").first.wait_for(timeout=TIMEOUT)
    assert "unknown function 'foo'" in page.locator(".cell-error").first.inner_text()
    assert cell(page, 1, "theta").input_value() == "q2 + foo(1)"
    assert page.locator("#sliders input[type=range]").count() == 2
    assert page.evaluate("window.dhlab.robot.joints.length") == 2
    page.locator("#derivation .step").first.wait_for(timeout=TIMEOUT)
    assert page.locator("#undo").is_enabled()
    good = editor_spec(page)
    good["joints"][1]["theta"] = "q2"
    wait_for_scene(page, NumericRobot.from_robot(load_robot(good)), slider_values(page))
    page.screenshot(path=str(SCREENSHOTS / "student-reload-bad-cell.png"))
    page.click("#undo")
    page.wait_for_function("document.querySelectorAll('.cell-error').length === 0", timeout=TIMEOUT)
    assert cell(page, 1, "theta").input_value() == "q2" and cell(page, 0, "a").input_value() == "1.5"


def test_the_checkers_answer_is_cleared_when_the_entry_changes(page):
    open_page(page, "#robot=planar-2r")
    wait_for_robot(page, "Planar 2R", 2)
    checker = page.locator(".checker[data-kind=kinematics]")
    checker.wait_for(timeout=TIMEOUT)
    checker.locator("summary").click()
    checker.locator(".checker-select").select_option("T")
    checker.locator(".checker-cell[data-target='T[1,4]']").click()
    answer = checker.locator(".checker-answer")
    answer.fill("l1*c1 + l2*c1")
    answer.press("Enter")
    checker.locator(".checker-verdict.wrong").wait_for(timeout=TIMEOUT)
    checker.locator(".checker-cell[data-target='T[2,4]']").click()
    assert answer.input_value() == ""
    assert checker.locator(".checker-verdict").count() == 0
    answer.fill("l1*s1")
    checker.locator(".checker-cell[data-target='T[2,4]']").click()  # the same entry again keeps the text
    assert answer.input_value() == "l1*s1"
    checker.locator(".checker-select").select_option("J")
    assert answer.input_value() == ""


def test_cells_and_answers_tell_I_l_and_1_apart(page):
    open_page(page, "#robot=planar-2r")
    wait_for_robot(page, "Planar 2R", 2)
    page.wait_for_function("document.fonts.check('16px \"dhlab mono\"')", timeout=TIMEOUT)
    assert page.evaluate("[...document.fonts].some((f) => f.family.includes('dhlab mono') && f.status === 'loaded')")
    for selector in ("input.cell", ".cell-param-value", ".checker-answer"):  # the checker comes with the derivation
        page.wait_for_selector(selector, state="attached", timeout=TIMEOUT)
        assert page.evaluate(f"getComputedStyle(document.querySelector('{selector}')).fontFamily").startswith('"dhlab mono"'), selector
    glyphs = page.evaluate("""() => {
        const font = getComputedStyle(document.querySelector('input.cell')).fontFamily;
        const canvas = document.createElement('canvas');
        canvas.width = canvas.height = 48;
        const context = canvas.getContext('2d', {willReadFrequently: true});
        const draw = (text) => {
          context.clearRect(0, 0, 48, 48);
          context.font = `40px ${font}`;
          context.fillText(text, 4, 40);
          return Array.from(context.getImageData(0, 0, 48, 48).data.filter((_, i) => i % 4 === 3)).join(',');
        };
        return {font, I: draw('I'), l: draw('l'), one: draw('1'), widths: ['I', 'l', '1', 'm'].map((c) => context.measureText(c).width)};
    }""")
    assert glyphs["font"].startswith('"dhlab mono"')
    assert len({glyphs["I"], glyphs["l"], glyphs["one"]}) == 3
    assert len(set(glyphs["widths"])) == 1  # monospace
    cell(page, 0, "a").fill("I1 + l1 + 11")
    cell(page, 0, "a").screenshot(path=str(SCREENSHOTS / "student-font-cell.png"))


def test_visers_control_panel_is_folded(page):
    open_page(page, "#robot=planar-2r")
    wait_for_robot(page, "Planar 2R", 2)
    viewer = page.frame_locator("#viewer")
    viewer.locator("canvas").first.wait_for(timeout=TIMEOUT)
    frame = next(f for f in page.frames if "/viser/" in f.url)
    # viser's floating panel (connection status, websocket URL, dev settings) is folded to its status bar
    frame.wait_for_function("""() => {
        const panels = [...document.querySelectorAll('.mantine-Paper-root')].filter((e) => e.offsetParent && e.innerText.includes('Connected'));
        return panels.length === 1 && panels[0].getBoundingClientRect().height < 60;
    }""", timeout=TIMEOUT)
    shown_url = """() => [...document.querySelectorAll('input')].some((input) => input.value.startsWith('ws')
        && input.checkVisibility({visibilityProperty: true}))"""
    assert not frame.evaluate(shown_url)
    # unfolded by a click on its bar, it still does not cover the view with the websocket URL
    bar = page.frame_locator("#viewer").locator(".mantine-Paper-root", has_text="Connected").bounding_box()
    page.mouse.click(bar["x"] + bar["width"] - 18, bar["y"] + bar["height"] / 2)  # its "+"
    page.wait_for_timeout(800)
    assert not frame.evaluate(shown_url)
    page.locator(".viewer-frame").screenshot(path=str(SCREENSHOTS / "student-viewer-panel.png"))

