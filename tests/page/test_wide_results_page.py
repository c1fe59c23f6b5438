"""Wide results at 1400 × 900 (issue 20): no derivation step is wider than its box — long sums come in aligned lines,
the singular sets' descriptions wrap, a too-wide matrix comes entry by entry — and the column can be made wider with
its drag handle, the width kept across a reload.

What is checked is the page's own geometry (scrollWidth ≤ clientWidth + 1 of every open step's math), and that the
laid-out steps still say what the derivation says: the 2R's c_112 ends in l1 lc2 m2 s2 (Spong's h = −l1 lc2 m2 s2,
c_112 = −h) and the 6R's three singular sets are named by their textbook conditions.
"""

from __future__ import annotations

from .support import SCREENSHOTS
from .test_page import open_page, wait_for_robot

TIMEOUT = 90_000

ALL_FIT = """(selector) => {
  const steps = [...document.querySelectorAll(selector)].filter((s) => s.open);
  return steps.length > 0 && steps.every((s) => s._rendered && s.querySelector('.katex')
    && s.querySelector('.step-math').scrollWidth <= s.querySelector('.step-math').clientWidth + 1);
}"""


def overflowing(page, selector: str) -> list[str]:
    return page.evaluate("""(selector) => [...document.querySelectorAll(selector)].filter((s) => s.open)
      .filter((s) => s.querySelector('.step-math').scrollWidth > s.querySelector('.step-math').clientWidth + 1)
      .map((s) => s.querySelector('.step-name').textContent + ': ' + s.querySelector('.step-math').scrollWidth
                  + ' > ' + s.querySelector('.step-math').clientWidth)""", selector)


def annotations(locator) -> str:
    """The LaTeX source KaTeX keeps in its MathML annotations, joined."""
    return locator.evaluate("m => [...m.querySelectorAll('annotation')].map((a) => a.textContent).join(' ')")


def wait_until_all_fit(page, selector: str) -> None:
    try:
        page.wait_for_function(ALL_FIT, arg=selector, timeout=TIMEOUT)
    except Exception:
        raise AssertionError(f"steps wider than their box: {overflowing(page, selector)}") from None


def test_the_planar_2r_dynamics_fits_its_column_at_1400_px(page):
    page.set_viewport_size({"width": 1400, "height": 900})
    open_page(page, "#robot=planar-2r&q=0.3,0.9")
    wait_for_robot(page, "Planar 2R", 2)
    steps = "section[data-kind=dynamics] details.step"
    page.locator(steps).nth(14).wait_for(timeout=TIMEOUT)  # every dynamics step (15), all open
    wait_until_all_fit(page, steps)
    assert page.locator(f"{steps}[data-laid-out]").count() >= 3  # c_112 and its kin, τ: broken into lines
    c112 = page.locator(steps).filter(has_text="c112").first
    assert c112.get_attribute("data-laid-out") == "true"
    assert c112.locator(".step-math .katex-display").count() >= 1
    joined = annotations(c112.locator(".step-math"))
    assert r"\begin{aligned}" in joined and joined.rstrip().endswith(r"l_{1} l_{c2} m_{2} s_{2}\end{aligned}")
    assert page.locator(".katex-error").count() == 0
    c112.scroll_into_view_if_needed()
    page.screenshot(path=str(SCREENSHOTS / "wide-2r-dynamics.png"))

    # a wider column (the drag handle, kept in localStorage): the steps are laid out again and still fit
    before = page.evaluate("document.querySelector('.column-right').getBoundingClientRect().width")
    handle = page.locator(".column-resizer")
    box = handle.bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()
    page.mouse.move(box["x"] - 120, box["y"] + box["height"] / 2, steps=5)
    page.mouse.up()
    width = page.evaluate("document.querySelector('.column-right').getBoundingClientRect().width")
    assert width >= before + 25 and page.evaluate("Number(localStorage.getItem('dhlab.derivationWidth'))") == round(width)
    page.wait_for_timeout(600)  # the resize observer's debounce and the new layouts
    wait_until_all_fit(page, steps)
    centre = page.evaluate("document.querySelector('.column-centre').getBoundingClientRect().width")
    assert centre >= 576  # as far as it goes at 1400 px: the 3D view stays wider than viser's phone layout
    page.reload()
    page.wait_for_function("document.body.dataset.ready === '1'", timeout=TIMEOUT)
    assert abs(page.evaluate("document.querySelector('.column-right').getBoundingClientRect().width") - width) <= 1
    assert page.errors == []


def test_the_6r_singular_sets_wrap_at_1400_px(page):
    page.set_viewport_size({"width": 1400, "height": 900})
    open_page(page, "#robot=articulated-6r-spherical-wrist&q=0.3,-0.5,0.8,0.4,0.7,-0.2")
    wait_for_robot(page, "Articulated 6R with spherical wrist", 6)
    step = page.locator("section[data-kind=kinematics] details.step").filter(has_text="Singular configurations").first
    step.wait_for(timeout=TIMEOUT)
    if not step.evaluate("s => s.open"):
        step.locator("summary").click()
    page.wait_for_function("s => s.dataset.laidOut === 'true'", arg=step.element_handle(), timeout=TIMEOUT)
    math = step.locator(".step-math")
    assert math.evaluate("m => m.scrollWidth <= m.clientWidth + 1")
    prose = step.locator(".step-prose")
    assert prose.count() == 3
    texts = prose.all_inner_texts()
    assert texts[0].startswith("shoulder singularity") and texts[1].startswith("wrist singularity") and texts[2].startswith("elbow")
    assert all(p.evaluate("p => p.getClientRects().length > 0 && p.scrollWidth <= p.clientWidth + 1") for p in prose.all())
    assert prose.nth(0).evaluate("p => p.getBoundingClientRect().height") > 30  # it wraps onto more than one line
    conditions = annotations(step.locator(".step-math"))
    for condition in (r"a_{2} c_{2} + a_{3} c_{23} = 0", r"s_{5} = 0", r"s_{3} = 0"):
        assert condition in conditions
    # every kinematics step, opened: none wider than its box (the 6 × 6 J comes entry by entry)
    page.locator("section[data-kind=kinematics] .section-actions .link-button").first.click()
    wait_until_all_fit(page, "section[data-kind=kinematics] details.step")
    step.scroll_into_view_if_needed()
    page.screenshot(path=str(SCREENSHOTS / "wide-6r-singular-sets.png"))
    assert page.locator(".katex-error").count() == 0
    assert page.errors == []
