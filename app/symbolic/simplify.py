"""Simplification into the textbook's form, fast.

Two tools, chosen because sympy's own ``trigsimp``/``simplify`` are orders of magnitude slower on
manipulator entries and not canonical:

* :func:`textbook_form`: expand, write every cos/sin of a single angle as a
  polynomial symbol c_k, s_k, reduce modulo s_k² + c_k² = 1 (a canonical form:
  equal expressions give equal polynomials), map back and combine products into
  sums of angles with ``TR10i`` (``c1*c2 - s1*s2`` → ``c12``).
* :func:`factor_trig`: the same reduction followed by ``factor``; used for det J.

>>> from sympy import cos, sin, symbols
>>> q1, q2, l = symbols("q1 q2 l", real=True)
>>> textbook_form(l*cos(q1)*cos(q2) - l*sin(q1)*sin(q2) + sin(q1)**2 + cos(q1)**2)
l*cos(q1 + q2) + 1
"""

from __future__ import annotations

import ctypes
import itertools
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import sympy
import sympy.core.random
from sympy.polys.rings import ring
from sympy.simplify.fu import TR10i

_MAX_TR10I_ROUNDS = 6
_MAX_SUM_OF_ANGLES_TERMS = 24  # a factor with more terms stays in cos/sin of single angles


@dataclass
class _TrigPolynomial:
    """An expression as a polynomial in c_k, s_k and the other atoms, reduced modulo c² + s² = 1."""

    ring: object
    polys: list
    cosines: dict  # angle symbol -> c symbol
    sines: dict  # angle symbol -> s symbol
    back: dict  # c/s symbol -> cos/sin expression
    algebraic: dict = field(default_factory=dict)  # stand-in g of sqrt(r) -> r (g² = r, e.g. √3 from a twist of π/3)


def _trig_atoms(expr: sympy.Expr) -> set[sympy.Symbol]:
    angles = set()
    for function in expr.atoms(sympy.cos, sympy.sin):
        angles |= function.args[0].free_symbols
    return angles


def _expand_angles(expr: sympy.Expr) -> sympy.Expr:
    """Expand cos/sin of sums and integer multiples into cos/sin of single symbols."""
    replacements = {}
    for function in expr.atoms(sympy.cos, sympy.sin):
        if not function.args[0].is_Symbol:
            replacements[function] = sympy.expand_trig(function)
    if replacements:
        expr = expr.xreplace(replacements)
    return sympy.expand(expr)


