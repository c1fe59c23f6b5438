"""The LaTeX and Markdown documents are well formed, complete, and safe with hostile names.

LaTeX: balanced braces, every \\begin{x} closed by its \\end{x} (checked by a
scanner written here), only amsmath, amssymb, graphicx and geometry, ASCII
only, every step's title a subsection in order; and, when pdflatex is on PATH,
the document compiles (``-interaction=nonstopmode -halt-on-error``).
Markdown: a ``##`` heading a step, ``$$`` blocks on their own lines, the DH
table as a Markdown table.
"""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest

from app.export import export_derivation

ROBOTS = [("planar-2r", True), ("scara", True), ("stanford", True), ("five-bar-parallelogram", True),
          ("articulated-6r-spherical-wrist", False)]
ALLOWED_PACKAGES = {"amsmath", "amssymb", "graphicx", "geometry"}
PDFLATEX = shutil.which("pdflatex")
HOSTILE_NAME = r"Evil \input{/etc/passwd} $x$ & 100% #1 ^_~ {unbalanced <b>|</b> *bold* [link](x) θ–ω"


def environments_balanced(text: str) -> None:
    """Every \\begin{x} has its \\end{x}, properly nested; every { its }, ignoring \\{ and \\} (a test-side scanner)."""
    stack = []
    depth = 0
    for match in re.finditer(r"\\begin\{([^}]*)\}|\\end\{([^}]*)\}|\\.|[{}]", text):
        token = match.group(0)
        if match.group(1):
            stack.append(match.group(1))
        elif match.group(2):
            assert stack and stack[-1] == match.group(2), (stack[-3:], match.group(2), text[max(0, match.start() - 200):match.start()])
            stack.pop()
        elif token == "{":
            depth += 1
        elif token == "}":
            depth -= 1
            assert depth >= 0, text[max(0, match.start() - 200):match.start()]
    assert not stack and depth == 0, (stack, depth)


def compile_latex(text: str, directory) -> subprocess.CompletedProcess:
    (directory / "doc.tex").write_text(text)
    return subprocess.run([PDFLATEX, "-interaction=nonstopmode", "-halt-on-error", "-no-shell-escape", "doc.tex"],
                          cwd=directory, capture_output=True, text=True, timeout=240)


@pytest.mark.parametrize("robot_id, dynamics", ROBOTS)
def test_latex_document_is_well_formed(robot_id, dynamics, answers):
    robot, kinematics, dynamics_answer = answers(robot_id, dynamics)
    text = export_derivation(robot, "tex", kinematics, dynamics_answer, robot_id).files[f"{robot_id}.tex"]
    assert text.isascii()
    assert re.search(r"^\\documentclass(\[[^]]*\])?\{article\}$", text, re.M)
    packages = set()
    for match in re.finditer(r"\\usepackage(?:\[[^]]*\])?\{([^}]*)\}", text):
        packages |= {p.strip() for p in match.group(1).split(",")}
    assert packages == ALLOWED_PACKAGES
    environments_balanced(text)
    body = text.split(r"\begin{document}", 1)[1]
    assert body.rstrip().endswith(r"\end{document}")
    assert body.count(r"\[") == body.count(r"\]") > 0
    assert "shown as source" not in body  # every built-in step goes in as math
    assert robot.name.split()[0] in text.split(r"\begin{document}")[0]  # the title
    steps = kinematics["steps"] + (dynamics_answer["steps"] if dynamics_answer else [])
    subsections = re.findall(r"^\\subsection\{(.*)\}$", body, re.M)
    assert len(subsections) == len(steps)
    assert "A_{1}" in subsections[2] and ("Joint torques" in subsections[-1] if dynamics_answer else True)
    assert r"\begin{tabular}" in body  # the DH table


