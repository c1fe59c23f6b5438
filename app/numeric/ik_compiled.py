"""A spherical wrist's eight inverse-kinematics solutions of a target in general position, as machine code.

:mod:`app.numeric.ik_closed` solves a target in plain floats, branch by branch,
with its tolerances deciding at each equation whether it has two roots, one or
none, and a few numpy products of 4 × 4 transforms for every root at once:
about 200 µs for a PUMA, most of it the cost of each Python and numpy step
rather than arithmetic.  Away from the degenerate sets every equation has two
distinct roots, so the whole solution is one expression per output.
:func:`spherical_wrist_kernel` builds it from the float solver's own formulas
evaluated on symengine symbols, for all eight branches, with the forward
kinematics of each solution against the target (its residual) and, for each
comparison the float solver makes with a tolerance, a *margin* that is positive
exactly when the comparison goes the general way.  symengine's LLVM
``Lambdify`` (as :mod:`app.numeric.kernels`) compiles it once per robot, in
0.1–0.2 s; a call is a few µs.  When a margin is not positive the float solver
answers (and names the degenerate set).

>>> from app.model import load_robot
>>> from app.numeric.numeric_robot import NumericRobot
>>> from app.numeric.ik_closed import structure_of
>>> arm = NumericRobot.from_robot(load_robot("puma560"))
>>> kernel = spherical_wrist_kernel(structure_of(arm))
>>> q = [0.3, -0.4, 0.5, 0.6, 0.7, 0.8]
>>> out = kernel.function(np.ascontiguousarray(arm.end_pose(q)[:3].ravel()))
>>> bool((out[:kernel.margins] > 0).all())                     # general position
True
>>> rows = out[kernel.margins:].reshape(kernel.solutions, SOLUTION_OUTPUTS)
>>> bool(np.abs(rows[:, :6] - q).max(axis=1).min() < 1e-12), float(rows[:, -1].max()) < 1e-24   # q among them; residuals
(True, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from app.numeric.ik_closed import JointChain

ROUND_OFF = 1e-15  # a constant this near 0 or ±1 is that number (cos(π/2) = 6e-17 is 0): shorter machine code


def _number(x: float) -> Any:
    import symengine

    for exact in (0, 1, -1):
        if abs(x - exact) < ROUND_OFF:
            return symengine.Integer(exact)
    return symengine.Float(x)


def _constant(C: np.ndarray) -> Any:
    import symengine

    return symengine.DenseMatrix(4, 4, [_number(float(x)) for x in np.asarray(C).ravel()])


def _motion(kind: str, v: Any) -> Any:
    """Z_i(v): Rot_z(v) for a revolute joint, Trans_z(v) for a prismatic one."""
    import symengine

    if kind == "R":
        c, s = symengine.cos(v), symengine.sin(v)
        return symengine.DenseMatrix(4, 4, [c, -s, 0, 0, s, c, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1])
    return symengine.DenseMatrix(4, 4, [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, v, 0, 0, 0, 1])


def chain_product(chain: JointChain, v: list[Any], joints: int) -> Any:
    """C_0 Z_1(v_1) C_1 ⋯ Z_m(v_m) C_m for the first m = ``joints`` joints, a symengine 4 × 4 matrix."""
    T = _constant(chain.constants[0])
    for kind, value, C in zip(chain.kinds[:joints], v, chain.constants[1:joints + 1]):
        T = T * _motion(kind, value) * _constant(C)
    return T


def _compile(inputs: list[Any], outputs: list[Any]) -> Any:
    import symengine

    return symengine.Lambdify(inputs, outputs, backend="llvm", cse=True, real=True)


def _pose_check(E: Any, target: list[Any]) -> tuple[Any, Any, Any]:
    """E = T0^n against the target's top 3 × 4 (row-major symbols), as :func:`app.numeric.ik.pose_error` sees it to
    first order: with R = R_target Eᵀ, Δp = p_target − p_E and Δφ ≈ (R₃₂ − R₂₃, R₁₃ − R₃₁, R₂₁ − R₁₂)/2 = sin θ · u.
    Returns the trace of R (1 + 2 cos θ), |Δφ|² and |Δp|² + |Δφ|²."""
    dp = [target[4 * i + 3] - E[i, 3] for i in range(3)]
    R = [[sum(target[4 * i + k] * E[j, k] for k in range(3)) for j in range(3)] for i in range(3)]
    w = [(R[2][1] - R[1][2]) / 2, (R[0][2] - R[2][0]) / 2, (R[1][0] - R[0][1]) / 2]
    w2 = w[0] ** 2 + w[1] ** 2 + w[2] ** 2
    return R[0][0] + R[1][1] + R[2][2], w2, dp[0] ** 2 + dp[1] ** 2 + dp[2] ** 2 + w2


@dataclass(frozen=True)
class GeneralPosition:
    """A spherical wrist's eight solutions of a target in general position, as one compiled call of T's top 3 × 4.

    Output: ``margins`` numbers, every one positive exactly when the target is in general position (each equation has
    two distinct roots, no axis is free, and every root's residual is below 1e-9 rad in angle), then per solution
    :data:`SOLUTION_OUTPUTS` numbers: q (joint values, revolute ones in (−π, π]), the shoulder's side value, the arm's
    side value and |p1_xy|² (:func:`app.numeric.ik_closed.arm_side_value`), the wrist flip and |Δp|² + |Δφ|².
    """

    function: Any
    margins: int
    solutions: int
    size: int


SOLUTION_OUTPUTS = 11


def spherical_wrist_kernel(s: Any) -> GeneralPosition:
    """Kinematic decoupling (Spong §4.3) of :func:`app.numeric.ik_closed._solve_spherical_wrist` for a target in general
    position, every branch at once, with forward kinematics of each solution against the target.

    The same formulas as the float solver (:func:`~app.numeric.ik_closed.shoulder_equation`,
    :func:`~app.numeric.ik_closed.shoulder_turn`, ``TwoLink.u_xy``, :func:`~app.numeric.ik_closed.arm_side_value`,
    :func:`~app.numeric.ik_closed.wrist_root`) on symengine expressions; the roots of a cos θ + b sin θ = c are
    atan2(b, a) ± acos(c / √(a² + b²)) (:func:`~app.numeric.ik_closed.cos_sin_roots`) and the boom's
    (−b ± √(b² − 4a(c − r²))) / 2a.  Each margin is what the float solver compares with its tolerance.
    """
    import symengine

    from app.numeric import ik_closed as ik

    plan, chain, pair = s.plan, s.chain, s.pair
    tol = plan.tolerance
    t = list(symengine.symbols("t0:12"))
    R = [t[0:3], t[4:7], t[8:11]]
    _, p, (a1, b1, c1) = ik.shoulder_equation([t[0:4], t[4:8], t[8:12]], plan.centre_in_tool, plan.base, plan.axis2, s.height)
    rho1 = symengine.sqrt(a1 ** 2 + b1 ** 2)
    x1 = c1 / rho1
    margins = [a1 ** 2 + b1 ** 2 - tol ** 2, 1 - ik.DOUBLE_ROOT - symengine.Abs(x1)]
    phi1, gamma1 = symengine.atan2(b1, a1), symengine.acos(x1)
    C6 = _constant(chain.constants[6])[:3, :3].T
    wa, wb, wc = plan.wrist.abc
    rho5, phi5 = math.hypot(wa, wb), math.atan2(wb, wa)
    per_solution: list[Any] = []
    for t1 in (phi1 + gamma1, phi1 - gamma1):
        side1, p1 = ik.shoulder_turn(plan, symengine.cos(t1), symengine.sin(t1), p)
        r2 = p1[0] ** 2 + p1[1] ** 2
        if pair.prismatic:
            qa, qb, qc = pair.coefficients
            disc = qb * qb - 4 * qa * (qc - r2)
            margins.append(disc - (1e-7 * max(1.0, abs(qb))) ** 2)
            root = symengine.sqrt(disc)
            arm_roots = [(-qb + root) / (2 * qa), (-qb - root) / (2 * qa)]
        else:
            K, A, B = pair.coefficients
            x2 = (r2 - K) / math.hypot(A, B)
            margins.append(1 - ik.DOUBLE_ROOT - symengine.Abs(x2))
            arm_roots = [math.atan2(B, A) + symengine.acos(x2), math.atan2(B, A) - symengine.acos(x2)]
        for v3 in arm_roots:
            ux, uy = pair.u_xy(v3, symengine)
            margins.append(ux ** 2 + uy ** 2 - tol ** 2)
            t2 = symengine.atan2(p1[1], p1[0]) - symengine.atan2(uy, ux)
            side2, size2 = ik.arm_side_value(plan, t2, p1, symengine)
            K3 = chain_product(chain, [t1, t2, v3], 3)[:3, :3]
            M = K3.T * symengine.DenseMatrix(R) * C6
            M = [M[i, j] for i in range(3) for j in range(3)]
            x5 = (M[8] - wc) / rho5
            margins.append(1 - ik.DOUBLE_ROOT - symengine.Abs(x5))
            for t5 in (phi5 + symengine.acos(x5), phi5 - symengine.acos(x5)):
                vx, vy, flip, t4, t6 = ik.wrist_root(M, plan.wrist, t5, symengine)
                margins.append(vx ** 2 + vy ** 2 - ik.ALIGNED ** 2)
                v = [t1, t2, v3, t4, t5, t6]
                trace, w2, both = _pose_check(chain_product(chain, v, 6), t)
                margins += [1e-18 - w2, trace - 1]  # θ < 1e-9 (sin θ < 1e-9, cos θ > 0): Δφ to first order is exact
                q = [value - float(offset) for value, offset in zip(v, chain.v0)]
                q = [symengine.atan2(symengine.sin(x), symengine.cos(x)) if kind == "R" else x for x, kind in zip(q, chain.kinds)]
                per_solution += [*q, side1, side2, size2, flip, both]
    return GeneralPosition(_compile(t, margins + per_solution), len(margins), 8, len(margins) + len(per_solution))
