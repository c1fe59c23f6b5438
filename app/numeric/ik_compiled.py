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
>>> rows = out[kernel.margins:].reshape(kernel.solutions, kernel.width)
>>> first = kernel.gone + kernel.checks                          # gone (none of them), then the checks, then q
>>> bool((out[:kernel.margins] > 0).all() and (rows[:, :kernel.gone] < 0).all() and (rows[:, kernel.gone:first] > 0).all())
True
>>> Q = rows[:, first:first + 6]                                  # general position: eight solutions, q among them
>>> bool(np.abs(Q - q).max(axis=1).min() < 1e-12), float(rows[:, -1].max()) < 1e-24   # and their residuals²
(True, True)
"""

from __future__ import annotations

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
    """Eight solutions of a target in general position, as one compiled call of T's top 3 × 4 (row-major).

    Output: ``margins`` numbers that must all be positive (the first equation has two distinct roots and its axis is not
    free), then per solution a row of ``width`` numbers:

    * ``gone`` numbers, one positive when the solution does not exist (its planar two-link problem or its wrist's θ5
      has no root: the target is beyond that branch's reach, as the float solver decides), its other numbers are then
      NaN;
    * ``checks`` margins that must be positive otherwise: each later equation has two distinct roots (D ≠ ±1,
      s5 ≠ 0), no axis is free, and the residual's angle is below 1e-9 rad;
    * q (joint values, revolute ones in (−π, π]);
    * the shoulder's side value, the arm's side value and its size² (:func:`app.numeric.ik_closed.arm_side_value`,
      :func:`~app.numeric.ik_closed.elbow_side_value`), the wrist flip z5·(z4 × z6), and |Δp|² + |Δφ|².
    """

    function: Any
    margins: int
    solutions: int
    gone: int
    checks: int
    width: int
    size: int


def _general_position(inputs: list[Any], margins: list[Any], rows: list[list[Any]]) -> GeneralPosition:
    width = len(rows[0])
    assert all(len(row) == width for row in rows)
    return GeneralPosition(_compile(inputs, margins + [x for row in rows for x in row]), len(margins), len(rows), _GONE,
                           width - 11 - _GONE, width, len(margins) + width * len(rows))


_GONE = 2  # per solution: its planar two-link problem, its wrist's θ5


def _roots(a: Any, b: Any, c: Any) -> tuple[Any, Any, Any, Any]:
    """The two roots atan2(b, a) ± acos(x) of a cos θ + b sin θ = c (:func:`app.numeric.ik_closed.cos_sin_roots`),
    x = c / √(a² + b²), with the margin 1 − DOUBLE_ROOT − |x| (positive: two distinct roots) and |x| − 1 − 1e-12
    (positive: no root at all, as the float solver decides)."""
    import symengine

    from app.numeric.ik_closed import DOUBLE_ROOT

    x = c / symengine.sqrt(a * a + b * b)
    phi = symengine.atan2(b, a)
    return phi + symengine.acos(x), phi - symengine.acos(x), 1 - DOUBLE_ROOT - symengine.Abs(x), symengine.Abs(x) - 1 - 1e-12


def _joint_values(chain: JointChain, v: list[Any]) -> list[Any]:
    """q = v − v_0 (G = I), revolute joints in (−π, π]: atan2(sin q, cos q)."""
    import symengine

    q = [value - float(offset) for value, offset in zip(v, chain.v0)]
    return [symengine.atan2(symengine.sin(x), symengine.cos(x)) if kind == "R" else x for x, kind in zip(q, chain.kinds)]


def _solution(chain: JointChain, v: list[Any], target: list[Any], gone: list[Any], checks: list[Any], names: list[Any]) -> list[Any]:
    """One solution's row of :class:`GeneralPosition`, its forward kinematics against the target added."""
    trace, w2, both = _pose_check(chain_product(chain, v, 6), target)
    assert len(gone) == _GONE
    return [*gone, *checks, 1e-18 - w2, trace - 1, *_joint_values(chain, v), *names, both]  # θ < 1e-9: Δφ to first order


def spherical_wrist_kernel(s: Any) -> GeneralPosition:
    """Kinematic decoupling (Spong §4.3) of :func:`app.numeric.ik_closed._solve_spherical_wrist` for a target in general
    position, every branch at once, with forward kinematics of each solution against the target.

    The float solver's formulas (:func:`~app.numeric.ik_closed.shoulder_equation`,
    :func:`~app.numeric.ik_closed.shoulder_turn`, ``TwoLink.u_xy``, :func:`~app.numeric.ik_closed.arm_side_value`,
    :func:`~app.numeric.ik_closed.wrist_root`) on symengine expressions, the roots by :func:`_roots` (the boom's:
    (−b ± √(b² − 4a(c − r²))) / 2a).  Each margin is a comparison the float solver makes with its tolerance.
    """
    import symengine

    from app.numeric import ik_closed as ik

    plan, chain, pair = s.plan, s.chain, s.pair
    tol = plan.tolerance
    t = list(symengine.symbols("t0:12"))
    R = symengine.DenseMatrix(3, 3, [*t[0:3], *t[4:7], *t[8:11]])
    _, p, (a1, b1, c1) = ik.shoulder_equation([t[0:4], t[4:8], t[8:12]], plan.centre_in_tool, plan.base, plan.axis2, s.height)
    *t1_roots, margin, _ = _roots(a1, b1, c1)
    margins = [a1 ** 2 + b1 ** 2 - tol ** 2, margin]  # not free, two roots (none: every solution is NaN, the float solver says so)
    C6 = _constant(chain.constants[6])[:3, :3].T
    wa, wb, wc = plan.wrist.abc
    rows: list[list[Any]] = []
    for t1 in t1_roots:
        side1, p1 = ik.shoulder_turn(plan, symengine.cos(t1), symengine.sin(t1), p)
        r2 = p1[0] ** 2 + p1[1] ** 2
        if pair.prismatic:
            qa, qb, qc = pair.coefficients
            disc = qb * qb - 4 * qa * (qc - r2)
            root = symengine.sqrt(disc)
            arm_roots = [(-qb + root) / (2 * qa), (-qb - root) / (2 * qa)]
            margin, gone = disc - (1e-7 * max(1.0, abs(qb))) ** 2, -disc - tol * (1 + r2)  # gone: a little surer than the float solver
        else:
            K, A, B = pair.coefficients
            *arm_roots, margin, gone = _roots(A, B, r2 - K)
        for v3 in arm_roots:
            ux, uy = pair.u_xy(v3, symengine)
            t2 = symengine.atan2(p1[1], p1[0]) - symengine.atan2(uy, ux)
            side2, size2 = ik.arm_side_value(plan, t2, p1, symengine)
            K3 = chain_product(chain, [t1, t2, v3], 3)[:3, :3]
            M = K3.T * R * C6
            M = [M[i, j] for i in range(3) for j in range(3)]
            *t5_roots, margin5, gone5 = _roots(wa, wb, M[8] - wc)
            for t5 in t5_roots:
                vx, vy, flip, t4, t6 = ik.wrist_root(M, plan.wrist, t5, symengine)
                checks = [margin, ux ** 2 + uy ** 2 - tol ** 2, margin5, vx ** 2 + vy ** 2 - ik.ALIGNED ** 2]
                rows.append(_solution(chain, [t1, t2, v3, t4, t5, t6], t, [gone, gone5], checks, [side1, side2, size2, flip]))
    return _general_position(t, margins, rows)


def parallel_axes_kernel(s: Any) -> GeneralPosition:
    """Hawkins' order of :func:`app.numeric.ik_closed._solve_parallel_axes` (the Universal Robots family) for a target in
    general position, every branch at once, with the branch names of :func:`~app.numeric.ik_closed._parallel_axes_branches`
    and forward kinematics of each solution against the target.

    The float solver's formulas (:func:`~app.numeric.ik_closed.shoulder_equation`, :func:`~app.numeric.ik_closed.tool_in_base`,
    :func:`~app.numeric.ik_closed.axis2_seen`, :func:`~app.numeric.ik_closed.axis2_before_joint6`,
    :func:`~app.numeric.ik_closed.axis4_point`, ``TwoLink.u_xy``, :func:`~app.numeric.ik_closed.triple`,
    :func:`~app.numeric.ik_closed.elbow_side_value`) on symengine expressions; θ4 from R_z(θ4) e1 = B4ᵀ R T0ᵀ B4 e1 with
    θ4 = 0 in the chain, as the float solver has it.
    """
    import symengine

    from app.numeric import ik_closed as ik

    plan, chain, pair = s.plan, s.chain, s.pair
    tol = plan.tolerance
    t = list(symengine.symbols("t0:12"))
    rows_of_T = [t[0:4], t[4:8], t[8:12]]
    R = symengine.DenseMatrix(3, 3, [*t[0:3], *t[4:7], *t[8:11]])
    point, _, (a1, b1, c1) = ik.shoulder_equation(rows_of_T, plan.point_in_tool, plan.base, plan.axis2, plan.height)
    tool = ik.tool_in_base(plan, rows_of_T)
    *t1_roots, margin, _ = _roots(a1, b1, c1)
    margins = [a1 ** 2 + b1 ** 2 - tol ** 2, margin]
    A5, B5, _ = plan.wrist
    K, A, B = pair.coefficients
    rows: list[list[Any]] = []
    for t1 in t1_roots:
        c1, s1 = symengine.cos(t1), symengine.sin(t1)
        wrist_c, (a2x, a2y) = ik.axis2_seen(plan, rows_of_T, tool, c1, s1)
        *t5_roots, margin5, gone5 = _roots(A5, B5, wrist_c)
        for t5 in t5_roots:
            c5, s5 = symengine.cos(t5), symengine.sin(t5)
            mx, my = ik.axis2_before_joint6(plan, c5, s5)
            t6 = symengine.atan2(my, mx) - symengine.atan2(a2y, a2x)
            p4 = ik.axis4_point(plan, tool, c1, s1, c5, s5, t6, symengine)
            *t3_roots, margin3, gone = _roots(A, B, p4[0] ** 2 + p4[1] ** 2 - K)
            for t3 in t3_roots:
                ux, uy = pair.u_xy(t3, symengine)
                t2 = symengine.atan2(p4[1], p4[0]) - symengine.atan2(uy, ux)
                B4 = chain_product(chain, [t1, t2, t3], 3)
                y = R * chain_product(chain, [t1, t2, t3, 0, t5, t6], 6)[:3, :3].T * B4[:3, 0]
                t4 = symengine.atan2(sum(B4[k, 1] * y[k] for k in range(3)), sum(B4[k, 0] * y[k] for k in range(3)))
                v = [t1, t2, t3, t4, t5, t6]
                frames = [chain_product(chain, v, i) for i in range(6)]  # the frame before each Z_i: z its axis
                o, z = [[F[k, 3] for k in range(3)] for F in frames], [[F[k, 2] for k in range(3)] for F in frames]
                names = [ik.triple(z[0], z[1], [point[k] - o[0][k] for k in range(3)]), *ik.elbow_side_value(o[1], z[1], o[2], o[3], z[0]),
                         ik.triple(z[3], z[5], z[4])]
                checks = [margin5, a2x ** 2 + a2y ** 2 - ik.ALIGNED ** 2, mx ** 2 + my ** 2 - ik.ALIGNED ** 2, margin3, ux ** 2 + uy ** 2 - tol ** 2]
                rows.append(_solution(chain, v, t, [gone, gone5], checks, names))
    return _general_position(t, margins, rows)
