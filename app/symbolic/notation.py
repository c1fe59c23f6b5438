"""The textbook's notation: ``c_{1}``, ``s_{23}``, ``c_{234}``, ``\\dot{q}_{1}``, ``l_{c1}``, and numbers as typed.

Numbers are exact rationals in the arithmetic; printed, they follow how the
robot's cells were typed (:mod:`app.model.numbers`): in a robot typed with
decimals a rational whose denominator divides a power of ten is its exact
decimal (``0.4318``, never rounded) unless the user typed it as a fraction; in
a robot typed without decimals every rational is a fraction (``\\frac{l_{1}}{2}``);
any other rational is a fraction (``1/3``) and a rational multiple of π keeps
its fraction (``\\frac{\\pi}{2}``).  Without a robot, decimals print.  Every
printed number reads back, with :func:`app.model.expressions.parse_expression`,
as the exact value.

>>> from sympy import Rational, pi
>>> decimal_text(Rational(2159, 5000)), decimal_text(Rational(-1, 3))
('0.4318', None)
>>> from sympy import cos, sin, symbols
>>> Notation([]).latex(Rational(-3001, 20000)*symbols("a2", real=True) + pi/2 + Rational(1, 3))
'\\\\frac{1}{3} + \\\\frac{\\\\pi}{2} - 0.15005 a_{2}'
>>> q1, q2, q3, a2 = symbols("q1 q2 q3 a2", real=True)
>>> notation = Notation([q1, q2, q3])
>>> notation.latex(a2*cos(q1)*cos(q2 + q3) - sin(q2 - q1))
'a_{2} c_{1} c_{23} + \\\\sin{\\\\left(q_{1} - q_{2} \\\\right)}'
>>> notation.latex(symbols("q1_dot lc2", real=True)[0] ** 2)
'\\\\dot{q}_{1}^{2}'
"""

from __future__ import annotations

import re

import sympy
from sympy.printing.latex import LatexPrinter

from app.model.numbers import AS_DECIMALS, DecimalTextPrinter, NumberStyle, decimal_coefficient, decimal_text
from app.model.robot import Robot

# Bumped whenever printed derivations change, so cached answers printed the old way are not served.
NOTATION_VERSION = 3

_INDEXED_NAME = re.compile(r"([A-Za-z]+?)(c?)(\d+)\Z")
_GREEK = {
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa", "lambda", "mu",
    "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi", "omega",
}


def symbol_latex(name: str) -> str:
    """``q1`` → ``q_{1}``, ``q1_dot`` → ``\\dot{q}_{1}``, ``lc2`` → ``l_{c2}``, ``theta3`` → ``\\theta_{3}``."""
    for suffix, accent in (("_ddot", r"\ddot"), ("_dot", r"\dot")):
        if name.endswith(suffix):
            inner = name[: -len(suffix)]
            match = _INDEXED_NAME.match(inner)
            if match:
                base, c, digits = match.groups()
                return f"{accent}{{{_base_latex(base)}}}_{{{c}{digits}}}"
            return f"{accent}{{{_base_latex(inner)}}}"
    match = _INDEXED_NAME.match(name)
    if match:
        base, c, digits = match.groups()
        return f"{_base_latex(base)}_{{{c}{digits}}}"
    if "_" in name:
        base, _, subscript = name.partition("_")
        return f"{_base_latex(base)}_{{{subscript.replace('_', ',')}}}"
    return _base_latex(name)


def _base_latex(base: str) -> str:
    if base.lower() in _GREEK:
        return "\\" + base
    return base if len(base) == 1 else rf"\mathrm{{{base}}}"


def float_text(value: float) -> str:
    """A float typed by the user (a parameter value, a joint limit) as the shortest decimal that is that float:
    ``9.81``, ``-2.792527``, ``3``, ``0.00001``, never rounded to a few digits as ``:g`` would."""
    if value == int(value) and abs(value) < 1e16:
        return str(int(value))
    return decimal_text(sympy.Rational(repr(value))) or repr(value)