@pytest.mark.skipif(PDFLATEX is None, reason="pdflatex is not on PATH (apt-get install texlive-latex-base): the compile check is skipped")
@pytest.mark.parametrize("robot_id, dynamics", [("planar-2r", True), ("stanford", True), ("articulated-6r-spherical-wrist", False)])
def test_latex_document_compiles(robot_id, dynamics, answers, tmp_path):
    robot, kinematics, dynamics_answer = answers(robot_id, dynamics)
    text = export_derivation(robot, "tex", kinematics, dynamics_answer, robot_id).text()
    result = compile_latex(text, tmp_path)
    assert result.returncode == 0, result.stdout[-3000:]
    assert (tmp_path / "doc.pdf").stat().st_size > 10_000
    log = (tmp_path / "doc.log").read_text(errors="replace")
    assert "Overfull \\hbox" not in log or log.count("Overfull \\hbox") <= 2, "wide math should be broken or scaled"


def hostile_spec() -> dict:
    return {
        "name": HOSTILE_NAME,
        "description": "line one\n\\write18{rm -rf /} % not a comment\n# not a heading",
        "joints": [{"type": "R", "a": "l1"}, {"type": "R", "a": "l2"}],
        "parameters": {"l1": 1.0, "l2": 0.5, "m1": 1.0, "m2": 1.0},
        "links": [{"mass": "m1", "com": ["-l1/2", "0", "0"]}, {"mass": "m2", "com": ["-l2/2", "0", "0"]}],
        "bodies": [{"name": "x}\\input{/etc/passwd}%", "frame": 1, "mass": "1", "com": ["0", "0", "0"]}],
    }


def test_hostile_names_are_escaped_in_latex(answers, tmp_path):
    robot, kinematics, dynamics = answers(hostile_spec())
    text = export_derivation(robot, "tex", kinematics, dynamics).text()
    assert text.isascii()
    environments_balanced(text)
    assert r"\input{" not in text and r"\write18" not in text
    assert "shown as source" in text  # the step whose LaTeX carries the body's name
    if PDFLATEX is None:
        pytest.skip("pdflatex is not on PATH: escaped, but not compiled")
    result = compile_latex(text, tmp_path)
    assert result.returncode == 0, result.stdout[-3000:]


@pytest.mark.parametrize("robot_id, dynamics", [("planar-2r", True), ("scara", True), ("articulated-6r-spherical-wrist", False)])
def test_markdown_has_a_heading_a_step_and_display_math(robot_id, dynamics, answers):
    robot, kinematics, dynamics_answer = answers(robot_id, dynamics)
    text = export_derivation(robot, "md", kinematics, dynamics_answer, robot_id).files[f"{robot_id}.md"]
    lines = text.splitlines()
    assert lines[0].startswith("# ") and robot.name in lines[0]
    steps = kinematics["steps"] + (dynamics_answer["steps"] if dynamics_answer else [])
    headings = [line for line in lines if line.startswith("## ")]
    assert len(headings) == len(steps) + 1  # the robot, then one a step
    fences = [i for i, line in enumerate(lines) if line == "$$"]
    assert len(fences) == 2 * len(steps)
    for start, end in zip(fences[::2], fences[1::2]):
        block = lines[start + 1:end]
        assert len(block) == 1 and block[0].strip() and "$$" not in block[0]
        assert lines[start - 1] == "" and (end + 1 == len(lines) or lines[end + 1] == "")
    table = [line for line in lines if line.startswith("| ")]
    assert table[0].startswith("| $i$ | type |") and len([t for t in table if re.match(r"\| \d+ \| [RP] \|", t)]) == robot.dof
    assert all(line.count("|") == table[0].count("|") for line in table[: robot.dof + 1])


def test_hostile_names_are_escaped_in_markdown(answers):
    robot, kinematics, dynamics = answers(hostile_spec())
    text = export_derivation(robot, "md", kinematics, dynamics).text()
    title = text.splitlines()[0]
    assert "<b>" not in text and "&lt;b&gt;" in title
    assert r"\*bold\*" in title and r"\[link\](x)" in title and r"\$x\$" in title
    assert "\n# not a heading" not in text
