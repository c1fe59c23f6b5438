r"""The whole derivation as Markdown with math: ``$$ … $$`` display blocks, a ``##`` heading a step.

For renderers with TeX math (GitHub, GitLab, Jupyter, Obsidian, pandoc,
VS Code).  The DH table is a Markdown table with ``$…$`` cells.  User text (the
robot's name and description) is escaped, HTML included, so it renders as text.

>>> from app.model import load_robot
>>> from app.symbolic.derivation import derive_kinematics
>>> robot = load_robot("planar-2r")
>>> text = markdown_document(robot, derive_kinematics(robot), robot_id="planar-2r")
>>> text.splitlines()[0], "| 1 | R | $l_{1}$ | $0$ | $0$ | $q_{1}^{*}$ |" in text
('# Planar 2R: kinematics', True)
"""

from __future__ import annotations

import re

from app.export.latex import ENTRY_BY_ENTRY, LINE_WIDTH, matrix_entries, matrix_width
from app.export.text import dh_cells, dh_headers, provenance, title_parts
from app.model.expressions import symbol
from app.model.robot import Robot
from app.symbolic.notation import Notation, float_text

_MARKDOWN_SPECIALS = re.compile(r"([\\`*_\[\]|~$])")
_BLOCK_START = re.compile(r"[#+-]|\d+[.)]")


def escape_markdown(text: str) -> str:
    """Text that renders as itself on one line: emphasis, code, links, tables and math marks backslash-escaped,
    HTML characters as entities, and nothing that starts a heading, quote or list."""
    text = " ".join(text.split())
    text = text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    text = _MARKDOWN_SPECIALS.sub(r"\\\1", text)
    start = _BLOCK_START.match(text)
    if start:
        cut = start.end() - 1
        text = text[:cut] + "\\" + text[cut:]
    return text


def _cell(latex: str) -> str:
    """Math in a table cell: a | would end the cell."""
    return "$" + latex.replace("|", r"\vert ") + "$"


def _title(title: str) -> str:
    return "".join(f"${text}$" if kind == "math" else escape_markdown(text) for kind, text in title_parts(title))


def _displays(latex: str) -> list[str]:
    """A step's math as displays: one, or a matrix too large to read entry by entry, as in the LaTeX document."""
    entries = matrix_entries(latex) if matrix_width(latex) > ENTRY_BY_ENTRY * LINE_WIDTH else None
    if entries is None:
        return [latex]
    before, lines = entries
    return ([before] if before else []) + lines


def markdown_document(robot: Robot, kinematics: dict, dynamics: dict | None = None, robot_id: str = "robot") -> str:
    """The Markdown document of the kinematics (and dynamics) derivation of ``robot``."""
    notation = Notation.of(robot)
    lines = [f"# {escape_markdown(robot.name)}: {'kinematics and dynamics' if dynamics is not None else 'kinematics'}", ""]
    lines += [f"*{escape_markdown(provenance(robot, robot_id))}*", ""]
    if robot.description:
        lines += [escape_markdown(robot.description), ""]
    headers = dh_headers(robot)
    lines += [
        f"## The robot ({robot.convention} DH)",
        "",
        "| $i$ | type | " + " | ".join(_cell(h) for h in headers) + " | limits |",
        "|---|---|" + "---|" * len(headers) + "---|",
    ]
    for joint, cells in zip(robot.joints, dh_cells(robot, notation)):
        limits = f"[{float_text(joint.limits[0])}, {float_text(joint.limits[1])}]"
        lines.append(f"| {joint.index} | {joint.type} | " + " | ".join(_cell(c) for c in cells) + f" | {limits} |")
    lines += ["", "Joint variables are starred."]
    if robot.parameters:
        lines += ["", "| parameter | value |", "|---|---|"]
        lines += [f"| {_cell(notation.latex(symbol(name)))} | {float_text(value)} |" for name, value in sorted(robot.parameters.items())]
    gravity = ", ".join(notation.latex(g) for g in robot.gravity)
    lines += ["", f"Gravity in the base frame: $g = ({gravity})$.", ""]
    parts = [("Kinematics", kinematics["steps"])]
    if dynamics is not None:
        parts.append(("Dynamics (Euler–Lagrange)", dynamics["steps"]))
    for heading, steps in parts:
        lines += ["---", "", f"**{heading}**", ""]
        for step in steps:
            lines += [f"## {_title(step['title'])}", ""]
            for latex in _displays(step["latex"]):
                lines += ["$$", " ".join(latex.split()).replace("$$", "$ $"), "$$", ""]
    return "\n".join(lines)
