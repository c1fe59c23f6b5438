r"""The whole derivation as a standalone LaTeX document (pdflatex, standard packages only).

``\documentclass{article}`` with amsmath, amssymb, graphicx and geometry
(all in TeX Live's basic scheme and Debian's texlive-latex-base); the document
is pure ASCII, so it needs no inputenc.  Its parts:

* a title with the robot's name, its description, the DH table (a tabular,
  joint variables starred) and the parameter values;
* every step of the kinematics (then the dynamics) derivation in order, its
  title a subsection and its math a display ``\[ … \]``.  Long sums are broken
  at top-level + and − into aligned lines, an ``aligned`` block whose rows are
  too wide becomes one display a row, and anything still wider than the line
  (a 6 × 6 Jacobian) is scaled down to the line width by ``\dhlabfit``
  (``\resizebox``, only when it does not fit); a matrix too large to read so
  (wider than two lines, as a 6-axis C) is written entry by entry instead,
  ``C_{kj} = …`` a display (:func:`matrix_entries`).

The steps' LaTeX is written for KaTeX; each step is checked before it goes in
(balanced braces, ``\left``/``\right`` and environments, only known commands,
no ``%``, ``#`` or ``$``) and a step that fails is shown as escaped source
instead, so the document always compiles.

>>> from app.model import load_robot
>>> from app.symbolic.derivation import derive_kinematics
>>> robot = load_robot("planar-2r")
>>> document = latex_document(robot, derive_kinematics(robot), robot_id="planar-2r")
>>> document.splitlines()[1], document.count(r"\subsection{") > 5, document.isascii()
('\\documentclass[10pt]{article}', True, True)
"""

from __future__ import annotations

import re

from app.export.text import (
    LATIN_LOOKING_GREEK,
    dh_cells,
    dh_headers,
    macros,
    provenance,
    scan,
    title_parts,
    unicode_latex,
)
from app.model.expressions import symbol
from app.model.robot import Robot
from app.symbolic.notation import Notation, float_text

PACKAGES = ("amsmath", "amssymb", "graphicx", "geometry")
ENTRY_BY_ENTRY = 2  # a matrix wider than this many lines would shrink below half size: written entry by entry
LINE_WIDTH = 125  # rough number of characters of math (by _width) that fit on a line at \small with 1.8 cm margins
SAFE_MACROS = {
    "begin", "end", "left", "right", "frac", "tfrac", "dfrac", "sqrt", "text", "mathrm", "operatorname", "dot", "ddot",
    "cdot", "times", "quad", "qquad", "hline", "sum", "partial", "det", "sin", "cos", "tan", "Rightarrow",
    "Leftrightarrow", "ensuremath", "circ", "dots", "ldots", "cdots", "pm", "leq", "geq", "neq", "approx", "rightarrow",
    "infty", "vert", "lvert", "rvert", "in", "mid", "ne", "le", "ge", "Bigl", "Bigr", "max", "min",
    "alpha", "beta", "gamma", "delta", "epsilon", "varepsilon", "zeta", "eta", "theta", "vartheta", "iota", "kappa",
    "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "varphi", "chi", "psi", "omega",
    "Gamma", "Delta", "Theta", "Lambda", "Xi", "Pi", "Sigma", "Upsilon", "Phi", "Psi", "Omega", *LATIN_LOOKING_GREEK,
}
SAFE_ENVIRONMENTS = {"bmatrix", "pmatrix", "matrix", "aligned", "array", "cases"}
_TEXT_SPECIALS = {
    "\\": r"\textbackslash{}", "{": r"\{", "}": r"\}", "$": r"\$", "&": r"\&", "#": r"\#", "^": r"\^{}", "_": r"\_",
    "%": r"\%", "~": r"\~{}", "<": r"\textless{}", ">": r"\textgreater{}", "|": r"\textbar{}",
}
_TEXT_DASHES = {"–": "--", "—": "---"}

