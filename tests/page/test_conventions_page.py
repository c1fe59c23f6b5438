"""The "DH ↔ modified DH" tab: both tables, both A_i, the fixed tool/base notice and the live proof that T0^n is equal.

Everything the page shows is checked against what this file computes on its own:
the standard ↔ modified mapping of the rows (written here, from the definitions
A_i = Rot_z Trans_z Trans_x Rot_x and Rot_x Trans_x Rot_z Trans_z) and T0^n as a
plain numpy product of 4 × 4 elementary matrices, cells read with sympy.
"""

from __future__ import annotations

import base64
import functools
import json
import math

import numpy as np
import sympy

from tests.oracles import dh_matrix

from .support import SCREENSHOTS, get_json
from .test_page import open_page, wait_for_robot

TIMEOUT = 60_000
TOLERANCE = 1e-9
VIEW = "#view-conventions"


# ---------------------------------------------------------------------------
# first principles: elementary matrices, the row mapping, cells read with sympy
# ---------------------------------------------------------------------------


def rot_x(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def trans(axis: int, value: float):
    T = np.eye(4)
    T[axis, 3] = value
    return T


def trans_x(a):
    return trans(0, a)


def symbols_of(spec: dict) -> dict:
    names = [*spec.get("parameters", {}), *(joint_variable(spec, i) for i in range(len(spec["joints"])))]
    return {name: sympy.Symbol(name, real=True) for name in names}


def joint_variable(spec: dict, i: int) -> str:
    return spec["joints"][i].get("q", f"q{i + 1}")


@functools.lru_cache(maxsize=1024)
def _cell(text: str, names: tuple) -> sympy.Expr:
    return sympy.sympify(text, locals={name: sympy.Symbol(name, real=True) for name in names})


def cell(spec: dict, text) -> sympy.Expr:
    """A (test-built or served) cell as a sympy expression."""
    return _cell(str(text), tuple(sorted(symbols_of(spec))))


def value(spec: dict, text, q) -> float:
    names = symbols_of(spec)
    point = {names[k]: sympy.Float(v) for k, v in spec.get("parameters", {}).items()}
    point.update({names[joint_variable(spec, i)]: sympy.Float(q[i]) for i in range(len(spec["joints"]))})
    return float(sympy.sympify(cell(spec, text).xreplace(point)).evalf())


def dh_product(spec: dict, q, rows=None, convention=None) -> np.ndarray:
    """T0^n: the product of A_i, standard Rz(θ) Tz(d) Tx(a) Rx(α) or modified Rx(α) Tx(a) Rz(θ) Tz(d)."""
    rows = rows if rows is not None else spec["joints"]
    convention = convention or spec.get("convention", "standard")
    T = np.eye(4)
    for row in rows:
        a, alpha, d, theta = (value(spec, row.get(key, "0"), q) for key in ("a", "alpha", "d", "theta"))
        T = T @ dh_matrix(convention, a, alpha, d, theta)
    return T


def converted_rows(spec: dict) -> tuple[list[dict], dict | None, dict | None]:
    """The other convention's rows, and the fixed transform left over, from the definitions.

    Standard → modified: Trans_x and Rot_x commute, so Rz(θ1)Tz(d1) | Tx(a1)Rx(α1) Rz(θ2)Tz(d2) | … | Tx(an)Rx(αn):
    modified row i = (a_{i-1}, α_{i-1}, d_i, θ_i) with a_0 = α_0 = 0, and Tx(an)Rx(αn) is the tool.
    Modified → standard: Rx(α0)Tx(a0) | Rz(θ1)Tz(d1) Tx(a1)Rx(α1) | … | Rz(θn)Tz(dn): standard row i = (a, α of
    modified row i+1, d_i, θ_i), 0 for row n, and Rx(α0)Tx(a0) of modified row 1 is the base.
    """
    rows = spec["joints"]
    n = len(rows)
    if spec.get("convention", "standard") == "standard":
        new = [{"a": rows[i - 1]["a"] if i else "0", "alpha": rows[i - 1]["alpha"] if i else "0",
                "d": rows[i]["d"], "theta": rows[i]["theta"]} for i in range(n)]
        tool = {"a": rows[-1]["a"], "alpha": rows[-1]["alpha"]}
        return new, tool, None
    new = [{"a": rows[i + 1]["a"] if i + 1 < n else "0", "alpha": rows[i + 1]["alpha"] if i + 1 < n else "0",
            "d": rows[i]["d"], "theta": rows[i]["theta"]} for i in range(n)]
    base = {"a": rows[0]["a"], "alpha": rows[0]["alpha"]}
    return new, None, base


def fixed_matrix(spec: dict, fixed: dict | None, q) -> np.ndarray:
    if fixed is None:
        return np.eye(4)
    return trans_x(value(spec, fixed["a"], q)) @ rot_x(value(spec, fixed["alpha"], q))  # Tx and Rx commute


def same_cell(spec: dict, a, b) -> bool:
    """Two cells are the same expression: equal at three random points (decimals and their exact fractions alike)."""
    difference = cell(spec, a) - cell(spec, b)
    if difference == 0:
        return True
    rng = np.random.default_rng(0)
    free = sorted(difference.free_symbols, key=lambda s: s.name)
    return all(abs(float(sympy.sympify(difference.xreplace({s: sympy.Float(rng.uniform(-2, 2)) for s in free})).evalf())) < 1e-12 for _ in range(3))


def encode_spec(spec: dict) -> str:
    """The page's #spec= form (static/js/state.js encodeSpec): base64url of the UTF-8 JSON, no padding."""
    return base64.urlsafe_b64encode(json.dumps(spec).encode()).decode().rstrip("=")


# ---------------------------------------------------------------------------
# reading the view
# ---------------------------------------------------------------------------


def open_tab(page, spec: dict):
    """Show the tab and wait for this robot's conversion."""
    page.click("#tab-conventions")
    page.wait_for_function("name => document.querySelector('#view-conventions .conv-summary')?.dataset.robot === name"
                           " && document.querySelector('#view-conventions .conv-table[data-role=converted]')", arg=spec["name"], timeout=TIMEOUT)


def table(page, role: str) -> list[dict]:
    return page.eval_on_selector_all(
        f"{VIEW} .conv-table[data-role={role}] tbody tr",
        """rows => rows.map(r => Object.fromEntries([...r.querySelectorAll('td[data-cell]')]
             .map(td => [td.dataset.cell, {text: td.textContent, changed: td.dataset.changed === 'true'}])))""")


def wait_for_check(page) -> dict:
    """The live check has compared the page's T0^n with the converted robot's, at the q of the latest numbers."""
    page.locator(f"{VIEW} .conv-check[data-state=same], {VIEW} .conv-check[data-state=different]").wait_for(timeout=TIMEOUT)
    check = page.eval_on_selector(f"{VIEW} .conv-check", "e => ({q: JSON.parse(e.dataset.q), diff: Number(e.dataset.maxDifference), state: e.dataset.state})")
    check["matrices"] = page.eval_on_selector_all(
        f"{VIEW} .conv-matrix",
        "ts => Object.fromEntries(ts.map(t => [t.dataset.matrix, [...t.rows].map(r => [...r.cells].map(c => Number(c.dataset.value)))]))",
    )
    return check


def assert_converted_table(page, spec: dict) -> list[dict]:
    """The converted table holds the rows of the mapping above; a cell is highlighted exactly when it changed."""
    expected, _, _ = converted_rows(spec)
    source, shown = table(page, "source"), table(page, "converted")
    assert len(shown) == len(expected) == len(source) == len(spec["joints"])
    for i, (row, want, original) in enumerate(zip(shown, expected, spec["joints"]), start=1):
        for key in ("a", "alpha", "d", "theta"):
            assert same_cell(spec, row[key]["text"], want[key]), (i, key, row[key]["text"], want[key])
            assert same_cell(spec, source[i - 1][key]["text"], original.get(key, "0")), (i, key)
            changed = not same_cell(spec, want[key], original.get(key, "0"))
            assert row[key]["changed"] == changed and source[i - 1][key]["changed"] == changed, (i, key)
    return expected


def assert_same_t(page, spec: dict) -> dict:
    """The check's matrices: the page's T0^n and the converted product both equal the test's own DH product."""
    check = wait_for_check(page)
    q = check["q"]
    assert np.allclose(q, page.evaluate("window.dhlab.state.q"), atol=1e-12)
    T = dh_product(spec, q)
    rows, tool, base = converted_rows(spec)
    other = "modified" if spec.get("convention", "standard") == "standard" else "standard"
    T_converted = dh_product(spec, q, rows, other)
    assert np.allclose(fixed_matrix(spec, base, q) @ T_converted @ fixed_matrix(spec, tool, q), T, atol=TOLERANCE)  # the mapping itself
    matrices = check["matrices"]
    assert check["state"] == "same" and check["diff"] < TOLERANCE
    assert np.allclose(matrices["original"], T, atol=TOLERANCE)
    assert np.allclose(matrices["product"], T, atol=TOLERANCE)
    assert np.max(np.abs(np.array(matrices["original"]) - np.array(matrices["product"]))) == check["diff"]
    if "converted" in matrices:  # a fixed transform: the converted table alone, and the transform, are shown too
        assert np.allclose(matrices["converted"], T_converted, atol=TOLERANCE)
        assert not np.allclose(matrices["converted"], T, atol=1e-6)
    if tool is not None and "tool" in matrices:
        assert np.allclose(matrices["tool"], fixed_matrix(spec, tool, q), atol=TOLERANCE)
    if base is not None and "base" in matrices:
        assert np.allclose(matrices["base"], fixed_matrix(spec, base, q), atol=TOLERANCE)
    return check


def screenshot(page, name: str) -> None:
    """The whole tab: a viewport tall enough for the right column to show all of it, then the usual size again."""
    size = page.viewport_size
    page.eval_on_selector_all(f"{VIEW} details.conv-details", "ds => ds.forEach(d => { d.open = false; })")
    page.set_viewport_size({"width": size["width"], "height": 3200})
    page.locator(VIEW).screenshot(path=str(SCREENSHOTS / name))
    page.set_viewport_size(size)


def no_katex_errors(page):
    for details in page.locator(f"{VIEW} details.conv-details").all():
        details.locator("summary").click()  # its steps are typeset when opened
    assert page.locator(f"{VIEW} .katex").count() > 0
    assert page.locator(".katex-error").count() == 0


# ---------------------------------------------------------------------------
# the tests
# ---------------------------------------------------------------------------


def test_the_6r_in_modified_dh(page):
    spec = get_json(page.base_url + "/api/robots/articulated-6r-spherical-wrist")
    requests = []
    page.on("request", lambda r: requests.append(r.url) if "/api/convert" in r.url else None)
    open_page(page, "#robot=articulated-6r-spherical-wrist&q=0.3,-0.7,1.1,0.4,0.9,-0.5")
    wait_for_robot(page, spec["name"], 6)
    assert requests == []  # nothing is fetched until the tab is shown
    open_tab(page, spec)
    assert page.locator(f"{VIEW} .conv-table-figure[data-role=converted]").get_attribute("data-convention") == "modified"
    assert_converted_table(page, spec)
    assert page.locator(f"{VIEW} .conv-changed").count() > 0
    # a6 = α6 = 0: no tool transform, said so
    assert page.locator(f"{VIEW} [data-role=no-fixed]").is_visible()
    assert page.locator(f"{VIEW} [data-role=fixed]").count() == 0
    assert page.locator(f"{VIEW} [data-role=same-t]").get_attribute("data-value") == "true"
    assert page.locator(f"{VIEW} [data-role=links] .conv-step").count() == 6  # both A_i of every joint
    assert "Craig" in page.locator(f"{VIEW} [data-role=explanation]").inner_text()
    check = assert_same_t(page, spec)
    assert np.allclose(check["q"], [0.3, -0.7, 1.1, 0.4, 0.9, -0.5])
    no_katex_errors(page)

    # a slider move: the check follows, at the new q
    page.locator("#q-1-value").fill("-1.2")
    page.locator("#q-1-value").dispatch_event("change")
    page.wait_for_function("JSON.parse(document.querySelector('.conv-check').dataset.q || '[]')[1] === -1.2", timeout=TIMEOUT)
    assert_same_t(page, spec)
    assert len(requests) == 2  # one conversion (and the source as the server reads it); the moves only re-evaluate
    screenshot(page, "conventions-6r.png")
    page.screenshot(path=str(SCREENSHOTS / "conventions-6r-page.png"))
    assert page.errors == []


def random_spec(seed: int, convention: str) -> tuple[dict, list[float]]:
    """3–5 joints, R and P mixed, decimal and symbolic cells; a non-zero last (standard) or first (modified) a and α,
    so the conversion needs its fixed tool or base transform."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 6))
    kinds = list(rng.choice(["R", "P"], size=n))
    kinds[0], kinds[1] = "R", "P"  # both kinds, whatever the draw
    number = lambda low, high: f"{rng.uniform(low, high):.3f}"  # noqa: E731
    parameters = {"L1": round(float(rng.uniform(0.3, 0.9)), 3), "h": round(float(rng.uniform(0.1, 0.4)), 3)}
    joints, q = [], []
    for i in range(1, n + 1):
        a = rng.choice([number(0.1, 0.8), "L1", "0"])
        alpha = rng.choice([number(-3, 3), "pi/2", "-pi/2", "0"])
        if kinds[i - 1] == "R":
            joint = {"type": "R", "q": f"q{i}", "a": str(a), "alpha": str(alpha), "d": rng.choice([number(-0.4, 0.4), "h"]), "theta": f"q{i} + {number(-1, 1)}"}
            q.append(round(float(rng.uniform(-2.5, 2.5)), 4))
        else:
            joint = {"type": "P", "q": f"q{i}", "a": str(a), "alpha": str(alpha), "d": f"q{i} + {number(0, 0.3)}", "theta": number(-2, 2)}
            q.append(round(float(rng.uniform(0.1, 0.9)), 4))
        joints.append(joint)
    end = joints[-1] if convention == "standard" else joints[0]
    end["a"], end["alpha"] = number(0.2, 0.6), number(0.4, 1.2)
    spec = {"name": f"Random {convention} {seed}", "convention": convention, "joints": joints, "parameters": parameters}
    return spec, q


def test_random_robots_convert_with_their_fixed_transform(page):
    for seed, convention in ((20261214, "standard"), (5, "modified")):
        spec, q = random_spec(seed, convention)
        open_page(page, f"#spec={encode_spec(spec)}&q={','.join(map(str, q))}")
        wait_for_robot(page, spec["name"], len(spec["joints"]))
        assert np.allclose(page.evaluate("window.dhlab.state.q"), q)
        open_tab(page, spec)
        other = "modified" if convention == "standard" else "standard"
        assert page.locator(f"{VIEW} .conv-table-figure[data-role=converted]").get_attribute("data-convention") == other
        assert_converted_table(page, spec)
        notice = page.locator(f"{VIEW} [data-role=fixed]")
        assert notice.get_attribute("data-tool" if convention == "standard" else "data-base") == "true"
        check = assert_same_t(page, spec)
        # the page's converted T (times the fixed transform) is the original's T from the product above, at the page's q
        assert np.allclose(check["matrices"]["product"], dh_product(spec, q), atol=TOLERANCE)
        assert page.locator(".katex-error").count() == 0
        screenshot(page, f"conventions-random-{convention}.png")
        page.click("#tab-derivation")  # the next robot is converted when the tab is shown again
    assert page.errors == []


def test_planar_2r_needs_a_tool_transform_and_opens_converted(page):
    spec = get_json(page.base_url + "/api/robots/planar-2r")
    open_page(page, "#robot=planar-2r&q=0.4,0.9")
    wait_for_robot(page, spec["name"], 2)
    open_tab(page, spec)
    notice = page.locator(f"{VIEW} [data-role=fixed]")
    assert notice.is_visible() and notice.get_attribute("data-tool") == "true" and notice.get_attribute("data-base") == "false"
    assert "tool transform is needed" in notice.inner_text()
    assert notice.locator(".katex").count() > 0 and notice.locator(".katex-error").count() == 0
    assert "l_{2}" in notice.locator("annotation").first.text_content()  # T_tool = Trans_x(l2)
    assert_converted_table(page, spec)
    check = assert_same_t(page, spec)
    assert np.allclose(check["matrices"]["tool"], trans_x(spec["parameters"]["l2"]), atol=TOLERANCE)
    screenshot(page, "conventions-planar-2r.png")

    # open the converted robot: the editor holds the modified table, and the tab now converts it back to standard
    page.click(f"{VIEW} .conv-open")
    page.wait_for_function("window.dhlab.robot && window.dhlab.robot.convention === 'modified'", timeout=TIMEOUT)
    page.locator(f"{VIEW} .conv-table-figure[data-role=converted][data-convention=standard]").wait_for(timeout=TIMEOUT)
    loaded = page.evaluate("window.dhlab.state.spec")
    rows, _, _ = converted_rows(spec)
    assert [[same_cell(spec, row[k], want[k]) for k in ("a", "alpha", "d", "theta")] for row, want in zip(loaded["joints"], rows)] == [[True] * 4] * 2
    q = page.evaluate("window.dhlab.state.q")
    assert np.allclose(q, [0.4, 0.9])
    page.wait_for_function("window.dhlab.lastNumbers && window.dhlab.lastNumbers.numbers.frames.length === 2")
    # without its tool transform the loaded robot ends at the elbow joint: T0^2(mod) = T0^2(std) · Tx(l2)⁻¹
    T_mod = dh_product(spec, q, rows, "modified")
    assert np.allclose(page.evaluate("window.dhlab.lastNumbers.numbers.T"), T_mod, atol=TOLERANCE)
    assert np.allclose(T_mod @ trans_x(spec["parameters"]["l2"]), dh_product(spec, q), atol=TOLERANCE)
    assert_same_t(page, loaded)  # and back: modified → standard, no base (a0 = α0 = 0)
    assert page.locator(f"{VIEW} [data-role=no-fixed]").is_visible()
    assert page.errors == []


def test_problems_are_shown(page):
    problems = {
        504: {"type": "about:blank", "title": "Gateway Timeout", "status": 504, "detail": "the conversion took longer than 20 s"},
        422: {
            "type": "about:blank",
            "title": "Unprocessable Content",
            "status": 422,
            "detail": "the robot in modified DH is not a valid spec",
            "errors": [{"loc": ["joints", 1, "a"], "msg": "a cell over 200 characters"}],
        },
    }
    answer = {"status": 504}
    page.route(
        "**/api/convert",
        lambda route: route.fulfill(status=answer["status"], content_type="application/problem+json", body=json.dumps(problems[answer["status"]])),
    )
    open_page(page, "#robot=planar-2r")
    wait_for_robot(page, "Planar 2R", 2)
    page.click("#tab-conventions")
    error = page.locator(f"{VIEW} .conv-error[data-status='504']")
    error.wait_for(timeout=TIMEOUT)
    assert "time limit" in error.inner_text() and "longer than 20 s" in error.inner_text()
    answer["status"] = 422
    error.locator("button").click()
    error = page.locator(f"{VIEW} .conv-error[data-status='422']")
    error.wait_for(timeout=TIMEOUT)
    assert "cannot be written in modified DH" in error.inner_text() and "joints.1.a: a cell over 200 characters" in error.inner_text()
    assert [e for e in page.errors if "status of 422" not in e] == []
