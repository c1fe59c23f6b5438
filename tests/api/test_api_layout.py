"""POST /api/layout: wide steps laid out for the page's column (app.export.layout), checked by reading the blocks
back: every block fits the width asked for, and joined again they hold the same terms as the step."""

from __future__ import annotations

import re

from app.export.latex import math_width
from app.model import load_robot
from app.symbolic.derivation import derive_kinematics

TWO_R_C112 = (r"c_{112} = \tfrac12\left(\frac{\partial d_{21}}{\partial q_1} + \frac{\partial d_{21}}{\partial q_1} - "
              r"\frac{\partial d_{11}}{\partial q_2}\right) = \tfrac12\left((0) + (0) - (- 2 l_{1} l_{c2} m_{2} s_{2})\right)"
              r" = l_{1} l_{c2} m_{2} s_{2}")


def lines_of(block: dict) -> list[str]:
    math = block["math"]
    inner = re.fullmatch(r"\\begin\{aligned\}(.*)\\end\{aligned\}", math, re.S)
    return [line.replace("&", "").replace(r"\quad", "").strip() for line in inner.group(1).split(r"\\")] if inner else [math]


def terms(latex: str) -> list[str]:
    """The step's symbols and numbers in order: what a layout may not lose or reorder."""
    return re.findall(r"[a-z]_\{[a-z0-9]+\}|\d+(?:\.\d+)?", latex)


def test_a_long_sum_is_broken_into_lines_that_fit(client):
    fit = 0.4
    answer = client.post("/api/layout", json={"steps": [{"latex": TWO_R_C112, "fit": fit}]})
    assert answer.status_code == 200
    [blocks] = answer.json()["steps"]
    lines = [line for block in blocks for line in lines_of(block)]
    assert len(lines) >= 2
    limit = int(math_width(TWO_R_C112) * fit)
    assert all(math_width(line) <= limit for line in lines[:-1]) and lines[0].startswith("c_{112} =")
    assert terms("".join(lines)) == terms(TWO_R_C112)


def test_a_wide_matrix_comes_entry_by_entry_with_its_zeros_named(client):
    """The 2R's C (Spong), written here: C = [[-h q̇2, -h (q̇1 + q̇2)], [h q̇1, 0]] with h = l1 lc2 m2 s2."""
    h = r"l_{1} l_{c2} m_{2} s_{2}"
    latex = (r"C_{kj} = \sum_i c_{ijk}\dot q_i,\quad C = \begin{bmatrix}- " + h + r" \dot{q}_{2} & - " + h + r" \dot{q}_{1} - "
             + h + r" \dot{q}_{2} \\ " + h + r" \dot{q}_{1} & 0\end{bmatrix}")
    [blocks] = client.post("/api/layout", json={"steps": [{"latex": latex, "fit": 0.3}]}).json()["steps"]
    maths = [" ".join(lines_of(block)) for block in blocks]
    assert maths[0] == r"C_{kj} = \sum_i c_{ijk}\dot q_i"
    assert [m.split(" =")[0] for m in maths[1:4]] == ["C_{11}", "C_{12}", "C_{21}"]
    assert maths[1] == r"C_{11} = - " + h + r" \dot{q}_{2}"
    assert maths[-1] == r"\text{every other entry is } 0"  # C_22


def test_the_singular_sets_become_conditions_and_wrapping_prose(client):
    step = next(s for s in derive_kinematics(load_robot("articulated-6r-spherical-wrist"))["steps"] if s["title"] == "Singular configurations")
    [blocks] = client.post("/api/layout", json={"steps": [{"latex": step["latex"], "fit": 0.3}]}).json()["steps"]
    kinds = [next(iter(block)) for block in blocks]
    assert kinds == ["math", "prose"] * 3
    assert blocks[0]["math"] == r"a_{2} c_{2} + a_{3} c_{23} = 0"  # the shoulder: a2 c2 + a3 c23 = 0 (textbook)
    wrist = blocks[3]["prose"]
    assert wrist[0] == ["text", "wrist singularity: axes 4 and 6 are aligned; "] and ["math", r"\theta_{4}"] in wrist
    assert r"\text" not in "".join(text for _, text in wrist)


def test_a_narrow_step_is_unchanged_and_bad_requests_are_located(client):
    [blocks] = client.post("/api/layout", json={"steps": [{"latex": "x = a + b", "fit": 1}]}).json()["steps"]
    assert blocks == [{"math": "x = a + b"}]
    bad = client.post("/api/layout", json={"steps": [{"latex": "x", "fit": 0}]})
    assert bad.status_code == 422 and bad.json()["errors"][0]["loc"][-1] == "fit"
    assert client.post("/api/layout", json={"steps": []}).status_code == 422
