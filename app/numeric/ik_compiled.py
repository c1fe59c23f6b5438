"""Every inverse-kinematics solution of a target in general position, as machine code (a spherical wrist; the UR family; planar arms, the SCARA family, Cartesian arms).

:mod:`app.numeric.ik_closed` solves a target in plain floats, branch by branch,
with its tolerances deciding at each equation whether it has two roots, one or
none, and a few numpy products of 4 × 4 transforms for every root at once:
about 200 µs for a PUMA, most of it the cost of each Python and numpy step
rather than arithmetic.  Away from the degenerate sets every equation has two
distinct roots, so the whole solution is one expression per output.
:func:`spherical_wrist_kernel` and :func:`parallel_axes_kernel` (the UR family)
build it from the float solver's own formulas evaluated on symengine symbols,
for every branch, with the forward kinematics of each solution against the
target (its residual) and, for each comparison the float solver makes with a
tolerance, a *test* that is positive when the comparison goes the general way
with twice the float solver's margin (:class:`GeneralPosition`).  symengine's
LLVM ``Lambdify`` (as :mod:`app.numeric.kernels`) compiles it once per compiled
model, in 0.15–0.6 s (in a worker of the server:
:func:`app.numeric.ik_closed.compiled_solver`); a call is about 3 µs.  When a
test fails the float solver answers (and names the degenerate set).  :func:`planar_kernel` (planar 2R/3R, the SCARA
family) and :func:`cartesian_kernel` do the same for the arms of a plane and of slides.

>>> from app.model import load_robot
>>> from app.numeric.numeric_robot import NumericRobot
>>> from app.numeric.ik_closed import structure_of
>>> arm = NumericRobot.from_robot(load_robot("puma560"))
>>> kernel = spherical_wrist_kernel(structure_of(arm))
>>> q = [0.3, -0.4, 0.5, 0.6, 0.7, 0.8]
>>> out = kernel.function(np.ascontiguousarray(arm.end_pose(q)[:3].ravel()))
>>> rows = out[kernel.margins:].reshape(kernel.solutions, kernel.width)
>>> bool((out[:kernel.margins] > 0).all() and (rows[:, :kernel.tests] > 0).all())   # every test: general position
True
>>> Q = rows[:, kernel.tests:kernel.tests + 6]                   # eight solutions, q among them
>>> bool(np.abs(Q - q).max(axis=1).min() < 1e-12), float(np.abs(rows[:, -6:]).max()) < 1e-12   # and their pose errors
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


def _pose_check(E: Any, target: list[Any]) -> tuple[Any, Any, list[Any]]:
    """E = T0^n against the target's top 3 × 4 (row-major symbols), as :func:`app.numeric.ik.pose_error` sees it to
    first order: with R = R_target Eᵀ, Δp = p_target − p_E and Δφ ≈ (R₃₂ − R₂₃, R₁₃ − R₃₁, R₂₁ − R₁₂)/2 = sin θ · u.
    Returns the trace of R (1 + 2 cos θ), |Δφ|² and (Δp, Δφ)."""
    dp = [target[4 * i + 3] - E[i, 3] for i in range(3)]
    R = [[sum(target[4 * i + k] * E[j, k] for k in range(3)) for j in range(3)] for i in range(3)]
    w = [(R[2][1] - R[1][2]) / 2, (R[0][2] - R[2][0]) / 2, (R[1][0] - R[0][1]) / 2]
    return R[0][0] + R[1][1] + R[2][2], w[0] ** 2 + w[1] ** 2 + w[2] ** 2, [*dp, *w]


@dataclass(frozen=True)
class GeneralPosition:
    """All solutions of a target in general position, as one compiled call of T's top 3 × 4 (row-major).

    Output: ``margins`` numbers that must all be positive (a six-axis arm's θ1 equation has two distinct roots and the
    point it places is not on axis 1), then per solution (branch) a row of ``width`` numbers: ``tests``, then q (its
    ``joints`` joint values, revolute ones within (−π, π)), then the values its branch names come from (a six-axis arm:
    the shoulder's side value, the arm's side value and its size² (:func:`app.numeric.ik_closed.arm_side_value`,
    :func:`~app.numeric.ik_closed.elbow_side_value`) and the wrist flip z5·(z4 × z6); a planar arm: the elbow's side
    value; a Cartesian arm: none), and last its pose error to first order, (Δp, Δφ) (6 numbers: the residual is their
    norm over the arm's task rows).

    The tests are read in order, each positive when it goes the general way: a *reach* test (index in ``reach``) that
    is not positive means the branch has no solution (its two-link problem or its θ5 has no root, as the float solver
    decides) and the rest of the row is not read; any other test not positive means the target is too near a degenerate
    set, a joint's ±π or a tolerance of the float solver, which then answers.  A NaN test is not positive.
    """

    function: Any
    margins: int
    solutions: int
    tests: int
    reach: frozenset[int]
    width: int
    size: int
    joints: int


class _Tests:
    """The tests of one row of :class:`GeneralPosition`, in the order they are read."""

    def __init__(self) -> None:
        self.values: list[Any] = []
        self.reach: set[int] = set()

    def general(self, *values: Any) -> _Tests:
        self.values += values
        return self

    def reaches(self, value: Any) -> _Tests:
        self.reach.add(len(self.values))
        self.values.append(value)
        return self

    def copy(self) -> _Tests:
        other = _Tests()
        other.values, other.reach = list(self.values), set(self.reach)
        return other


def _general_position(inputs: list[Any], margins: list[Any], rows: list[tuple[_Tests, list[Any]]], joints: int) -> GeneralPosition:
    tests, reach = len(rows[0][0].values), frozenset(rows[0][0].reach)
    assert all(len(t.values) == tests and t.reach == reach for t, _ in rows)
    outputs = margins + [x for t, rest in rows for x in (*t.values, *rest)]
    width = tests + len(rows[0][1])
    return GeneralPosition(_compile(inputs, outputs), len(margins), len(rows), tests, reach, width, len(outputs), joints)


def _roots(a: Any, b: Any, c: Any) -> tuple[Any, Any, Any, Any]:
    """The two roots atan2(b, a) ± acos(x) of a cos θ + b sin θ = c (:func:`app.numeric.ik_closed.cos_sin_roots`),
    x = c / √(a² + b²), with 1 − 2 DOUBLE_ROOT − |x| (positive: two roots, distinct by more than the float solver
    asks) and 1 + 2e-12 − |x| (positive: not beyond the float solver's "no root", |x| > 1 + 1e-12)."""
    import symengine

    from app.numeric.ik_closed import DOUBLE_ROOT

    x = c / symengine.sqrt(a * a + b * b)
    phi = symengine.atan2(b, a)
    return phi + symengine.acos(x), phi - symengine.acos(x), 1 - 2 * DOUBLE_ROOT - symengine.Abs(x), 1 + 2e-12 - symengine.Abs(x)


def _wrist_reach(rho: float, x: Any, accept: float) -> Any:
    """Positive unless θ5's equation (range ±ρ) misses its right side by ρ(|x| − 1) > 2 accept: then no θ5 turns the
    wrist within the residual the float solver accepts of its nearest root (an orientation ρ(|x| − 1) away needs a
    rotation of at least that much / √2), so that branch has no solution."""
    import symengine

    return 2 * accept - rho * (symengine.Abs(x) - 1)


def _joint_values(chain: JointChain, v: list[Any]) -> list[Any]:
    """q = v − v_0 (G = I), revolute joints in [−π, π]: atan2(sin q, cos q)."""
    import symengine

    q = [value - float(offset) for value, offset in zip(v, chain.v0)]
    return [symengine.atan2(symengine.sin(x), symengine.cos(x)) if kind == "R" else x for x, kind in zip(q, chain.kinds)]


def _six_axis_names(names: list[Any]) -> list[Any]:
    """The tests of a six-axis arm's name values (|·| > 2e-12: the float solver's "singular" is below 1e-12)."""
    import symengine

    shoulder, side, size2, flip = names
    return [symengine.Abs(shoulder) - 2e-12, symengine.Abs(side) - 2e-12 * size2, size2 - 4e-24, symengine.Abs(flip) - 2e-12]


def _solution(chain: JointChain, v: list[Any], target: list[Any], tests: _Tests, names: list[Any],
              name_tests: list[Any], oriented: bool = True) -> tuple[_Tests, list[Any]]:
    """One solution's row of :class:`GeneralPosition`: its names' tests, its residual's angle below 5e-10 rad (Δφ to
    first order; not for an arm that only positions its tool, ``oriented`` False, whose residual has no rotation),
    its revolute joints within 1e-9 of ±π (where the float solver's remainder and atan2 may pick different ends),
    with its forward kinematics."""
    import symengine

    trace, w2, error = _pose_check(chain_product(chain, v, len(chain.kinds)), target)
    q = _joint_values(chain, v)
    tests = tests.copy().general(*name_tests, *((0.25e-18 - w2, trace - 1) if oriented else ()))
    tests.general(*(math.pi - 1e-9 - symengine.Abs(x) for x, kind in zip(q, chain.kinds) if kind == "R"))
    return tests, [*q, *names, *error]


def spherical_wrist_kernel(s: Any) -> GeneralPosition:
    """Kinematic decoupling (Spong §4.3) of :func:`app.numeric.ik_closed._solve_spherical_wrist` for a target in general
    position, every branch at once, with forward kinematics of each solution against the target.

    The float solver's formulas (:func:`~app.numeric.ik_closed.shoulder_equation`,
    :func:`~app.numeric.ik_closed.shoulder_turn`, ``TwoLink.u_xy``, :func:`~app.numeric.ik_closed.arm_side_value`,
    :func:`~app.numeric.ik_closed.wrist_root`) on symengine expressions, the roots by :func:`_roots` (the boom's:
    (−b ± √(b² − 4a(c − r²))) / 2a).  Each test is a comparison the float solver makes with a tolerance, with twice its
    margin.
    """
    import symengine

    from app.numeric import ik_closed as ik

    plan, chain, pair = s.plan, s.chain, s.pair
    tol, accept = plan.tolerance, ik.ACCEPT * max(1.0, chain.length)
    t = list(symengine.symbols("t0:12"))
    R = symengine.DenseMatrix(3, 3, [*t[0:3], *t[4:7], *t[8:11]])
    _, p, (a1, b1, c1) = ik.shoulder_equation([t[0:4], t[4:8], t[8:12]], plan.centre_in_tool, plan.base, plan.axis2, s.height)
    *t1_roots, margin, _ = _roots(a1, b1, c1)
    margins = [a1 ** 2 + b1 ** 2 - (2 * tol) ** 2, margin]  # not free, two roots (none: the float solver says unreachable)
    C6 = _constant(chain.constants[6])[:3, :3].T
    wa, wb, wc = plan.wrist.abc
    rho5 = math.hypot(wa, wb)
    rows = []
    for t1 in t1_roots:
        side1, p1 = ik.shoulder_turn(plan, symengine.cos(t1), symengine.sin(t1), p)
        r2 = p1[0] ** 2 + p1[1] ** 2
        if pair.prismatic:  # two roots more than 2e-7 max(1, |b|) / a ≥ 2e-7 apart (a ≤ 1): never merged
            qa, qb, qc = pair.coefficients
            disc = qb * qb - 4 * qa * (qc - r2)
            root = symengine.sqrt(disc)
            arm_roots = [(-qb + root) / (2 * qa), (-qb - root) / (2 * qa)]
            elbow = _Tests().reaches(disc + tol * (1 + r2)).general(disc - (2e-7 * max(1.0, abs(qb))) ** 2)
        else:
            K, A, B = pair.coefficients
            *arm_roots, margin, reach = _roots(A, B, r2 - K)
            elbow = _Tests().reaches(reach).general(margin)
        for v3 in arm_roots:
            ux, uy = pair.u_xy(v3, symengine)
            t2 = symengine.atan2(p1[1], p1[0]) - symengine.atan2(uy, ux)
            side2, size2 = ik.arm_side_value(plan, t2, p1, symengine)
            K3 = chain_product(chain, [t1, t2, v3], 3)[:3, :3]
            M = K3.T * R * C6
            M = [M[i, j] for i in range(3) for j in range(3)]
            x5 = (M[8] - wc) / rho5
            *t5_roots, margin5, _ = _roots(wa, wb, M[8] - wc)
            arm = elbow.copy().general(ux ** 2 + uy ** 2 - (2 * tol) ** 2).reaches(_wrist_reach(rho5, x5, accept)).general(margin5)
            for t5 in t5_roots:
                vx, vy, flip, t4, t6 = ik.wrist_root(M, plan.wrist, t5, symengine)
                tests = arm.copy().general(vx ** 2 + vy ** 2 - (2 * ik.ALIGNED) ** 2)
                names = [side1, side2, size2, flip]
                rows.append(_solution(chain, [t1, t2, v3, t4, t5, t6], t, tests, names, _six_axis_names(names)))
    return _general_position(t, margins, rows, 6)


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
    tol, accept = plan.tolerance, ik.ACCEPT * max(1.0, chain.length)
    t = list(symengine.symbols("t0:12"))
    rows_of_T = [t[0:4], t[4:8], t[8:12]]
    R = symengine.DenseMatrix(3, 3, [*t[0:3], *t[4:7], *t[8:11]])
    point, _, (a1, b1, c1) = ik.shoulder_equation(rows_of_T, plan.point_in_tool, plan.base, plan.axis2, plan.height)
    tool = ik.tool_in_base(plan, rows_of_T)
    *t1_roots, margin, _ = _roots(a1, b1, c1)
    margins = [a1 ** 2 + b1 ** 2 - (2 * tol) ** 2, margin]
    A5, B5, _ = plan.wrist
    rho5 = math.hypot(A5, B5)
    K, A, B = pair.coefficients
    rows = []
    for t1 in t1_roots:
        c1, s1 = symengine.cos(t1), symengine.sin(t1)
        wrist_c, (a2x, a2y) = ik.axis2_seen(plan, rows_of_T, tool, c1, s1)
        *t5_roots, margin5, _ = _roots(A5, B5, wrist_c)
        wrist = _Tests().reaches(_wrist_reach(rho5, wrist_c / rho5, accept)).general(margin5, a2x ** 2 + a2y ** 2 - (2 * ik.ALIGNED) ** 2)
        for t5 in t5_roots:
            c5, s5 = symengine.cos(t5), symengine.sin(t5)
            mx, my = ik.axis2_before_joint6(plan, c5, s5)
            t6 = symengine.atan2(my, mx) - symengine.atan2(a2y, a2x)
            p4 = ik.axis4_point(plan, tool, c1, s1, c5, s5, t6, symengine)
            *t3_roots, margin3, reach3 = _roots(A, B, p4[0] ** 2 + p4[1] ** 2 - K)
            elbow = wrist.copy().general(mx ** 2 + my ** 2 - (2 * ik.ALIGNED) ** 2).reaches(reach3).general(margin3)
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
                tests = elbow.copy().general(ux ** 2 + uy ** 2 - (2 * tol) ** 2)
                rows.append(_solution(chain, v, t, tests, names, _six_axis_names(names)))
    return _general_position(t, margins, rows, 6)


def planar_kernel(s: Any) -> GeneralPosition:
    """The planar two-link solution of :func:`app.numeric.ik_closed._solve_planar` (planar 2R/3R, the SCARA family)
    for a target in general position, both elbows at once, with the elbow's side value of
    :func:`~app.numeric.ik_closed._planar_branches` and forward kinematics of each solution against the target (two
    revolute joints place the tool and leave its turn: no rotation is compared).

    The float solver's formulas (``TwoLink.u_xy``, :func:`~app.numeric.ik_closed.triple`) on symengine expressions,
    the law of cosines' roots by :func:`_roots`, θ_c closing the rotation, the lift d = u·o − h.
    """
    import symengine

    from app.numeric import ik_closed as ik

    chain, pair, P = s.chain, s.pair, s.constants
    tol = 1e-9 * chain.length
    t = list(symengine.symbols("t0:12"))
    R = symengine.DenseMatrix(3, 3, [*t[0:3], *t[4:7], *t[8:11]])
    o = [t[3], t[7], t[11]]
    centre = [sum(t[4 * i + k] * float(s.centre_in_tool[k]) for k in range(3)) + o[i] for i in range(3)]
    base = _constant(P[0])
    p = [sum(base[k, i] * (centre[k] - base[k, 3]) for k in range(3)) for i in range(2)]  # C_0⁻¹ applied to the centre
    K, A, B = pair.coefficients
    *roots, margin, reach = _roots(A, B, p[0] ** 2 + p[1] ** 2 - K)
    elbow = _Tests().reaches(reach).general(margin)
    lift = None if s.lift is None else sum(float(u) * x for u, x in zip(s.lift_axis, o)) - s.lift_height
    a, b = s.revolute[:2]
    rows = []
    for vb in roots:
        ux, uy = pair.u_xy(vb, symengine)
        ta = symengine.atan2(p[1], p[0]) - symengine.atan2(uy, ux)
        v = [ta, vb]
        if len(s.revolute) == 3:
            K2 = base * _motion("R", ta) * _constant(P[1]) * _motion("R", vb) * _constant(P[2])
            M = K2[:3, :3].T * R * _constant(P[3])[:3, :3].T
            v.append(symengine.atan2(M[1, 0], M[0, 0]))
        if lift is not None:
            v.insert(s.lift, lift)
        first, second = chain_product(chain, v, a), chain_product(chain, v, b)
        o1, z1, o2 = [first[k, 3] for k in range(3)], [first[k, 2] for k in range(3)], [second[k, 3] for k in range(3)]
        d = [centre[k] - o1[k] for k in range(3)]
        along = sum(d[k] * z1[k] for k in range(3))
        side = ik.triple([d[k] - along * z1[k] for k in range(3)], [o2[k] - o1[k] for k in range(3)], z1)
        tests = elbow.copy().general(ux ** 2 + uy ** 2 - (2 * tol) ** 2)
        rows.append(_solution(chain, v, t, tests, [side], [symengine.Abs(side) - 2e-12], oriented=not ik.positions_only(s)))
    return _general_position(t, [symengine.Integer(1)], rows, len(chain.kinds))


def cartesian_kernel(s: Any) -> GeneralPosition:
    """:func:`app.numeric.ik_closed._solve_cartesian`, d = U⁺ (o − o_0), with forward kinematics against the target."""
    import symengine

    t = list(symengine.symbols("t0:12"))
    pseudo = np.linalg.pinv(s.directions)
    offset = [t[3] - float(s.origin[0]), t[7] - float(s.origin[1]), t[11] - float(s.origin[2])]
    v = [sum(float(pseudo[i, k]) * offset[k] for k in range(3)) for i in range(len(s.chain.kinds))]
    return _general_position(t, [symengine.Integer(1)], [_solution(s.chain, v, t, _Tests(), [], [], oriented=False)], len(s.chain.kinds))
