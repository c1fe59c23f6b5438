"""A matrix too large to read (wider than two lines: a 6-axis C) is written entry by entry in the LaTeX and Markdown
exports, C_kj = … a display, instead of one display shrunk to a few percent (issue 20)."""

from __future__ import annotations

import re

from app.export.latex import LINE_WIDTH, latex_document
from app.export.markdown import markdown_document
from app.model import load_robot

ROBOT = load_robot("planar-2r")


def wide_entry(k: int, j: int) -> str:
    return " + ".join(f"a_{{{k}{j}{t}}} q_{{{t % 3 + 1}}}" for t in range(60))


def wide_step() -> dict:
    """C_{kj} = Σ …, C = a 3 × 3 matrix whose entries are 60-term sums, and C_32 = 0."""
    rows = [" & ".join("0" if (k, j) == (3, 2) else wide_entry(k, j) for j in (1, 2, 3)) for k in (1, 2, 3)]
    return {"title": "Coriolis and centrifugal matrix",
            "latex": r"C_{kj} = \sum_i c_{ijk}\dot q_i,\quad C = \begin{bmatrix}" + r" \\ ".join(rows) + r"\end{bmatrix}"}


def unbroken(latex: str) -> str:
    """The math of a display without the line breaks the export put in."""
    latex = re.sub(r"\\begin\{aligned\}|\\end\{aligned\}|\\\\|&|\\quad", "", latex)
    return " ".join(latex.split())


def test_the_latex_document_writes_a_huge_matrix_entry_by_entry():
    document = latex_document(ROBOT, {"steps": [wide_step()]})
    section = document.split(r"\subsection{Coriolis and centrifugal matrix}")[1].split(r"\end{document}")[0]
    displays = re.findall(r"\\\[ \\dhlabfit\{(.*?)\} \\\]", section, re.S)
    assert r"\begin{bmatrix}" not in section and len(displays) == 1 + 8 + 1
    assert unbroken(displays[0]) == r"C_{kj} = \sum_i c_{ijk}\dot q_i"
    entries = {unbroken(d).split(" = ")[0]: unbroken(d).split(" = ", 1)[1] for d in displays[1:-1]}
    assert sorted(entries) == sorted(f"C_{{{k}{j}}}" for k in (1, 2, 3) for j in (1, 2, 3) if (k, j) != (3, 2))
    for name, value in entries.items():
        k, j = int(name[3]), int(name[4])
        assert value == " ".join(wide_entry(k, j).split())  # every term, in order, none lost to a line break
    assert unbroken(displays[-1]) == r"\text{every other entry is } 0"
    assert all(len(line) < 4 * LINE_WIDTH for d in displays for line in d.split(r"\\"))  # broken into lines


def test_the_markdown_document_writes_it_entry_by_entry_too():
    text = markdown_document(ROBOT, {"steps": [wide_step()]})
    section = text.split("## Coriolis and centrifugal matrix")[1]
    blocks = re.findall(r"\$\$\n(.*?)\n\$\$", section, re.S)
    assert len(blocks) == 10 and blocks[1] == "C_{11} = " + wide_entry(1, 1) and r"\begin{bmatrix}" not in section


def test_a_matrix_that_fits_stays_one_display():
    step = {"title": "T_0^2", "latex": r"T_0^{2} = \begin{bmatrix}c_{12} & - s_{12} \\ s_{12} & c_{12}\end{bmatrix}"}
    assert r"\begin{bmatrix}c_{12}" in latex_document(ROBOT, {"steps": [step]})
    assert markdown_document(ROBOT, {"steps": [step]}).count("$$\n") == 2