PREAMBLE = r"""\usepackage{amsmath}
\usepackage{amssymb}
\usepackage{graphicx}
\usepackage[margin=1.8cm]{geometry}
\setcounter{MaxMatrixCols}{20}
\newsavebox{\dhlabbox}
%% \dhlabfit{math}: the math in display style, scaled down to the line width only when it is wider
\newcommand{\dhlabfit}[1]{\sbox{\dhlabbox}{$\displaystyle #1$}%
  \ifdim\wd\dhlabbox>\linewidth\resizebox{\linewidth}{!}{\usebox{\dhlabbox}}\else\usebox{\dhlabbox}\fi}
""" + "".join(rf"\providecommand{{\{name}}}{{\mathrm{{{latin}}}}}" + "\n" for name, latin in LATIN_LOOKING_GREEK.items())


def escape_text(text: str) -> str:
    """User or title text for LaTeX's text mode: specials escaped, non-ASCII as ASCII LaTeX."""
    out = []
    for char in text:
        if char in _TEXT_SPECIALS:
            out.append(_TEXT_SPECIALS[char])
        elif char in _TEXT_DASHES:
            out.append(_TEXT_DASHES[char])
        elif char == "\n":
            out.append(" ")
        elif not char.isascii():
            out.append(unicode_latex(char))
        elif char.isprintable():
            out.append(char)
    return "".join(out)


def ascii_math(latex: str) -> str:
    """Step LaTeX with every non-ASCII character (θ, ×, – in ``\\text{…}``) written as ASCII LaTeX."""
    return "".join(unicode_latex(c) if not c.isascii() else c for c in latex)


def step_problem(latex: str) -> str | None:
    """Why a step's LaTeX cannot go into the document as math, or None when it can."""
    if re.search(r"(?<!\\)[%#$]", latex):
        return "it contains %, # or $"
    try:
        tokens = scan(latex)
    except ValueError as error:
        return str(error)
    unknown = sorted(macros(latex) - SAFE_MACROS)
    if unknown:
        return "it uses " + ", ".join("\\" + m for m in unknown)
    environments = set(re.findall(r"\\(?:begin|end)\{([^}]*)\}", latex))
    if environments - SAFE_ENVIRONMENTS:
        return "it uses the environment " + ", ".join(sorted(environments - SAFE_ENVIRONMENTS))
    if any(t.top and t.text in ("&", r"\\") for t in tokens):
        return "it has & or \\\\ outside an environment"
    return None


_ENVIRONMENT = re.compile(r"\\begin\{([A-Za-z*]+)\}(?:\{[^{}]*\})?((?:(?!\\begin\{).)*?)\\end\{\1\}", re.S)


def math_width(latex: str) -> int:
    """A rough count of the characters a piece of math takes on the line: a matrix or aligned block is as wide as
    its widest row, a fraction as its wider part, scripts count half."""
    previous = None
    while latex != previous:  # innermost environments first
        previous = latex
        latex = _ENVIRONMENT.sub(
            lambda m: "x" * max(sum(_flat_width(cell) + 2 for cell in row.split("&")) for row in m.group(2).split(r"\\")),
            latex, count=1)
    return _flat_width(latex)