class _TextbookPrinter(LatexPrinter):
    def __init__(self, joint_indices: dict[sympy.Symbol, int], style: NumberStyle = AS_DECIMALS):
        super().__init__({"mul_symbol": None})
        self.joint_indices = joint_indices
        self.style = style
        self.verbatim: dict[sympy.Expr, str] = {}  # subexpressions shown as given (a ratio of typed decimals)

    def _print(self, expr, **kwargs) -> str:
        if self.verbatim and expr in self.verbatim:
            return self.verbatim[expr]
        return super()._print(expr, **kwargs)

    def _print_Rational(self, expr: sympy.Rational) -> str:
        return self.style.decimal(expr) or super()._print_Rational(expr)

    def _factor_key(self, factor: sympy.Expr) -> tuple:
        """Numbers, then parameters, then c/s by joint index, shorter angles first: a_{2} c_{1} s_{6} c_{234}."""
        base = factor.as_base_exp()[0]
        if isinstance(base, (sympy.cos, sympy.sin)):
            indices = self._angle_indices(base.args[0])
            if indices is not None:
                return (2, len(indices), indices, isinstance(base, sympy.sin))
            return (3, 0, str(base), 0)
        if base.is_Symbol and base in self.joint_indices:
            return (1, 1, str(self.joint_indices[base]), 0)
        if base.is_Symbol:
            return (1, 0, base.name, 0)
        return (4, 0, str(base), 0)

    def _print_Mul(self, expr: sympy.Expr) -> str:
        if not expr.is_Mul:  # sympy's _print_Pow hands 1/x here
            return super()._print_Mul(expr)
        coefficient, factors = expr.as_coeff_mul()
        ordered = sorted(factors, key=self._factor_key)
        decimal = decimal_coefficient(expr, self.style)
        if decimal is None and coefficient != 1:
            ordered.insert(0, coefficient)
        saved, self._settings["order"] = self._settings["order"], "none"
        try:
            rest = sympy.Mul._from_args(ordered) if len(ordered) > 1 else ordered[0]
            text = super()._print_Mul(rest) if rest.is_Mul else self._print(rest)
        finally:
            self._settings["order"] = saved
        if decimal is None:
            return text
        # 0.4318 c_{1} c_{2}, not \frac{2159 c_{1} c_{2}}{5000}
        if self._needs_mul_brackets(rest, first=False, last=True):
            text = rf"\left({text}\right)"
        sign, number = ("- ", decimal[0][1:]) if decimal[0].startswith("-") else ("", decimal[0])
        if text.startswith(r"\frac{1}{"):
            return sign + r"\frac{" + number + text[len(r"\frac{1"):]
        return f"{sign}{number} \\cdot {text}" if text[:1].isdigit() else f"{sign}{number} {text}"

    def _print_Add(self, expr: sympy.Expr, order: str | None = None) -> str:
        terms = self._as_ordered_terms(expr, order=order)
        terms = sorted(terms, key=lambda term: term.could_extract_minus_sign())
        saved, self._settings["order"] = self._settings["order"], "none"
        try:
            return super()._print_Add(sympy.Add._from_args(terms), order="none")
        finally:
            self._settings["order"] = saved

    def _print_Symbol(self, expr: sympy.Symbol, style: str = "plain") -> str:
        return symbol_latex(expr.name)

    def _angle_indices(self, angle: sympy.Expr) -> str | None:
        """'23' for q2 + q3; None unless the angle is a plain sum of distinct joint variables."""
        indices = []
        for term in sympy.Add.make_args(angle):
            if term not in self.joint_indices:
                return None
            indices.append(self.joint_indices[term])
        if max(indices) >= 10:
            return None
        return "".join(str(i) for i in sorted(indices))

    def _print_trig(self, expr: sympy.Expr, letter: str, exp: str | None) -> str | None:
        indices = self._angle_indices(expr.args[0])
        if indices is None:
            return None
        text = f"{letter}_{{{indices}}}"
        return f"{text}^{{{exp}}}" if exp else text

    def _print_cos(self, expr: sympy.Expr, exp: str | None = None) -> str:
        return self._print_trig(expr, "c", exp) or self._print_named(r"\cos", expr, exp)

    def _print_sin(self, expr: sympy.Expr, exp: str | None = None) -> str:
        return self._print_trig(expr, "s", exp) or self._print_named(r"\sin", expr, exp)

    def _print_named(self, name: str, expr: sympy.Expr, exp: str | None) -> str:
        power = f"^{{{exp}}}" if exp else ""
        return rf"{name}{power}{{\left({self._print(expr.args[0])} \right)}}"


