"""The answer checker in the derivation panel: pick an entry, type shorthand, see the verdict (POST /api/check)."""

from __future__ import annotations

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