def _flat_width(latex: str) -> int:
    text = re.sub(r"\\(left|right|Bigl|Bigr|displaystyle|hline)(?![A-Za-z])|\s", "", latex)
    text = re.sub(r"\\[td]?frac(?![A-Za-z])", "/", text)
    text = re.sub(r"\\[A-Za-z]+", "x", text)
    previous = None
    while text != previous:  # innermost groups first
        previous = text
        text = re.sub(r"/\{([^{}]*)\}\{([^{}]*)\}", lambda m: "x" * max(len(m.group(1)), len(m.group(2))), text)
        text = re.sub(r"[_^]\{([^{}]*)\}", lambda m: "x" * ((len(m.group(1)) + 1) // 2), text)
        text = re.sub(r"\{([^{}]*)\}", r"\1", text)
    return len(text)


def _cuts(latex: str) -> list[int]:
    r"""Where a line may break: before a top-level binary + − =, and after a top-level ``,\;`` or ``,\quad``."""
    tokens = scan(latex)
    cuts = []
    for index, token in enumerate(tokens):
        if not token.top:
            continue
        if token.text in ("+", "-", "=") and token.start > 0 and latex[token.start - 1] == " ":
            cuts.append(token.start)
        elif token.text == "," and index + 2 < len(tokens) and tokens[index + 1].text in (r"\;", r"\quad", r"\qquad"):
            cuts.append(tokens[index + 2].start)
    return cuts


def break_lines(latex: str, width: int = LINE_WIDTH) -> str:
    r"""Break long math at top-level + − = and list separators into the lines of an ``aligned`` block (short math
    is unchanged); no line is cut shorter than a third of the width.

    >>> text = break_lines("x = " + " + ".join(f"a_{{{i}}}" for i in range(40)), width=40)
    >>> text.startswith(r"\begin{aligned}& x = a_{0} + a_{1} + "), text.count(r" \\ &\quad + ")
    (True, 3)
    >>> break_lines("x = a + b")
    'x = a + b'
    """
    if math_width(latex) <= width:
        return latex
    latex = _unpair_delimiters(latex)
    cuts = _cuts(latex)
    lines, start = [], 0
    for position, end in zip(cuts, cuts[1:] + [len(latex)]):
        if math_width(latex[start:end]) > width and math_width(latex[start:position]) >= width // 3:
            lines.append(latex[start:position].strip())
            start = position
    lines.append(latex[start:].strip())
    if len(lines) == 1:
        return latex
    return r"\begin{aligned}& " + r" \\ &\quad ".join(lines) + r"\end{aligned}"


def _unpair_delimiters(latex: str) -> str:
    r"""``\left( … \right)`` outside braces as ``\Bigl( … \Bigr)``, so a long parenthesis may break across lines
    (``\left`` and ``\right`` must stand on one line)."""
    out, depth = [], 0
    tokens = scan(latex)
    for index, token in enumerate(tokens):
        text = token.text
        if text == "{":
            depth += 1
        elif text == "}":
            depth -= 1
        elif text in (r"\left", r"\right") and depth == 0:
            following = tokens[index + 1].text if index + 1 < len(tokens) else ""
            text = "" if following == "." else (r"\Bigl" if text == r"\left" else r"\Bigr")
        elif text == "." and index and tokens[index - 1].text in (r"\left", r"\right") and depth == 0:
            text = ""
        out.append(text)
    return "".join(out)


def aligned_rows(latex: str) -> list[str] | None:
    """The rows of a step that is one ``aligned`` block, without their alignment marks; else None."""
    match = re.fullmatch(r"\\begin\{aligned\}(.*)\\end\{aligned\}", latex.strip(), re.S)
    if match is None:
        return None
    inner = match.group(1)
    try:
        tokens = scan(inner)
    except ValueError:
        return None
    rows, current = [], []
    for token in tokens:
        if token.top and token.text == r"\\":
            rows.append("".join(current))
            current = []
        elif not (token.top and token.text == "&"):
            current.append(token.text)
    rows.append("".join(current))
    return [row.strip() for row in rows if row.strip()]


_FINAL_MATRIX = re.compile(
    r"(?P<name>[^=]*?)\s*=\s*(?:(?P<product>[^=]*?)\s*=\s*)?\\begin\{bmatrix\}(?P<body>.*)\\end\{bmatrix\}\s*$", re.S)

def split_top(latex: str, separator: str) -> list[str]:
    """``latex`` cut at each top-level ``separator`` token (``\\\\`` or ``&``), outside braces and environments."""
    pieces, start = [], 0
    for token in scan(latex):
        if token.top and token.text == separator:
            pieces.append(latex[start:token.start])
            start = token.start + len(token.text)
    pieces.append(latex[start:])
    return pieces


def _entry_name(name: str, k: int, j: int, wide: bool) -> str:
    """C, k, j → C_{kj}; D(q) → D_{kj}; T_{0}^{6} → (T_{0}^{6})_{kj}; indices with a comma past 9."""
    name = re.sub(r"\(q\)$", "", name.strip())
    index = f"{k},{j}" if wide else f"{k}{j}"
    return f"{name}_{{{index}}}" if re.fullmatch(r"[A-Za-z]", name) else rf"\left({name}\right)_{{{index}}}"


def matrix_entries(latex: str) -> tuple[str, list[str]] | None:
    r"""A step that ends with a matrix ``X = \begin{bmatrix}…\end{bmatrix}``: (what comes before it, without its
    trailing separator, or ""; the entries as ``X_{kj} = …``, the zero ones left out and named in one last line).
    None for any other step (no final matrix, or a matrix of matrices).

    >>> matrix_entries(r"C_{kj} = \sum_i c_{ijk}\dot q_i,\quad C = \begin{bmatrix}x & 0 \\ y & z\end{bmatrix}")
    ('C_{kj} = \\sum_i c_{ijk}\\dot q_i', ['C_{11} = x', 'C_{21} = y', 'C_{22} = z', '\\text{every other entry is } 0'])
    """
    final = _final_matrix(latex)
    if final is None:
        return None
    cut, match = final
    rows = [split_top(row, "&") for row in split_top(match.group("body"), r"\\")]
    wide = len(rows) > 9 or max(len(row) for row in rows) > 9
    entries, zeros = [], 0
    for k, row in enumerate(rows, start=1):
        for j, entry in enumerate(row, start=1):
            if entry.strip() == "0":
                zeros += 1
            else:
                entries.append(f"{_entry_name(match.group('name'), k, j, wide)} = {entry.strip()}")
    if zeros:
        entries.append(r"\text{every other entry is } 0")
    before = latex[:cut].strip()
    if match.group("product"):  # T_0^6 = A_1 ⋯ A_6 = [ … ]: the product stays a line of its own
        product = f"{match.group('name').strip()} = {match.group('product').strip()}"
        before = f"{before},\\quad {product}" if before else product
    return before, entries


def _final_matrix(latex: str) -> tuple[int, re.Match] | None:
    r"""Where the final ``X = \begin{bmatrix}…\end{bmatrix}`` of a step starts (0, or the position of the top-level
    ``,\quad`` before it) and its match (name, body); None when the step does not end with one such matrix."""
    if not latex.rstrip().endswith(r"\end{bmatrix}"):
        return None
    try:
        tokens = scan(latex)
    except ValueError:  # unbalanced: not a step of dhlab's (the exports show it as source)
        return None
    cut, rest = 0, latex.strip()
    for index in range(len(tokens) - 2, -1, -1):  # the last top-level ",\quad" (or ",\;"): what follows may be it
        token = tokens[index]
        if token.top and token.text == "," and tokens[index + 1].text in (r"\quad", r"\qquad", r"\;"):
            cut, rest = token.start, latex[tokens[index + 1].start + len(tokens[index + 1].text):].strip()
            break
    match = _FINAL_MATRIX.fullmatch(rest)
    if match is None or r"\begin{bmatrix}" in match.group("body") or not match.group("name").strip():
        return None
    return cut, match


def matrix_width(latex: str) -> int:
    """The width of the final matrix of a step (0 when it has none)."""
    final = _final_matrix(latex)
    return math_width(r"\begin{bmatrix}" + final[1].group("body") + r"\end{bmatrix}") if final else 0


def display(latex: str) -> str:
    """A step's math as one or more displays: long sums broken, wide rows split, a matrix too large to read
    (over :data:`ENTRY_BY_ENTRY` line widths) entry by entry, anything still too wide scaled."""
    latex = ascii_math(latex)
    problem = step_problem(latex)
    if problem is not None:
        return (r"\begin{quote}\small (This step is shown as source: " + escape_text(problem) + r".)\\ \texttt{"
                + escape_text(latex) + r"}\end{quote}")
    entries = matrix_entries(latex) if matrix_width(latex) > ENTRY_BY_ENTRY * LINE_WIDTH else None
    if entries is not None:
        before, lines = entries
        return "\n".join(rf"\[ \dhlabfit{{{break_lines(line)}}} \]" for line in ([before] if before else []) + lines)
    rows = aligned_rows(latex)
    if rows is not None and max(math_width(row) for row in rows) > LINE_WIDTH:
        return "\n".join(rf"\[ \dhlabfit{{{break_lines(row)}}} \]" for row in rows)
    return rf"\[ \dhlabfit{{{break_lines(latex) if rows is None else latex}}} \]"


def _title(title: str) -> str:
    return "".join(f"${text}$" if kind == "math" else escape_text(text) for kind, text in title_parts(title))


def _robot_section(robot: Robot, notation: Notation) -> list[str]:
    headers = dh_headers(robot)
    lines = [r"\section*{The robot}"]
    if robot.description:
        lines += [escape_text(robot.description), ""]
    lines += [
        r"\begin{center}\small",
        r"\begin{tabular}{c|c|" + "c" * 4 + "|c}",
        "$i$ & type & " + " & ".join(f"${h}$" for h in headers) + r" & limits \\ \hline",
    ]
    for joint, cells in zip(robot.joints, dh_cells(robot, notation)):
        kind = "R" if joint.type == "R" else "P"
        limits = f"$[{float_text(joint.limits[0])}, {float_text(joint.limits[1])}]$"
        lines.append(f"{joint.index} & {kind} & " + " & ".join(f"${ascii_math(c)}$" for c in cells) + rf" & {limits} \\")
    lines += [r"\end{tabular}", r"\end{center}", "",
              "Joint variables are starred. " + ("Row $i$ gives $A_i = \\mathrm{Rot}_{z,\\theta_i}\\,\\mathrm{Trans}_{z,d_i}\\,"
                                                 "\\mathrm{Trans}_{x,a_i}\\,\\mathrm{Rot}_{x,\\alpha_i}$ (standard DH)."
                                                 if robot.convention == "standard" else
                                                 "Row $i$ gives $A_i = \\mathrm{Rot}_{x,\\alpha_{i-1}}\\,\\mathrm{Trans}_{x,a_{i-1}}\\,"
                                                 "\\mathrm{Rot}_{z,\\theta_i}\\,\\mathrm{Trans}_{z,d_i}$ (modified DH, Craig)."), ""]
    if robot.parameters:
        values = ", ".join(f"${notation.latex(symbol(name))} = {float_text(value)}$" for name, value in sorted(robot.parameters.items()))
        lines += [r"\noindent Parameter values (the derivation keeps them symbolic): " + values + ".", ""]
    gravity = ", ".join(notation.latex(g) for g in robot.gravity)
    lines += [rf"\noindent Gravity in the base frame: $g = ({ascii_math(gravity)})$.", ""]
    return lines


def latex_document(robot: Robot, kinematics: dict, dynamics: dict | None = None, robot_id: str = "robot") -> str:
    """The standalone LaTeX document of the kinematics (and dynamics) derivation of ``robot``."""
    notation = Notation.of(robot)
    title = escape_text(robot.name) + (": kinematics and dynamics" if dynamics is not None else ": kinematics")
    lines = [
        "% " + escape_text(provenance(robot, robot_id)).replace("%", ""),
        r"\documentclass[10pt]{article}",
        PREAMBLE.rstrip("\n"),
        rf"\title{{{title}}}",
        rf"\author{{{escape_text(provenance(robot, robot_id))}}}",
        r"\date{}",
        r"\begin{document}",
        r"\maketitle",
        r"\small",
        "",
    ]
    lines += _robot_section(robot, notation)
    parts = [("Kinematics", kinematics["steps"])]
    if dynamics is not None:
        parts.append(("Dynamics (Euler--Lagrange)", dynamics["steps"]))
    for heading, steps in parts:
        lines += [rf"\section{{{heading}}}", ""]
        for step in steps:
            lines += [rf"\subsection{{{_title(step['title'])}}}", display(step["latex"]), ""]
    lines.append(r"\end{document}")
    return "\n".join(lines) + "\n"