def _to_trig_polynomials(exprs: list[sympy.Expr], reduce: bool = True) -> _TrigPolynomial | None:
    """Write every expression as a polynomial of one common ring (None if one is not a trig polynomial)."""
    expanded = [_expand_angles(sympy.sympify(e)) for e in exprs]
    angles = sorted(set().union(*(_trig_atoms(e) for e in expanded)), key=lambda s: s.name)
    cosines = {a: sympy.Symbol(f"_c_{a.name}", real=True) for a in angles}
    sines = {a: sympy.Symbol(f"_s_{a.name}", real=True) for a in angles}
    substitution = {}
    for a in angles:
        substitution[sympy.cos(a)] = cosines[a]
        substitution[sympy.sin(a)] = sines[a]
    polynomial_exprs = [e.xreplace(substitution) for e in expanded]
    try:
        # anything else (cos of a constant offset, 1/k, sqrt(l)) becomes an opaque generator
        parsed, options = sympy.parallel_poly_from_expr(polynomial_exprs, domain=sympy.QQ)
    except (sympy.polys.polyerrors.PolynomialError, sympy.polys.polyerrors.GeneratorsNeeded):
        parsed, options = None, None
    trig_symbols = list(cosines.values()) + list(sines.values())
    opaque: dict[sympy.Symbol, sympy.Expr] = {}
    algebraic: dict[sympy.Symbol, sympy.Rational] = {}
    stand_ins = {}
    for generator in (options.gens if options is not None else []):
        if generator in trig_symbols or generator.is_Symbol:
            stand_ins[generator] = generator
        elif isinstance(generator, (sympy.cos, sympy.sin)) and not generator.free_symbols:
            # cos/sin of a constant offset (θ = q1 + 0.3): a pair of its own, reduced by Pythagoras too
            constant = generator.args[0]
            if constant not in cosines:
                cosines[constant] = sympy.Symbol(f"_c_k{len(cosines)}", real=True)
                sines[constant] = sympy.Symbol(f"_s_k{len(sines)}", real=True)
                trig_symbols += [cosines[constant], sines[constant]]
            stand_ins[generator] = (cosines if isinstance(generator, sympy.cos) else sines)[constant]
        else:
            stand_ins[generator] = sympy.Symbol(f"_g{len(opaque)}", real=True)
            opaque[stand_ins[generator]] = generator
            if generator.is_Pow and generator.exp == sympy.S.Half and generator.base.is_Rational:
                algebraic[stand_ins[generator]] = generator.base  # √3/2 of cos(π/6): reduced by g² = 3
    if any(e.free_symbols & (set(angles) | set(trig_symbols)) for e in opaque.values()):
        return None  # a joint angle inside an opaque generator (atan2(s1, c1)): not a trig polynomial
    others = sorted((g for g in stand_ins.values() if g not in trig_symbols), key=lambda s: s.name)
    generators = trig_symbols + others or [sympy.Symbol("_unused")]
    R, *_ = ring(generators, sympy.QQ)
    position = {g: i for i, g in enumerate(generators)}
    polys = []
    for index, expr in enumerate(polynomial_exprs):
        if parsed is None:
            polys.append(R(sympy.Rational(expr)) if expr.is_Rational else None)
            if polys[-1] is None:
                return None
            continue
        terms = {}
        for monomial, coefficient in parsed[index].terms():
            exponents = [0] * len(generators)
            for generator, power in zip(options.gens, monomial):
                if power:
                    exponents[position[stand_ins[generator]]] = power
            terms[tuple(exponents)] = R.domain.convert(coefficient)
        polys.append(R(terms))
    back = {cosines[a]: sympy.cos(a) for a in cosines} | {sines[a]: sympy.sin(a) for a in sines} | opaque
    trig = _TrigPolynomial(ring=R, polys=polys, cosines=cosines, sines=sines, back=back, algebraic=algebraic)
    if reduce:
        trig.polys = [_reduce_pythagoras(trig, p, reduce_sines=True) for p in polys]
    return trig


