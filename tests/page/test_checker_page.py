"""The answer checker in the derivation panel: pick an entry, type shorthand, see the verdict (POST /api/check)."""

from __future__ import annotations

from app.model import load_robot

from .support import SCREENSHOTS
from .test_page import open_page, wait_for_robot

TIMEOUT = 60_000


def check(page, answer: str) -> None:
    page.fill(".checker[data-kind=kinematics] .checker-answer", answer)
    page.press(".checker[data-kind=kinematics] .checker-answer", "Enter")


def test_checking_an_entry_of_t(page):
    open_page(page, "#robot=planar-2r")
    wait_for_robot(page, "Planar 2R", 2)
    checker = page.locator(".checker[data-kind=kinematics]")
    checker.wait_for(timeout=TIMEOUT)
    checker.locator("summary").click()
    checker.locator(".checker-select").select_option("T")
    checker.locator(".checker-cell[data-target='T[1,4]']").click()
    assert checker.locator(".checker-cell[data-target='T[1,4]']").get_attribute("aria-pressed") == "true"
    output = checker.locator(".checker-output")

    check(page, "l1*c1 + l2*c12")
    output.locator(".checker-verdict.correct").wait_for(timeout=TIMEOUT)
    assert "Correct" in output.inner_text()

    check(page, "l1*c1 + l2*c1")
    wrong = output.locator(".checker-verdict.wrong")
    wrong.wait_for(timeout=TIMEOUT)
    assert wrong.locator(".checker-hint").inner_text().strip() != "Hint:"
    assert "q1 =" in wrong.locator(".checker-q").inner_text()
    assert wrong.locator(".checker-expected").inner_text() != wrong.locator(".checker-yours").inner_text()
    checker.scroll_into_view_if_needed()
    checker.screenshot(path=str(SCREENSHOTS / "checker-wrong.png"))

    check(page, "l1*c1 +* l2")
    problem = output.locator(".checker-verdict.problem")
    problem.wait_for(timeout=TIMEOUT)
    assert problem.locator(".checker-detail").inner_text().strip()
    assert page.locator(".katex-error").count() == 0
    # the 422 of the syntax error is an answer the page shows, as Chromium logs every failed fetch
    assert [e for e in page.errors if "status of 422" not in e] == []


def test_a_wrong_sign_on_a_constant_entry_names_no_empty_q(page):
    """A constant entry has no joint variable to differ at: the page says what they were compared at instead of an
    empty "They differ at :". Expected values written here: (A1)33 = 1 (α1 = 0), d22 = m2 lc2² + I2 (Spong's 2R)."""
    open_page(page, "#robot=planar-2r")
    wait_for_robot(page, "Planar 2R", 2)
    kinematics = page.locator(".checker[data-kind=kinematics]")
    kinematics.wait_for(timeout=TIMEOUT)
    kinematics.locator("summary").click()
    kinematics.locator(".checker-select").select_option("A1")
    kinematics.locator(".checker-cell[data-target='A1[3,3]']").click()
    check(page, "-1")
    wrong = kinematics.locator(".checker-output .checker-verdict.wrong")
    wrong.wait_for(timeout=TIMEOUT)
    assert "sign" in wrong.locator(".checker-hint").inner_text()
    text = wrong.locator(".checker-counterexample").inner_text()
    assert "differ at :" not in text and "two different numbers" in text
    assert wrong.locator(".checker-expected").inner_text() == "1" and wrong.locator(".checker-yours").inner_text() == "-1"

    v = {name: float(value) for name, value in load_robot("planar-2r").parameters.items()}
    dynamics = page.locator(".checker[data-kind=dynamics]")
    dynamics.wait_for(timeout=TIMEOUT)
    dynamics.locator("summary").click()
    dynamics.locator(".checker-select").select_option("D")
    dynamics.locator(".checker-cell[data-target='D[2,2]']").click()
    page.fill(".checker[data-kind=dynamics] .checker-answer", "-(m2*lc2^2 + I2)")
    page.press(".checker[data-kind=dynamics] .checker-answer", "Enter")
    wrong = dynamics.locator(".checker-output .checker-verdict.wrong")
    wrong.wait_for(timeout=TIMEOUT)
    text = wrong.locator(".checker-counterexample").inner_text()
    assert "differ at :" not in text and "Neither depends on q" in text
    shown = dict(item.split(" = ") for item in wrong.locator(".checker-parameters").inner_text().split(", "))
    assert set(shown) == {"m2", "lc2", "I2"}
    d22 = float(shown["m2"]) * float(shown["lc2"]) ** 2 + float(shown["I2"])
    assert abs(float(wrong.locator(".checker-expected").inner_text()) - d22) < 1e-5 * d22
    assert abs(float(wrong.locator(".checker-yours").inner_text()) + d22) < 1e-5 * d22
    assert {name: float(shown[name]) for name in shown} == {name: v[name] for name in shown}  # the robot's values
    dynamics.scroll_into_view_if_needed()
    dynamics.screenshot(path=str(SCREENSHOTS / "checker-constant-entry.png"))
    assert page.errors == []
