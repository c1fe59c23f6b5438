"""Fast numeric dynamics generated from a /api/dynamics answer: q, q̇ ↦ D(q), C(q, q̇) q̇, φ(q).

What a simulation needs at every Runge–Kutta stage, compiled once per robot.
The answer's entries (D, C and φ, docs/contract.md) are dhlab's own simplified
results printed in the expression language; they are read back with the
whitelisting parser (:func:`app.model.expressions.parse_expression`), the
robot's parameter values are substituted, rational coefficients become floats,
and ``lambdify`` with common-subexpression elimination (``math`` module, as in
:mod:`app.symbolic.fast_functions`) turns them into one flat function of (q, q̇).

Why from the answer and not :func:`app.symbolic.fast_functions.dynamics_function`:
that one derives and simplifies D and the Christoffel symbols again (PUMA 560:
36–61 s on the loaded 2-core development machine), while the answer is cached
(in memory and SQLite, warmed for the built-in robots at start-up), so
compiling it is only reading back, CSE and ``lambdify`` (PUMA 560: 2.2 s, the
same 8,570-character generated source, 45 µs a call).  The direct algorithms
of :mod:`app.numeric` stay the reference; the tests compare the two.

>>> from app.model import load_robot
>>> from app.symbolic.derivation import derive_dynamics
>>> robot = load_robot("planar-2r")
>>> terms = dynamics_terms_function(robot, derive_dynamics(robot))
>>> D, h, phi = terms([0.0, 0.0], [0.0, 0.0])
>>> D.round(6).tolist(), phi.round(4).tolist()
([[2.36, 0.61], [0.61, 0.21]], [18.639, 3.924])
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import sympy

from app.model.expressions import parse_expression, symbol
from app.model.robot import Robot

READ_BACK_LENGTH = 10_000_000  # dhlab's own results may be long (PUMA C entries: up to a few kB)


class GeneratedTerms:
    """``terms(q, qd) -> (D (n, n), C q̇ (n,), φ (n,))`` as numpy arrays, from one generated flat function.

    ``flat(*q, *qd)`` is the raw function (a list of n² + 2n floats), for callers that want no numpy.
    """

    def __init__(self, flat, n: int):
        self.flat = flat
        self.n = n

    def __call__(self, q: Sequence[float], qd: Sequence[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n, nn = self.n, self.n * self.n
        values = np.array(self.flat(*q, *qd), dtype=float)  # the dtype spares numpy a type scan (3 µs, not 9)
        return values[:nn].reshape(n, n), values[nn:nn + n], values[nn + n:]


def _read(text: str) -> sympy.Expr:
    return parse_expression(text, max_length=READ_BACK_LENGTH)


def dynamics_terms_function(robot: Robot, answer: Mapping[str, Any], parameters: Mapping[str, float] | None = None) -> GeneratedTerms:
    """Compile D, C q̇ and φ of ``answer`` (the /api/dynamics answer of ``robot``) with numeric parameter values.

    ``parameters`` override the robot's values.  Raises ValueError when a
    parameter has no value or the answer does not have the robot's shape.
    """
    n = robot.dof
    q = list(robot.joint_variables)
    qd = [symbol(f"{v.name}_dot") for v in q]
    try:
        D = [[_read(e) for e in row] for row in answer["D"]["entries"]]
        C = [[_read(e) for e in row] for row in answer["C"]["entries"]]
        phi = [_read(p["expr"]) for p in answer["phi"]]
    except (KeyError, TypeError) as error:
        raise ValueError(f"not a dynamics answer: {error}") from None
    if len(D) != n or len(C) != n or len(phi) != n or any(len(row) != n for row in D + C):
        raise ValueError(f"the dynamics answer is not {n}×{n}")
    values = {**robot.parameters, **(parameters or {})}
    substitution = {symbol(name): sympy.Float(value) for name, value in values.items()}
    h = [sympy.Add(*(C[k][j] * qd[j] for j in range(n))) for k in range(n)]
    entries = [e.xreplace(substitution) for e in [d for row in D for d in row] + h + phi]
    entries = [e.xreplace({r: sympy.Float(r) for r in e.atoms(sympy.Rational) if not r.is_Integer}) for e in entries]
    free = set().union(*(e.free_symbols for e in entries)) - set(q) - set(qd)
    if free:
        names = ", ".join(sorted(s.name for s in free))
        raise ValueError(f"no value for the parameter{'s' if len(free) > 1 else ''} {names}")
    taken = {s.name for s in q + qd}
    prefix = "x"
    while any(name.startswith(prefix) for name in taken):
        prefix += "x"

    def cse(exprs):
        return sympy.cse(exprs, symbols=sympy.numbered_symbols(prefix, real=True), list=True)

    flat = sympy.lambdify(q + qd, entries, modules="math", cse=cse)
    return GeneratedTerms(flat, n)
