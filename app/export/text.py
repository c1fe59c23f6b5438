"""What the LaTeX and Markdown documents share: the DH table's cells, step titles, scanning step LaTeX.

Step titles are plain text with a little notation (``T_0^2``, ``c_121``,
``J (6×2, base frame, [v; ω])``): :func:`title_parts` splits them into text and
math.  :func:`scan` walks the LaTeX of a step at the top level (outside braces,
``\\left … \\right`` and environments), which both documents use to check a
step and the LaTeX document uses to break long sums into lines.

>>> title_parts("Entries of T_0^2")
[('text', 'Entries of '), ('math', 'T_{0}^{2}')]
>>> [t for t in scan(r"a + \\frac{b + c}{2} - d") if t.top and t.text in ("+", "-")]
[Token(text='+', top=True, start=2), Token(text='-', top=True, start=20)]
"""

from __future__ import annotations

import re
import unicodedata
from dataclasses import dataclass

from app import __version__
from app.model.robot import STANDARD, Robot
from app.symbolic.notation import Notation

_TITLE_MATH = re.compile(r"\b([A-Za-z])_([0-9A-Za-z]+)(?:\^([0-9A-Za-z]+))?\b")

# Characters the steps and titles use beyond ASCII, as LaTeX that works in text and in math mode.
UNICODE_LATEX = {
    "×": r"\ensuremath{\times}", "·": r"\ensuremath{\cdot}", "–": r"\text{--}", "—": r"\text{---}",
    "…": r"\ensuremath{\dots}", "°": r"\ensuremath{^\circ}", "±": r"\ensuremath{\pm}", "≤": r"\ensuremath{\leq}",
    "≥": r"\ensuremath{\geq}", "≠": r"\ensuremath{\neq}", "≈": r"\ensuremath{\approx}", "∂": r"\ensuremath{\partial}",
    "→": r"\ensuremath{\rightarrow}", "½": r"\ensuremath{\tfrac12}", "²": r"\ensuremath{^2}", "ᵀ": r"\ensuremath{^T}",
    "′": "'", "‘": "`", "’": "'", "“": "``", "”": "''", "\u00a0": "~",
}
_GREEK_LATEX = {
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa", "lamda", "mu", "nu", "xi",
    "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi", "omega",
}
# Capital Greek letters LaTeX has no command for: they look like Latin letters.
LATIN_LOOKING_GREEK = {
    "Alpha": "A", "Beta": "B", "Epsilon": "E", "Zeta": "Z", "Eta": "H", "Iota": "I", "Kappa": "K", "Mu": "M",
    "Nu": "N", "Rho": "P", "Tau": "T", "Chi": "X",
}


def unicode_latex(char: str) -> str:
    """One non-ASCII character as ASCII LaTeX (Greek letters, the symbols above; accents dropped; else '?')."""
    if char in UNICODE_LATEX:
        return UNICODE_LATEX[char]
    name = unicodedata.name(char, "")
    match = re.fullmatch(r"GREEK (SMALL|CAPITAL) LETTER ([A-Z]+)", name)
    if match and match.group(2).lower() in _GREEK_LATEX:
        letter = match.group(2).lower().replace("lamda", "lambda")
        if match.group(1) == "CAPITAL":
            letter = letter.capitalize()
            if letter in LATIN_LOOKING_GREEK:
                return r"\ensuremath{\mathrm{" + LATIN_LOOKING_GREEK[letter] + "}}"
        return "\\ensuremath{\\" + letter + "}"
    plain = unicodedata.normalize("NFKD", char).encode("ascii", "ignore").decode("ascii")
    return plain or "?"


def title_parts(title: str) -> list[tuple[str, str]]:
    """A step title as ('text', …) and ('math', …) pieces: ``T_0^2`` and ``c_121`` are math."""
    parts: list[tuple[str, str]] = []
    position = 0
    for match in _TITLE_MATH.finditer(title):
        if match.start() > position:
            parts.append(("text", title[position:match.start()]))
        base, sub, sup = match.groups()
        parts.append(("math", f"{base}_{{{sub}}}" + (f"^{{{sup}}}" if sup else "")))
        position = match.end()
    if position < len(title):
        parts.append(("text", title[position:]))
    return parts


@dataclass(frozen=True)
class Token:
    text: str
    top: bool  # outside every brace group, \left…\right pair and environment
    start: int


_TOKEN = re.compile(r"\\(?:[A-Za-z]+|.)|[{}]|[^\\{}]")


def scan(latex: str) -> list[Token]:
    """The tokens of a LaTeX string (control sequences, braces, single characters), each marked top-level or not.

    Raises ValueError when braces, ``\\left``/``\\right`` or ``\\begin``/``\\end`` do not match.
    """
    tokens = []
    braces = 0
    stack: list[str] = []  # "left" or an environment name
    pending_environment = None
    for match in _TOKEN.finditer(latex):
        text = match.group()
        top = braces == 0 and not stack
        if text == "{":
            braces += 1
        elif text == "}":
            braces -= 1
            if braces < 0:
                raise ValueError("a closing brace without an opening one")
        elif text == r"\left":
            stack.append("left")
        elif text == r"\right":
            if not stack or stack.pop() != "left":
                raise ValueError(r"\right without \left")
        elif text in (r"\begin", r"\end"):
            pending_environment = (text, match.end())
        tokens.append(Token(text, top and text not in ("{", "}"), match.start()))
        if pending_environment is not None and pending_environment[1] == match.end():
            name = re.match(r"\{([A-Za-z*]+)\}", latex[match.end():])
            if name is None:
                raise ValueError(f"{text} without an environment name")
            if text == r"\begin":
                stack.append(name.group(1))
            elif not stack or stack.pop() != name.group(1):
                raise ValueError(rf"\end{{{name.group(1)}}} does not match")
            pending_environment = None
    if braces or stack:
        raise ValueError("unbalanced braces, \\left/\\right or environments")
    return tokens


def macros(latex: str) -> set[str]:
    """The control words of a LaTeX string (``\\frac`` → ``frac``)."""
    return set(re.findall(r"\\([A-Za-z]+)", latex))


def dh_cells(robot: Robot, notation: Notation) -> list[list[str]]:
    """The LaTeX of each row's a, α, d, θ, joint variables starred as in the book."""
    rows = []
    variables = set(robot.joint_variables)
    for joint in robot.joints:
        cells = []
        for key in ("a", "alpha", "d", "theta"):
            value = getattr(joint.row, key)
            text = notation.latex(value)
            cells.append(text + ("^{*}" if value.free_symbols & variables else ""))
        rows.append(cells)
    return rows


def dh_headers(robot: Robot) -> list[str]:
    if robot.convention == STANDARD:
        return ["a_i", r"\alpha_i", "d_i", r"\theta_i"]
    return ["a_{i-1}", r"\alpha_{i-1}", "d_i", r"\theta_i"]


def provenance(robot: Robot, robot_id: str) -> str:
    return (f"Generated by dhlab {__version__} from the robot {robot_id} ({robot.dof} joints, "
            f"{robot.convention} DH convention); units SI and radians.")