def _reduce_pythagoras(trig: _TrigPolynomial, poly: object, reduce_sines: bool, angles=None) -> object:
    """Normal form modulo s² + c² = 1: every s^e (or c^e) with e ≥ 2 becomes s^(e mod 2)(1 − c²)^(e div 2);
    ``angles`` limits this to some angles (default: all).  Every algebraic number g = √r becomes
    g^(e mod 2) r^(e div 2)."""
    R = trig.ring
    gens = R.gens
    index = {g: i for i, g in enumerate(R.symbols)}
    pairs = []
    for angle in trig.cosines if angles is None else angles:
        c, s = index[trig.cosines[angle]], index[trig.sines[angle]]
        pairs.append((s, c) if reduce_sines else (c, s))
    roots = [(index[g], R.domain.convert(r)) for g, r in trig.algebraic.items()]
    if not pairs and not roots:
        return poly
    result = R.zero
    powers: dict[tuple[int, int], object] = {}
    for monomial, coefficient in poly.terms():
        exponents = list(monomial)
        factor = R.one
        for root, square in roots:
            e = exponents[root]
            if e >= 2:
                exponents[root] = e % 2
                coefficient = coefficient * square ** (e // 2)
        for reduced, other in pairs:
            e = exponents[reduced]
            if e >= 2:
                exponents[reduced] = e % 2
                key = (other, e // 2)
                if key not in powers:
                    powers[key] = (R.one - gens[other] ** 2) ** (e // 2)
                factor *= powers[key]
        term = R({tuple(exponents): coefficient})
        result += term * factor if factor != R.one else term
    return result


def _to_expr(trig: _TrigPolynomial, poly: object) -> sympy.Expr:
    return poly.as_expr().xreplace(trig.back)


_TR10I_TERMS = 8  # above this many terms TR10i's pairwise search is slow (89 terms: 56 s): hashing alone


def sum_of_angles(expr: sympy.Expr) -> sympy.Expr:
    """Combine products of cos/sin into cos/sin of sums (c1c2 − s1s2 → c12) until nothing changes.

    A sum's pairs are found by hashing: each term k·r·cos x·cos y finds its partner ±k·r·sin x·sin y (and
    k·r·sin x·cos y its partner ±k·r·cos x·sin y) by a dictionary look-up, not by trying every pair of terms
    as sympy's ``TR10i`` does, so long sums (a six-axis D(q), a 7-axis arm's T0^7) combine in linear time;
    repeated until nothing changes.  ``TR10i`` then finishes a short result (√3/2-coefficients of π/3 twists
    and other rarer patterns).  A single term goes to ``TR10i`` alone (hashing would expand its products).
    Every built-in arm's kinematics answer is identical to TR10i's alone, at a quarter to half of its time
    for twists of π/3 (the Kinova Jaco: 7.2 s → 3.4 s).

    >>> from sympy import cos, sin, symbols
    >>> q1, q2, q3, q4, a = symbols("q1 q2 q3 q4 a", real=True)
    >>> sum_of_angles(cos(q1)*cos(q2) - sin(q1)*sin(q2))
    cos(q1 + q2)
    >>> sum_of_angles(a*cos(q2)*cos(q3)*cos(q4) - a*sin(q2)*sin(q3)*cos(q4) - a*sin(q2 + q3)*sin(q4))
    a*cos(q2 + q3 + q4)
    """
    if len(sympy.Add.make_args(expr)) > 1:
        for _ in range(4 * _MAX_TR10I_ROUNDS):
            combined = _combine_pairs(expr)
            if combined == expr:
                break
            expr = combined
        if len(sympy.Add.make_args(expr)) > _TR10I_TERMS:
            return expr
    return _tr10i_rounds(expr)


def _tr10i_rounds(expr: sympy.Expr) -> sympy.Expr:
    """sympy's TR10i (sum-of-angles by trying every pair of terms) until nothing changes."""
    for _ in range(_MAX_TR10I_ROUNDS):
        combined = TR10i(expr)
        if combined == expr:
            break
        expr = combined
    return expr


def _split_term(term: sympy.Expr) -> tuple[sympy.Expr, tuple, tuple]:
    """(numeric coefficient, other factors, sorted trig factors with multiplicity as (name, argument))."""
    coefficient, rest = term.as_coeff_Mul()
    others, trig = [], []
    for factor in sympy.Mul.make_args(rest):
        base, exponent = factor.as_base_exp()
        if isinstance(base, (sympy.cos, sympy.sin)) and exponent.is_Integer and exponent > 0:
            trig += [(type(base).__name__, base.args[0])] * int(exponent)
        else:
            others.append(factor)
    return coefficient, tuple(sorted(others, key=sympy.default_sort_key)), tuple(sorted(trig, key=sympy.default_sort_key))


def _combine_pairs(expr: sympy.Expr) -> sympy.Expr:
    """One pass of cos x cos y ∓ sin x sin y = cos(x ± y), sin x cos y ± cos x sin y = sin(x ± y)."""
    terms = [_split_term(t) for t in sympy.Add.make_args(sympy.expand(expr, deep=False, trig=False))]
    where: dict[tuple, list[int]] = {}
    for index, (_, others, trig) in enumerate(terms):
        where.setdefault((others, trig), []).append(index)
    used = [False] * len(terms)
    result = []
    for i, (k, others, trig) in enumerate(terms):
        if used[i]:
            continue
        done = False
        for p in range(len(trig)):
            for r in range(len(trig)):
                if p == r or done:
                    continue
                (f, x), (g, y) = trig[p], trig[r]
                if f == "sin" and g == "sin" or (f == "cos" and g == "cos" and p > r) or (f, g) == ("cos", "sin"):
                    continue  # each pair once: cos·cos (p < r) or sin x·cos y
                rest = [t for m, t in enumerate(trig) if m not in (p, r)]
                partner_trig = (("sin", x), ("sin", y)) if f == "cos" else (("cos", x), ("sin", y))
                key = (others, tuple(sorted(rest + list(partner_trig), key=sympy.default_sort_key)))
                for j in where.get(key, ()):
                    if used[j] or j == i or terms[j][0] not in (k, -k):
                        continue
                    same = terms[j][0] == k
                    if f == "cos":  # k cos x cos y + k' sin x sin y
                        combined = sympy.cos(x - y) if same else sympy.cos(x + y)
                    else:  # k sin x cos y + k' cos x sin y
                        combined = sympy.sin(x + y) if same else sympy.sin(x - y)
                    used[i] = used[j] = True
                    result.append(k * sympy.Mul(*others) * sympy.Mul(*(getattr(sympy, n)(a) for n, a in rest)) * combined)
                    done = True
                    break
    for (k, others, trig), paired in zip(terms, used):
        if not paired:  # after the search: a partner may come before its term
            result.append(k * sympy.Mul(*others) * sympy.Mul(*(getattr(sympy, n)(a) for n, a in trig)))
    return sympy.Add(*result)


def _angle_sum(x: tuple, y: tuple, sign: int) -> tuple[tuple, int]:
    """x + sign·y as a sorted integer vector with a positive first entry, and the sign taken out."""
    total = dict(x)
    for t, k in y:
        total[t] = total.get(t, 0) + sign * k
    vector = tuple(sorted((t, k) for t, k in total.items() if k))
    if vector and vector[0][1] < 0:
        return tuple((t, -k) for t, k in vector), -1
    return vector, 1


def _combine_vector_pairs(terms: list[tuple]) -> list[tuple] | None:
    """One pass of :func:`_combine_pairs` on (coefficient, other exponents, sorted (cos|sin, angle vector))
    terms; None when nothing combines."""
    where: dict[tuple, list[int]] = {}
    for position, (_, others, factors) in enumerate(terms):
        where.setdefault((others, factors), []).append(position)
    used = [False] * len(terms)
    result = []
    for i, (k, others, factors) in enumerate(terms):
        if used[i]:
            continue
        done = False
        for p in range(len(factors)):
            for r in range(len(factors)):
                if p == r or done:
                    continue
                (f, x), (g, y) = factors[p], factors[r]
                if f == "sin" and g == "sin" or (f == "cos" and g == "cos" and p > r) or (f, g) == ("cos", "sin"):
                    continue
                rest = [t for m, t in enumerate(factors) if m not in (p, r)]
                partner = [("sin", x), ("sin", y)] if f == "cos" else [("cos", x), ("sin", y)]
                for j in where.get((others, tuple(sorted(rest + partner))), ()):
                    if used[j] or j == i or terms[j][0] not in (k, -k):
                        continue
                    same = terms[j][0] == k
                    if f == "cos":  # k cos x cos y + k' sin x sin y = k cos(x ∓ y)
                        vector, _ = _angle_sum(x, y, -1 if same else 1)
                        new, coefficient = ("cos", vector), k
                    else:  # k sin x cos y + k' cos x sin y = k sin(x ± y)
                        vector, sign = _angle_sum(x, y, 1 if same else -1)
                        new, coefficient = ("sin", vector), k * sign
                    used[i] = used[j] = True
                    if not vector:  # cos 0 = 1, sin 0 = 0
                        if new[0] == "cos":
                            result.append((coefficient, others, tuple(sorted(rest))))
                    else:
                        result.append((coefficient, others, tuple(sorted(rest + [new]))))
                    done = True
                    break
    if not any(used):
        return None
    result += [term for term, paired in zip(terms, used) if not paired]
    merged: dict[tuple, object] = {}
    for coefficient, others, factors in result:  # a combined term may equal another one
        merged[(others, factors)] = merged.get((others, factors), 0) + coefficient
    return [(c, o, f) for (o, f), c in merged.items() if c != 0]


class TrigRing:
    """Several trig expressions as polynomials of one ring, for fast exact arithmetic (D(q) = Σ JᵀMJ).

    >>> from sympy import cos, sin, Symbol
    >>> q = Symbol("q", real=True)
    >>> ring_ = TrigRing([cos(q), sin(q)])
    >>> c, s = ring_.polys
    >>> ring_.to_expr(c * c + s * s)
    1
    """

    def __init__(self, exprs: list[sympy.Expr]):
        trig = _to_trig_polynomials(exprs, reduce=False)
        if trig is None:
            raise ValueError("not a polynomial in cos/sin of the angles and the parameters")
        self._trig = trig
        self.polys = trig.polys

    def diff(self, poly: object, variable: sympy.Symbol) -> object:
        """∂poly/∂variable in the ring: d c/dq = −s, d s/dq = c, other generators as usual."""
        R = self._trig.ring
        index = {g: i for i, g in enumerate(R.symbols)}
        result = R.zero
        if variable in self._trig.cosines:
            c, s = R.gens[index[self._trig.cosines[variable]]], R.gens[index[self._trig.sines[variable]]]
            result += poly.diff(c) * (-s) + poly.diff(s) * c
        if variable in index:
            result += poly.diff(R.gens[index[variable]])
        return result

    def to_expr(self, poly: object) -> sympy.Expr:
        """Reduce modulo s² + c² = 1 and write in the book's sum-of-angles form."""
        return sum_of_angles(self.reduced_expr(poly))

    def textbook_expr(self, poly: object) -> sympy.Expr:
        """The same as :meth:`to_expr`, fast for long polynomials: the sum-of-angles pairs of
        :func:`sum_of_angles` are found on the reduced polynomial's own terms (angles as integer
        vectors over the ring's angles), and the expression is built once at the end."""
        trig = self._trig
        R = trig.ring
        reduced = _reduce_pythagoras(trig, poly, reduce_sines=True)
        angles = list(trig.cosines)
        index = {g: i for i, g in enumerate(R.symbols)}
        trig_positions = {index[trig.cosines[a]]: ("cos", t) for t, a in enumerate(angles)}
        trig_positions |= {index[trig.sines[a]]: ("sin", t) for t, a in enumerate(angles)}
        terms = []
        for monomial, coefficient in reduced.terms():
            factors, others = [], []
            for position, exponent in enumerate(monomial):
                if position in trig_positions:
                    name, t = trig_positions[position]
                    factors += [(name, ((t, 1),))] * exponent
                else:
                    others.append(exponent)
            terms.append((coefficient, tuple(others), tuple(sorted(factors))))
        for _ in range(4 * _MAX_TR10I_ROUNDS):
            combined = _combine_vector_pairs(terms)
            if combined is None:
                break
            terms = combined
        symbols = [g.xreplace(trig.back) for i, g in enumerate(R.symbols) if i not in trig_positions]
        result = []
        for coefficient, others, factors in terms:
            value = sympy.Rational(R.domain.to_sympy(coefficient))
            value *= sympy.Mul(*(g**e for g, e in zip(symbols, others) if e))
            for name, vector in factors:
                argument = sympy.Add(*(k * angles[t] for t, k in vector))
                value *= sympy.cos(argument) if name == "cos" else sympy.sin(argument)
            result.append(value)
        expr = sympy.Add(*result)
        return _tr10i_rounds(expr) if len(result) <= _TR10I_TERMS else expr  # its pairs are combined already

    def reduced_expr(self, poly: object) -> sympy.Expr:
        """The expression of ``poly`` reduced modulo s² + c² = 1 (cos/sin of single angles, s of degree ≤ 1)."""
        return _to_expr(self._trig, _reduce_pythagoras(self._trig, poly, reduce_sines=True))


def canonical_polynomial(expr: sympy.Expr) -> sympy.Expr | None:
    """The reduced polynomial form (in cos/sin of single angles), or None if expr is not a trig polynomial.

    Two expressions are equal (as functions) exactly when their canonical
    polynomials are equal, so ``canonical_polynomial(a - b) == 0`` is a proof.

    >>> from sympy import cos, sin, Symbol
    >>> q = Symbol("q", real=True)
    >>> canonical_polynomial(cos(2*q) - 1 + 2*sin(q)**2)
    0
    """
    trig = _to_trig_polynomials([expr])
    return None if trig is None else _to_expr(trig, trig.polys[0])


def textbook_form(expr: sympy.Expr, collect_on: list[sympy.Symbol] | None = None) -> sympy.Expr:
    """Simplify into the book's form: sums of angles, Pythagoras applied, like terms collected.

    ``collect_on`` (e.g. the link masses) groups terms as the book does:
    ``m2*(l1**2 + ...)``.
    """
    expr = sympy.sympify(expr)
    if expr.is_number:
        return expr
    trig = _to_trig_polynomials([expr])
    if trig is None:  # rare (θ = sqrt(q1)); the worker's time limit bounds trigsimp
        return sum_of_angles(sympy.trigsimp(sympy.expand(expr)))
    result = sum_of_angles(_to_expr(trig, trig.polys[0]))
    if collect_on:
        present = [s for s in collect_on if s in result.free_symbols]
        if present:
            result = sympy.collect(result, present)
    return result


def trig_determinant(matrix: sympy.MatrixBase, keep_products: bool = False) -> sympy.Expr:
    """det of a matrix of trig polynomials, computed over ZZ[c, s, parameters] and reduced modulo
    s² + c² = 1 (Bareiss in the polynomial ring: no expression swell, no trigsimp).
    ``keep_products`` skips the reduction, which keeps the polynomial factorable
    (a reduced product need not factor in the polynomial ring).

    >>> from sympy import Matrix, cos, sin, Symbol
    >>> q = Symbol("q", real=True)
    >>> trig_determinant(Matrix([[cos(q), -sin(q)], [sin(q), cos(q)]]))
    1
    """
    from sympy.polys.matrices import DomainMatrix

    trig = _to_trig_polynomials(list(matrix))
    if trig is None:
        return sympy.expand(matrix.det(method="berkowitz"))
    domain = trig.ring.to_domain()
    rows = [[trig.polys[i * matrix.cols + j] for j in range(matrix.cols)] for i in range(matrix.rows)]
    det = DomainMatrix(rows, matrix.shape, domain).det()
    return _to_expr(trig, det if keep_products else _reduce_pythagoras(trig, det, reduce_sines=True))


def factor_trig(expr: sympy.Expr) -> sympy.Expr:
    """Factor a trig polynomial (det J): reduce modulo s² + c² = 1 both ways, keep the smaller factorisation,
    then write each factor in sum-of-angles form.

    >>> from sympy import cos, sin, symbols
    >>> q2, q3, a2, a3 = symbols("q2 q3 a2 a3", real=True)
    >>> factor_trig(a2*a3*sin(q3)*(a2*cos(q2) + a3*cos(q2)*cos(q3) - a3*sin(q2)*sin(q3)))
    a2*a3*(a2*cos(q2) + a3*cos(q2 + q3))*sin(q3)
    """
    coefficient, factors = factor_list_trig(expr)
    result = coefficient
    for factor, exponent in factors:
        result *= factor**exponent
    return result


def factor_list_trig(expr: sympy.Expr) -> tuple[sympy.Expr, list[tuple[sympy.Expr, int]]]:
    """(constant, [(factor, multiplicity)]) of a trig polynomial, each factor in sum-of-angles form.

    Factor the unreduced polynomial first (a product stays a product there), then
    reduce each factor modulo s² + c² = 1 and factor what remains of it again.
    """
    trig = _to_trig_polynomials([expr], reduce=False)
    if trig is None:  # not a trig polynomial (e.g. θ = sqrt(q1)): factor what sympy can see
        factored = sympy.factor(expr)
        coefficient, rest = factored.as_coeff_Mul()
        items = [factor.as_base_exp() for factor in sympy.Mul.make_args(rest) if factor != 1]
        return coefficient, [(base, exponent) for base, exponent in items if exponent > 0]  # denominators never vanish
    return _factor_polynomial(trig, trig.polys[0])


def _factor_polynomial(trig: _TrigPolynomial, poly: object, deadline: float | None = None) -> tuple[sympy.Expr, list[tuple[sympy.Expr, int]]]:
    coefficient, raw_factors = restarted_factor_list(poly, deadline)
    coefficient = sympy.Rational(trig.ring.domain.to_sympy(coefficient))
    result: dict[sympy.Expr, int] = {}
    for raw, exponent in raw_factors:
        reduced = min(
            (_reduce_pythagoras(trig, raw, reduce_sines) for reduce_sines in (True, False)),
            key=lambda p: len(p.terms()),
        )
        inner_coefficient, inner = restarted_factor_list(reduced, deadline) if reduced != raw else (trig.ring.domain.one, [(raw, 1)])
        coefficient *= sympy.Rational(trig.ring.domain.to_sympy(inner_coefficient)) ** exponent
        for factor, inner_exponent in inner:
            # TR10i's search grows fast with the terms: a long factor stays in cos/sin of single angles
            value = _to_expr(trig, factor)
            value = textbook_form(value) if len(factor.terms()) <= _MAX_SUM_OF_ANGLES_TERMS else value
            if value.is_number:
                coefficient *= value ** (exponent * inner_exponent)
                continue
            # normalise the sign so that s3 and -s3 are one factor
            if value.could_extract_minus_sign():
                value = -value
                coefficient *= (-1) ** (exponent * inner_exponent)
            result[value] = result.get(value, 0) + exponent * inner_exponent
    return coefficient, list(result.items())


class OutOfTime(Exception):
    """The deadline (a ``time.monotonic()`` value) passed before the computation finished."""


def check_deadline(deadline: float | None) -> None:
    if deadline is not None and time.monotonic() > deadline:
        raise OutOfTime


class Overran(BaseException):
    """Raised inside an :func:`interrupt_after` block that ran past its time.  A BaseException, so that an
    ``except Exception`` inside the block does not swallow it; each block raises its own subclass, so that a handler
    can tell its own block's from an enclosing block's."""


REFIRE = 0.1  # seconds: an interrupt the block has not acted on (swallowed) is raised again this often


def interrupt_after(seconds: float) -> _Interrupt:
    """A context manager raising its own subclass of :class:`Overran` in this thread while the block is still
    running after ``seconds`` (and every :data:`REFIRE` s after that); ``with`` gives that subclass.

    For a computation that cannot check a deadline itself (sympy's factorisation): a timer thread raises the
    exception asynchronously in this one (``PyThreadState_SetAsyncExc``), which Python delivers between two
    bytecodes.  The timer fires only while the block runs (under a lock), and the exit clears one not yet delivered,
    so it does not come out after the ``with`` statement (it can come out of the statement's own exit, at the
    instant the block ends).  Without a timer thread (a worker at its memory limit) the block runs uninterrupted.

    >>> try:
    ...     with interrupt_after(0.01):
    ...         while True:
    ...             pass
    ... except Overran:
    ...     print("stopped")
    stopped
    """
    return _Interrupt(seconds)


class _Interrupt:
    def __init__(self, seconds: float):
        self.seconds = seconds
        self.overran = type("Overran", (Overran,), {})  # this block's own
        self._lock = threading.Lock()
        self._thread: ctypes.c_ulong | None = None  # the thread of the block, at __enter__
        self._inside = self._fired = False
        self._timer: threading.Timer | None = None

    def __enter__(self) -> type[Overran]:
        self._thread = ctypes.c_ulong(threading.get_ident())
        self._inside = True
        self._start_timer(self.seconds)
        return self.overran

    def _start_timer(self, seconds: float) -> None:
        timer = threading.Timer(max(seconds, 0.0), self._fire)
        timer.daemon = True
        try:
            timer.start()
        except RuntimeError:  # no thread to be had: the block runs on uninterrupted
            return
        self._timer = timer

    def _fire(self) -> None:
        with self._lock:
            if not self._inside:
                return
            self._fired = True
            ctypes.pythonapi.PyThreadState_SetAsyncExc(self._thread, ctypes.py_object(self.overran))
            self._start_timer(REFIRE)

    def __exit__(self, *error: Any) -> bool:
        with self._lock:
            self._inside = False
            if self._fired:
                ctypes.pythonapi.PyThreadState_SetAsyncExc(self._thread, None)  # one set but not yet delivered: dropped
            timer = self._timer
        if timer is not None:
            timer.cancel()
        return False


FACTOR_SEED = 20456
FACTOR_SECONDS_PER_TERM = 0.002  # what factoring usually takes per term (the singularity analysis's estimate too)
FIRST_ATTEMPT = 20  # an attempt may take this many times the usual time before it is restarted (at least a second)


def restarted_factor_list(poly: object, deadline: float | None = None) -> tuple[object, list]:
    """``poly.factor_list()``, restarted with fresh random choices when an attempt runs far past the usual time.

    Wang's multivariate factorisation (sympy's ``dmp_zz_wang``) picks its evaluation points at random, and
    for a few percent of the picks it takes a hundred times longer than for the rest (sympy issue #20456;
    measured here on a 5R table's 128-term minor: 0.17–0.4 s for 38 of 40 seeds, over 20 s for seeds 12 and 28).
    So the first attempt gets :data:`FIRST_ATTEMPT` × the usual time for the polynomial's size, each later one
    twice the last, each with the next seed of sympy's generator (restored afterwards): the same polynomial
    always costs the same, and a bad pick costs one bounded attempt.  :class:`OutOfTime` at ``deadline``.

    >>> from sympy.polys.rings import ring
    >>> from sympy import ZZ
    >>> R, x, y = ring("x, y", ZZ)
    >>> restarted_factor_list(x**2*y - y)
    (1, [(y, 1), (x - 1, 1), (x + 1, 1)])
    """
    budget = max(1.0, FIRST_ATTEMPT * FACTOR_SECONDS_PER_TERM * len(poly.terms()))
    generator = sympy.core.random.rng
    state = generator.getstate()
    try:
        for attempt in itertools.count():
            generator.seed(FACTOR_SEED + attempt)
            seconds = budget if deadline is None else min(budget, deadline - time.monotonic())
            if seconds <= 0:
                raise OutOfTime
            interrupt = interrupt_after(seconds)
            try:
                with interrupt:
                    return poly.factor_list()
            except Overran as error:
                if not isinstance(error, interrupt.overran):
                    raise  # an enclosing block's time is up, not this attempt's
                budget *= 2
    finally:
        generator.setstate(state)


class TrigMatrix:
    """A matrix of trig polynomials in one ring: exact minors by Laplace expansion with every
    sub-minor computed once (no division, zeros skipped; all the m × m minors of an m × n
    matrix share their sub-minors), and their factors.

    The cos/sin of the ``variables`` stay unreduced while multiplying (a product
    stays visibly a product, so ``factor`` finds s5 in s5·(…)); constant angles
    and algebraic numbers (√3 of a twist of π/3) are reduced at every step.

    >>> from sympy import Matrix, cos, sin, Symbol, sqrt
    >>> q = Symbol("q", real=True)
    >>> M = TrigMatrix(Matrix([[sin(q)*cos(q), -sqrt(3)*sin(q)/2], [sqrt(3)*sin(q), 2*cos(q)]]), [q])
    >>> M.to_expr(M.minor((0, 1), (0, 1)), reduce=False)
    3*sin(q)**2/2 + 2*sin(q)*cos(q)**2
    >>> M.factor(M.minor((0, 1), (0, 1)))
    (1/2, [(sin(q), 1), (3*sin(q) + 4*cos(q)**2, 1)])
    """

    def __init__(self, matrix: sympy.MatrixBase, variables: list[sympy.Symbol]):
        trig = _to_trig_polynomials(list(matrix), reduce=False)
        if trig is None:
            raise ValueError("not a polynomial in cos/sin of the angles and the parameters")
        self._trig = trig
        self._constant_angles = [a for a in trig.cosines if a not in set(variables)]
        self.shape = matrix.shape
        self.entries = [[self._reduce(trig.polys[i * matrix.cols + j]) for j in range(matrix.cols)] for i in range(matrix.rows)]
        self._memo: dict[tuple, object] = {}

    def _reduce(self, poly: object) -> object:
        return _reduce_pythagoras(self._trig, poly, reduce_sines=True, angles=self._constant_angles)

    def minor(self, rows: tuple[int, ...], columns: tuple[int, ...], deadline: float | None = None) -> object:
        """det of the submatrix (rows × columns), expanded along its last row; raises OutOfTime."""
        key = (rows, columns)
        if key in self._memo:
            return self._memo[key]
        if len(rows) == 1:
            return self.entries[rows[0]][columns[0]]
        check_deadline(deadline)
        row = self.entries[rows[-1]]
        result = self._trig.ring.zero
        for position, column in enumerate(columns):
            if not row[column]:
                continue
            sub = self.minor(rows[:-1], columns[:position] + columns[position + 1:], deadline)
            if sub:
                term = row[column] * sub
                result = result - term if (len(rows) - 1 + position) % 2 else result + term
        result = self._reduce(result)
        self._memo[key] = result
        return result

    def terms(self, poly: object) -> int:
        return len(poly.terms())

    def factor(self, poly: object, deadline: float | None = None) -> tuple[sympy.Expr, list[tuple[sympy.Expr, int]]]:
        """(constant, [(factor, multiplicity)]) with each factor reduced and in sum-of-angles form
        (:class:`OutOfTime` at ``deadline``)."""
        return _factor_polynomial(self._trig, poly, deadline)

    def to_expr(self, poly: object, reduce: bool = True) -> sympy.Expr:
        """The polynomial as an expression (reduced modulo s² + c² = 1 unless ``reduce`` is False)."""
        return _to_expr(self._trig, _reduce_pythagoras(self._trig, poly, reduce_sines=True) if reduce else poly)
