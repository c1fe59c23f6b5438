"""Fast numeric functions generated from the simplified symbolic results.

The textbook-form T0^i and J of a robot, with its parameter values substituted,
are compiled by ``lambdify`` with common-subexpression elimination into one
flat function of q using the ``math`` module (a few microseconds a call: no
numpy overhead on tiny arrays).  The direct algorithms of :mod:`app.numeric`
stay the reference; tests compare the two.

:func:`common_subexpressions` and :func:`float_coefficients` are shared with the
exported Python and C sources (:mod:`app.export.source_code`): all generated code is
CSE'd the same way.

Safe: the expressions were built by dhlab's own parser from whitelisted nodes,
so the generated source contains only arithmetic, ``math`` functions and the
joint variables.

>>> from app.model import load_robot
>>> fast = kinematics_function(load_robot("planar-2r"))
>>> frames, J = fast([0.0, 0.0])
>>> frames[-1][0][3], J[1][0]
(1.8, 1.8)
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence

import sympy

from app.model.expressions import symbol
from app.model.robot import Robot
from app.symbolic.kinematics import chain_kinematics, geometric_jacobian

Frames = list[list[list[float]]]


def _substitution(robot: Robot, parameters: Mapping[str, float] | None) -> dict:
    values = {**robot.parameters, **(parameters or {})}
    missing = [s.name for s in robot.parameter_symbols() if s.name not in values]
    if missing:
        raise ValueError(f"no value for the parameter{'s' if len(missing) > 1 else ''} {', '.join(missing)}")
    return {symbol(name): sympy.Float(value) for name, value in values.items()}


def float_coefficients(expr: sympy.Expr) -> sympy.Expr:
    """Rational coefficients as floats, so the generated code does not divide at every call.

    Exponents stay exact, so a square root is still printed ``sqrt`` (not ``**0.5``).

    >>> from sympy import Rational, sqrt, Symbol
    >>> x = Symbol("x", real=True)
    >>> float_coefficients(Rational(1, 4) * x + sqrt(x))
    sqrt(x) + 0.25*x
    """
    if expr.is_Rational:
        return expr if expr.is_Integer else sympy.Float(expr)
    if not expr.args or not expr.has(sympy.Rational):
        return expr
    if expr.is_Pow:
        return sympy.Pow(float_coefficients(expr.base), expr.exp)
    return expr.func(*(float_coefficients(arg) for arg in expr.args))


def common_subexpressions(exprs: Sequence[sympy.Expr]) -> tuple[list[tuple[sympy.Symbol, sympy.Expr]], list[sympy.Expr]]:
    """``sympy.cse`` of a flat list of results, as all of dhlab's generated code uses it (``lambdify`` here,
    the Python and C sources of :mod:`app.export.source_code`): ``(assignments, reduced outputs)``.

    The temporaries are named x0, x1, … unless a symbol of the results is already called so
    (then xx0, xx1, …), so they never shadow a joint variable or a parameter.

    >>> from sympy import cos, symbols
    >>> q1, x0 = symbols("q1 x0", real=True)
    >>> common_subexpressions([cos(q1) * x0 + 1, cos(q1) * x0])
    ([(xx0, x0*cos(q1))], [xx0 + 1, xx0])
    """
    exprs = [sympy.sympify(e) for e in exprs]
    names = {s.name for e in exprs for s in e.free_symbols}
    prefix = "x"
    while any(re.fullmatch(re.escape(prefix) + r"\d+", name) for name in names):
        prefix += "x"
    assignments, reduced = sympy.cse(exprs, symbols=sympy.numbered_symbols(prefix, real=True), list=True)
    return list(assignments), list(reduced)


def kinematics_function(robot: Robot, parameters: Mapping[str, float] | None = None) -> Callable[[list[float]], tuple[Frames, list[list[float]]]]:
    """q ↦ (T0^1 … T0^n as nested lists, J as a 6×n nested list), compiled from the symbolic results."""
    substitution = _substitution(robot, parameters)
    kinematics = chain_kinematics(robot)
    J = geometric_jacobian(robot, kinematics)
    n = robot.dof
    entries = [frame[r, c] for frame in kinematics.frames for r in range(3) for c in range(4)]
    entries += list(J)
    entries = [float_coefficients(sympy.sympify(e).xreplace(substitution)) for e in entries]
    flat = sympy.lambdify(robot.joint_variables, entries, modules="math", cse=common_subexpressions)
    last_row = [0.0, 0.0, 0.0, 1.0]

    def evaluate(q: list[float]) -> tuple[Frames, list[list[float]]]:
        values = flat(*q)
        frames = []
        for i in range(n):
            base = 12 * i
            frames.append([values[base:base + 4], values[base + 4:base + 8], values[base + 8:base + 12], last_row])
        jacobian_start = 12 * n
        jacobian = [values[jacobian_start + r * n: jacobian_start + (r + 1) * n] for r in range(6)]
        return frames, jacobian

    return evaluate


def dynamics_function(robot: Robot, parameters: Mapping[str, float] | None = None):
    """(q, q̇, q̈) ↦ (D, C, φ, τ) as nested lists, compiled from the symbolic D, Christoffel C and φ.

    >>> from app.model import load_robot
    >>> fast = dynamics_function(load_robot("planar-2r"))
    >>> D, C, phi, tau = fast([0.0, 0.0], [0.0, 0.0], [0.0, 0.0])
    >>> round(D[1][1], 6), round(phi[1], 6)   # I2 + m2 lc2², m2 g lc2
    (0.21, 3.924)
    """
    from app.symbolic.dynamics import (
        body_jacobians,
        christoffel_symbols,
        coriolis_matrix,
        gravity_vector,
        inertia_matrix,
        potential_energy,
        velocity_symbols,
    )

    substitution = _substitution(robot, parameters)
    n = robot.dof
    q = robot.joint_variables
    qd = velocity_symbols(q)
    bodies = body_jacobians(robot)
    D = inertia_matrix(robot, bodies)
    C = coriolis_matrix(christoffel_symbols(D, q), qd)
    phi = gravity_vector(potential_energy(robot, bodies), q)
    entries = [D[i, j] for i in range(n) for j in range(n)] + list(C) + list(phi)
    entries = [float_coefficients(sympy.sympify(e).xreplace(substitution)) for e in entries]
    flat = sympy.lambdify(q + qd, entries, modules="math", cse=common_subexpressions)

    def evaluate(q_: list[float], qd_: list[float], qdd_: list[float]):
        values = flat(*q_, *qd_)
        D_ = [values[i * n:(i + 1) * n] for i in range(n)]
        C_ = [values[n * n + i * n: n * n + (i + 1) * n] for i in range(n)]
        phi_ = values[2 * n * n:]
        tau = [
            sum(D_[k][j] * qdd_[j] + C_[k][j] * qd_[j] for j in range(n)) + phi_[k]
            for k in range(n)
        ]
        return D_, C_, phi_, tau

    return evaluate