class Notation:
    """Prints expressions of one robot in its textbook shorthand (joint i's variable gives index i) and its
    numbers as its cells write them (:class:`~app.model.numbers.NumberStyle`)."""

    def __init__(self, joint_variables: list[sympy.Symbol], style: NumberStyle = AS_DECIMALS):
        self.style = style
        self.printer = _TextbookPrinter({q: i for i, q in enumerate(joint_variables, start=1)}, style)
        self._printed: dict[sympy.Expr, str] = {}  # a derivation prints T0^n and J in its steps and in its fields

    @classmethod
    def of(cls, robot: Robot) -> Notation:
        """The notation of ``robot``: its joint variables and its number style."""
        return cls(robot.joint_variables, robot.numbers)

    def latex(self, expr: sympy.Expr, verbatim: dict[sympy.Expr, str] | None = None) -> str:
        """The LaTeX of ``expr``; ``verbatim`` shows some subexpressions as given LaTeX (``\\operatorname{atan}``
        of a ratio of two typed decimals, which sympy would have divided out)."""
        if not verbatim and expr in self._printed:
            return self._printed[expr]
        self.printer.verbatim = verbatim or {}
        try:
            text = self.printer.doprint(expr)
        finally:
            self.printer.verbatim = {}
        if not verbatim:
            self._printed[expr] = text
        return text

    def matrix_latex(self, matrix: sympy.MatrixBase) -> str:
        rows = [" & ".join(self.latex(matrix[i, j]) for j in range(matrix.cols)) for i in range(matrix.rows)]
        return "\\begin{bmatrix}" + " \\\\ ".join(rows) + "\\end{bmatrix}"

    def matrix(self, matrix: sympy.MatrixBase) -> dict:
        """The contract's Matrix: rows, cols, entries (expression-language strings) and latex."""
        return {
            "rows": matrix.rows,
            "cols": matrix.cols,
            "entries": [[expression_text(matrix[i, j], self.style) for j in range(matrix.cols)] for i in range(matrix.rows)],
            "latex": self.matrix_latex(matrix),
        }

    def expression(self, expr: sympy.Expr) -> dict:
        """The contract's Expression: {"expr", "latex"}."""
        return {"expr": expression_text(expr, self.style), "latex": self.latex(expr)}


def expression_text(expr: sympy.Expr, style: NumberStyle = AS_DECIMALS) -> str:
    """The expression in the cell language, parseable by :func:`app.model.expressions.parse_expression`.

    ``sign`` (the derivative of Abs) is not in the language: it is written x/Abs(x).
    """
    if expr.has(sympy.sign):
        expr = expr.replace(sympy.sign, lambda x: x / sympy.Abs(x))
    return DecimalTextPrinter(style=style).doprint(expr)


class _TextbookTextPrinter(DecimalTextPrinter):
    """Plain-text shorthand for terminals: ``a2*c1*c23``."""

    def __init__(self, joint_indices: dict[sympy.Symbol, int], style: NumberStyle = AS_DECIMALS):
        super().__init__({"order": "none"}, style)
        self.latex_printer = _TextbookPrinter(joint_indices, style)

    def _trig(self, expr: sympy.Expr, letter: str) -> str:
        indices = self.latex_printer._angle_indices(expr.args[0])
        return f"{letter}{indices}" if indices is not None else self._print_Function(expr)

    def _print_cos(self, expr: sympy.Expr) -> str:
        return self._trig(expr, "c")

    def _print_sin(self, expr: sympy.Expr) -> str:
        return self._trig(expr, "s")

    def _print_Mul(self, expr: sympy.Expr) -> str:
        coefficient, factors = expr.as_coeff_mul()
        ordered = sorted(factors, key=self.latex_printer._factor_key)
        if coefficient != 1:
            ordered.insert(0, coefficient)
        return super()._print_Mul(sympy.Mul._from_args(ordered) if len(ordered) > 1 else ordered[0])


def textbook_text(expr: sympy.Expr, joint_variables: list[sympy.Symbol], style: NumberStyle = AS_DECIMALS) -> str:
    """``a2*c1*c2 + a3*c1*c23``: the shorthand a student types (and the answer checker reads).

    >>> from sympy import cos, symbols
    >>> q1, q2, q3, a3 = symbols("q1 q2 q3 a3", real=True)
    >>> textbook_text(a3*cos(q2 + q3)*cos(q1), [q1, q2, q3])
    'a3*c1*c23'
    """
    return _TextbookTextPrinter({q: i for i, q in enumerate(joint_variables, start=1)}, style).doprint(expr)


_GREEK_IN_TEXT = {"θ": r"\theta", "α": r"\alpha", "σ": r"\sigma", "φ": r"\phi", "τ": r"\tau"}


def text_latex(text: str) -> str:
    r"""Prose as LaTeX: ``\text{…}`` with Greek letters (θ4) set in math, where fonts have them.

    >>> text_latex("θ4 and θ6 can no longer be told apart")
    '\\text{}\\theta_{4}\\text{ and }\\theta_{6}\\text{ can no longer be told apart}'
    """
    parts = re.split(r"([θασφτ])(\d*)", text)
    out = [rf"\text{{{parts[0]}}}"]
    for letter, index, rest in zip(parts[1::3], parts[2::3], parts[3::3]):
        out.append(_GREEK_IN_TEXT[letter] + (f"_{{{index}}}" if index else ""))
        out.append(rf"\text{{{rest}}}" if rest else "")
    return "".join(out)
