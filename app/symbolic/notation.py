"""The textbook's notation: ``c_{1}``, ``s_{23}``, ``c_{234}``, ``\\dot{q}_{1}``, ``l_{c1}``.

>>> from sympy import cos, sin, symbols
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
from sympy.printing.str import StrPrinter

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


class _TextbookPrinter(LatexPrinter):
    def __init__(self, joint_indices: dict[sympy.Symbol, int]):
        super().__init__({"mul_symbol": None})
        self.joint_indices = joint_indices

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
        coefficient, factors = expr.as_coeff_mul()
        ordered = sorted(factors, key=self._factor_key)
        if coefficient != 1:
            ordered.insert(0, coefficient)
        saved, self._settings["order"] = self._settings["order"], "none"
        try:
            return super()._print_Mul(sympy.Mul._from_args(ordered) if len(ordered) > 1 else ordered[0])
        finally:
            self._settings["order"] = saved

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
    """Prints expressions of one robot in its textbook shorthand (joint i's variable gives index i)."""

    def __init__(self, joint_variables: list[sympy.Symbol]):
        self.printer = _TextbookPrinter({q: i for i, q in enumerate(joint_variables, start=1)})

    def latex(self, expr: sympy.Expr) -> str:
        return self.printer.doprint(expr)

    def matrix_latex(self, matrix: sympy.MatrixBase) -> str:
        rows = [" & ".join(self.latex(matrix[i, j]) for j in range(matrix.cols)) for i in range(matrix.rows)]
        return "\\begin{bmatrix}" + " \\\\ ".join(rows) + "\\end{bmatrix}"

    def matrix(self, matrix: sympy.MatrixBase) -> dict:
        """The contract's Matrix: rows, cols, entries (expression-language strings) and latex."""
        return {
            "rows": matrix.rows,
            "cols": matrix.cols,
            "entries": [[expression_text(matrix[i, j]) for j in range(matrix.cols)] for i in range(matrix.rows)],
            "latex": self.matrix_latex(matrix),
        }

    def expression(self, expr: sympy.Expr) -> dict:
        """The contract's Expression: {"expr", "latex"}."""
        return {"expr": expression_text(expr), "latex": self.latex(expr)}


def expression_text(expr: sympy.Expr) -> str:
    """The expression in the cell language, parseable by :func:`app.model.expressions.parse_expression`.

    ``sign`` (the derivative of Abs) is not in the language: it is written x/Abs(x).
    """
    if expr.has(sympy.sign):
        expr = expr.replace(sympy.sign, lambda x: x / sympy.Abs(x))
    return sympy.sstr(expr, order=None)


class _TextbookTextPrinter(StrPrinter):
    """Plain-text shorthand for terminals: ``a2*c1*c23``."""

    def __init__(self, joint_indices: dict[sympy.Symbol, int]):
        super().__init__({"order": "none"})
        self.latex_printer = _TextbookPrinter(joint_indices)

    def _trig(self, expr: sympy.Expr, letter: str) -> str:
        indices = self.latex_printer._angle_indices(expr.args[0])
        return f"{letter}{indices}" if indices is not None else StrPrinter._print_Function(self, expr)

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


def textbook_text(expr: sympy.Expr, joint_variables: list[sympy.Symbol]) -> str:
    """``a2*c1*c2 + a3*c1*c23``: the shorthand a student types (and the answer checker reads).

    >>> from sympy import cos, symbols
    >>> q1, q2, q3, a3 = symbols("q1 q2 q3 a3", real=True)
    >>> textbook_text(a3*cos(q2 + q3)*cos(q1), [q1, q2, q3])
    'a3*c1*c23'
    """
    return _TextbookTextPrinter({q: i for i, q in enumerate(joint_variables, start=1)}).doprint(expr)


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
