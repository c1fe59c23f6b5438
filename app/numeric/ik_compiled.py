"""The per-target arithmetic of closed-form inverse kinematics as machine code, compiled once per robot.

:mod:`app.numeric.ik_closed` solves a target in plain floats; two of its steps
are products of many 4 × 4 transforms, for every root at once, and cost more as
numpy calls on a few numbers than as arithmetic.  Here they are symengine
expressions of the robot's joint chain (its numeric constants folded in,
T0^n = C_0 Z_1(v_1) C_1 ⋯ Z_n(v_n) C_n with v = G q + v_0) compiled with
symengine's LLVM ``Lambdify`` (as :mod:`app.numeric.kernels`, about 20 ms per
kernel), each called once per target on all the roots:

* :func:`pose_check_kernel`: forward kinematics of a configuration against the
  target, the residual of each solution;
* :func:`wrist_rotation_kernel`: M = (R_0^3 C_3)ᵀ R C_6ᵀ, the rotation the
  spherical wrist must make for each arm solution (Spong §4.3, R_3^6 = (R_0^3)ᵀ R).

>>> from app.model import load_robot
>>> from app.numeric.compile import compile_robot
>>> from app.numeric.ik_closed import joint_chain
>>> model = compile_robot(load_robot("planar-2r"))
>>> check = pose_check_kernel(joint_chain(model))
>>> T = np.eye(4); T[0, 3] = 1.8                              # the stretched arm: l1 + l2 = 1 + 0.8 along x
>>> out = check(np.array([[0.0, 0.0, *T[:3].ravel()], [0.0, 0.1, *T[:3].ravel()]]))
>>> [round(float(x), 12) for x in out[0]]                      # (Δp, Δφ to first order, trace, |Δφ|², |Δp|² + |Δφ|²)
[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0, 0.0, 0.0]
>>> import math                                                # θ2 = 0.1: the tool is at (1 + 0.8 c, 0.8 s), turned by 0.1
>>> bool(np.allclose(out[1, :3], [0.8 - 0.8 * math.cos(0.1), -0.8 * math.sin(0.1), 0.0]))
True
>>> bool(np.allclose(out[1, 3:7], [0.0, 0.0, -math.sin(0.1), 1.0 + 2.0 * math.cos(0.1)]))
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from app.numeric.ik_closed import JointChain

ROUND_OFF = 1e-15  # a constant this near 0 or ±1 is that number (cos(π/2) = 6e-17 is 0): shorter machine code

POSE_CHECK_OUTPUTS = 9  # Δp (3), Δφ to first order (3), trace of R_target Rᵀ, |Δφ|², |Δp|² + |Δφ|²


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


def pose_check_kernel(chain: JointChain) -> Any:
    """Rows (q, the target's top 3 × 4 row-major) → rows of :data:`POSE_CHECK_OUTPUTS`: T0^n(q) against the target.

    With E = T0^n(q) and R = R_target Eᵀ: Δp = p_target − p_E and Δφ ≈ (R₃₂ − R₂₃, R₁₃ − R₃₁, R₂₁ − R₁₂)/2, the
    rotation vector of R to first order (sin θ · u; :func:`app.numeric.ik.rotation_vector` is exact), with the trace
    of R (1 + 2 cos θ) to tell a small angle from one near π.
    """
    import symengine

    n = len(chain.kinds)
    q = symengine.symbols(f"q0:{n}")
    target = symengine.symbols("t0:12")
    G = np.linalg.inv(chain.G_inverse)
    v = [sum((_number(float(G[i, j])) * q[j] for j in range(n) if G[i, j] != 0.0), _number(float(chain.v0[i]))) for i in range(n)]
    E = chain_product(chain, v, n)
    dp = [target[4 * i + 3] - E[i, 3] for i in range(3)]
    R = [[sum(target[4 * i + k] * E[j, k] for k in range(3)) for j in range(3)] for i in range(3)]
    w = [(R[2][1] - R[1][2]) / 2, (R[0][2] - R[2][0]) / 2, (R[1][0] - R[0][1]) / 2]
    w2 = w[0] ** 2 + w[1] ** 2 + w[2] ** 2
    outputs = [*dp, *w, R[0][0] + R[1][1] + R[2][2], w2, dp[0] ** 2 + dp[1] ** 2 + dp[2] ** 2 + w2]
    return _compile([*q, *target], outputs)


def wrist_rotation_kernel(chain: JointChain) -> Any:
    """Rows (v_1, v_2, v_3, the target's R row-major) → rows of M = (R_0^3 C_3)ᵀ R C_6ᵀ, row-major (9).

    R_0^3 C_3 is the rotation of C_0 Z_1 C_1 Z_2 C_2 Z_3 C_3 (the frame of axis 4 with the wrist joints at 0), C_6 the
    constant after the last joint.
    """
    import symengine

    v = list(symengine.symbols("v0:3"))
    R = symengine.DenseMatrix(3, 3, list(symengine.symbols("r0:9")))
    K = chain_product(chain, v, 3)[:3, :3]
    M = K.T * R * _constant(chain.constants[6])[:3, :3].T
    return _compile([*v, *R], [M[i, j] for i in range(3) for j in range(3)])


def _pose_terms(E: Any, target: list[Any]) -> list[Any]:
    """:data:`POSE_CHECK_OUTPUTS` of E = T0^n against the target's top 3 × 4 (row-major symbols)."""
    dp = [target[4 * i + 3] - E[i, 3] for i in range(3)]
    R = [[sum(target[4 * i + k] * E[j, k] for k in range(3)) for j in range(3)] for i in range(3)]
    w = [(R[2][1] - R[1][2]) / 2, (R[0][2] - R[2][0]) / 2, (R[1][0] - R[0][1]) / 2]
    w2 = w[0] ** 2 + w[1] ** 2 + w[2] ** 2
    return [*dp, *w, R[0][0] + R[1][1] + R[2][2], w2, dp[0] ** 2 + dp[1] ** 2 + dp[2] ** 2 + w2]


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
                *_, trace, w2, both = _pose_terms(chain_product(chain, v, 6), t)
                margins += [1e-18 - w2, trace - 1]
                q = [value - float(offset) for value, offset in zip(v, chain.v0)]
                q = [symengine.atan2(symengine.sin(x), symengine.cos(x)) if kind == "R" else x for x, kind in zip(q, chain.kinds)]
                per_solution += [*q, side1, side2, size2, flip, both]
    return GeneralPosition(_compile(t, margins + per_solution), len(margins), 8, len(margins) + len(per_solution))
