"""Numbers as the user typed them: a robot typed in decimals prints decimals, one typed in fractions fractions.

The arithmetic is exact either way (a decimal cell is an exact rational).  How
a number *prints* follows how the robot's cells were written, recorded once
when the spec is read as a :class:`NumberStyle`:

* ``decimals``: some cell has a decimal literal (``0.4318``, ``1e-3``, a JSON
  float).  Then a rational whose denominator divides a power of ten prints as
  its exact decimal (``0.00876554``, never rounded), everywhere.  Without one
  (the textbook's symbolic tables, ``l1/2``) every rational stays a fraction.
* ``fractions``: the magnitudes typed as fractions (the coefficients of the
  terms of a cell with a division by a whole number and no decimal: ``1/2``,
  ``3*l1/4``), which keep that form even in a decimal robot.  Multiples of π
  always keep their fraction (``pi/2``), so they are not recorded.

The canonical spec (the robot's content address) writes its cells this way
too, so ``1/2`` and ``0.5`` are different robots to the cache, and a spec read
back from its canonical form has the same style.

>>> from sympy import Rational, symbols
>>> l1 = symbols("l1", real=True)
>>> cell_text(Rational(2159, 5000) + l1 / 2, NumberStyle(decimals=True))
'0.5*l1 + 0.4318'
>>> cell_text(Rational(2159, 5000) + l1 / 2, NumberStyle(decimals=True, fractions=frozenset({Rational(1, 2)})))
'l1/2 + 0.4318'
>>> cell_text(Rational(1, 4) * l1, NumberStyle(decimals=False))
'l1/4'
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

import sympy
from sympy.printing.precedence import PRECEDENCE
from sympy.printing.str import StrPrinter


def decimal_text(number: sympy.Expr) -> str | None:
    """The exact decimal of a rational whose denominator divides a power of ten (``-0.00876554``); None for any
    other number (1/3, π, an integer stays an integer: ``decimal_text(2)`` is None).

    >>> decimal_text(sympy.Rational(2159, 5000)), decimal_text(sympy.Rational(-1, 3))
    ('0.4318', None)
    """
    if not isinstance(number, sympy.Rational) or number.q == 1:
        return None
    q, twos, fives = number.q, 0, 0
    while q % 2 == 0:
        q, twos = q // 2, twos + 1
    while q % 5 == 0:
        q, fives = q // 5, fives + 1
    if q != 1:
        return None
    places = max(twos, fives)
    digits = str(abs(number.p) * 10**places // number.q).rjust(places + 1, "0")
    return ("-" if number.p < 0 else "") + digits[:-places] + "." + digits[-places:]


@dataclass(frozen=True)
class NumberStyle:
    """How a robot's numbers print (module docstring): as decimals or not, and the magnitudes typed as fractions."""

    decimals: bool = True
    fractions: frozenset[sympy.Rational] = field(default_factory=frozenset)

    def decimal(self, number: sympy.Expr) -> str | None:
        """``number`` as a decimal if it prints as one in this style, else None.

        >>> NumberStyle(decimals=True, fractions=frozenset({sympy.Rational(1, 2)})).decimal(sympy.Rational(-1, 2)) is None
        True
        """
        if not self.decimals or (isinstance(number, sympy.Rational) and abs(number) in self.fractions):
            return None
        return decimal_text(number)


AS_DECIMALS = NumberStyle()  # results printed without a robot (and the default of the printers)


def typed_style(cells: Iterable[tuple[bool, bool, sympy.Expr]]) -> NumberStyle:
    """The style of a robot from its cells as (a decimal typed, a division by a whole number typed, value).

    >>> from app.model.expressions import parse_expression, typed_forms
    >>> style = typed_style([(*typed_forms(t), parse_expression(t)) for t in ("0.4318", "3*l1/4", "q2 - pi/2")])
    >>> style.decimals, sorted(style.fractions)
    (True, [3/4])
    """
    decimals, fractions = False, set()
    for decimal_typed, divided, value in cells:
        decimals = decimals or decimal_typed
        if divided and not decimal_typed:
            for term in sympy.Add.make_args(value):
                coefficient = term.as_coeff_Mul()[0]
                if coefficient.is_Rational and not coefficient.is_Integer and not term.has(sympy.pi):
                    fractions.add(abs(coefficient))
    return NumberStyle(decimals, frozenset(fractions))


def decimal_coefficient(expr: sympy.Expr, style: NumberStyle) -> tuple[str, list[sympy.Expr]] | None:
    """(the decimal, the other factors) of a product whose coefficient prints as a decimal in ``style``; None for
    any other product, and for a multiple of π, which keeps its fraction (π/2)."""
    coefficient, factors = expr.as_coeff_mul()
    text = style.decimal(coefficient)
    if text is None or any(f.as_base_exp()[0] is sympy.pi for f in factors):
        return None
    return text, list(factors)


class DecimalTextPrinter(StrPrinter):
    """sympy's text with the numbers of a :class:`NumberStyle`: ``0.4318*cos(q2)``, ``-0.5*l1/m``, ``pi/2``."""

    def __init__(self, settings: dict | None = None, style: NumberStyle = AS_DECIMALS):
        super().__init__(settings)
        self.style = style

    def _print_Rational(self, expr: sympy.Rational) -> str:
        return self.style.decimal(expr) or super()._print_Rational(expr)

    def _print_Mul(self, expr: sympy.Expr) -> str:
        decimal = decimal_coefficient(expr, self.style)
        if decimal is None:
            return super()._print_Mul(expr)
        number, factors = decimal
        rest = sympy.Mul._from_args(factors) if len(factors) > 1 else factors[0]
        text = self.parenthesize(rest, PRECEDENCE["Mul"], strict=True)
        return number + text[1:] if text.startswith("1/") else f"{number}*{text}"


def cell_text(expr: sympy.Expr, style: NumberStyle) -> str:
    """A spec cell's text in the robot's style (it parses back to the same value and the same style)."""
    return DecimalTextPrinter(style=style).doprint(expr)
