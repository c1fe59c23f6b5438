"""Inverse kinematics: every solution of T0^n(q) = T, in closed form where the arm's structure gives one (Spong §4.3–4.5).

The structure is read from the robot's own DH table.  Any table, standard or
modified, is first rewritten as a *joint chain* (:func:`joint_chain`)

    T0^n(q) = C_0 Z_1(v_1) C_1 Z_2(v_2) ⋯ Z_n(v_n) C_n,     v = G q + v_0,

where Z_i is Rot_z (a revolute joint) or Trans_z (a prismatic one) about the
axis of joint i and the C_i are constant transforms (the offsets d, a, α and
constant θ of the table).  These structures have a closed form here:

* **six joints whose last three axes meet in one point** (a spherical wrist:
  the PUMA 560, the textbook's articulated arm, the Stanford arm, the ABB IRB
  120).  Kinematic decoupling (Spong §4.3): the wrist centre o_c = T c, with c
  its constant position in the tool frame (c = (0, 0, −d6): o_c = o − d6 R k),
  depends on joints 1–3 only.  θ1 solves (R_z(θ1) n)·p = h (n: axis 2 seen
  from joint 1, h: the wrist centre's fixed height along axis 2), an equation
  A cos θ + B sin θ = C with two roots, the shoulder branches; axes 2 and 3
  parallel leave a planar two-link problem, whose law of cosines
  |u(θ3)|² = r² gives the elbow up and down (a prismatic joint 3, the
  Stanford boom, gives a quadratic in d3 instead); θ2 is the angle between
  the wrist centre and the forearm in that plane.  Then
  M = (R_0^3 C_3)ᵀ R C_6ᵀ = R_z(θ4) R_C4 R_z(θ5) R_C5 R_z(θ6) gives θ5 from
  its (3, 3) entry (two roots: the wrist flip) and θ4, θ6 as Euler angles.
* **six joints with axes 2, 3, 4 parallel** (the Universal Robots family, no
  wrist centre): the point of axis 6 nearest the wrist has a fixed height along
  axis 2 (θ1, two roots), the direction of axis 6 along axis 2 gives θ5 (two
  roots), axis 2 seen from the tool gives θ6, and θ2, θ3 (law of cosines), θ4
  solve the planar arm that is left;
* **planar 2R and 3R arms** (all axes parallel): the same two-link problem for
  the tool point (2R) or the last axis (3R), and θ3 = the remaining rotation
  about z;
* **the SCARA family**: such a planar arm with one prismatic joint (a lift)
  along its axes, anywhere in the chain: the lift moves every point along the
  axes, so the planar problem is the revolute joints' alone and the lift is the
  target's height along the axes, d = u·o − h (one value for both elbows);
* **Cartesian arms** (up to three prismatic joints along independent axes):
  o = o_0 + Σ d_i u_i, one solution.

Every other arm gets damped least squares (:mod:`app.numeric.ik`) from many
seeds, duplicates merged.  Each solution carries its branch names, whether it
is within the joint limits, and its forward-kinematics residual.

Degenerate targets give the reduced family, one representative each, and say
which set they are on: the wrist centre on axis 1 (θ1 free, θ1 = 0 is
returned), the elbow stretched or folded (D = ±1: elbow up = elbow down), the
wrist centre on axis 2 (θ2 free), and axes 4 and 6 aligned (s5 = 0: only
θ4 ± θ6 is fixed, θ6 = 0 is returned).

>>> from app.model import load_robot
>>> from app.numeric.numeric_robot import NumericRobot
>>> arm = NumericRobot.from_robot(load_robot("puma560"))
>>> result = inverse_kinematics(arm, arm.end_pose([0.3, -0.4, 0.5, 0.6, 0.7, 0.8]))
>>> result.method, len(result.solutions), max(s.residual for s in result.solutions) < 1e-12
('closed-form', 8, True)
>>> sorted(s.branch["elbow"] for s in result.solutions)[:2]
['down', 'down']
"""

from __future__ import annotations

import itertools
import math
import weakref
from dataclasses import dataclass
from functools import cached_property, partial
from typing import TYPE_CHECKING, Any

import numpy as np

from app.numeric.ik import DAMPING, ik_step, pose_error, rotation_vector
from app.numeric.ik_compiled import GeneralPosition, cartesian_kernel, parallel_axes_kernel, planar_kernel, spherical_wrist_kernel
from app.numeric.kinematics import check_vector, end_pose
from app.numeric.program import Compiled

if TYPE_CHECKING:
    from app.numeric.numeric_robot import NumericRobot
    from app.numeric.singular_sets import SingularSets

TWO_PI = 2.0 * math.pi
DOUBLE_ROOT = 1e-10  # 1 − |C/ρ| below this: the two roots of A cos θ + B sin θ = C are one (a degenerate target)
ALIGNED = 1e-9  # |sin| of the angle between two axes below this: aligned (s5 = 0)
SAME = 1e-7  # two solutions closer than this in every joint (angles modulo 2π) are one
MERGING = 0.2  # two solutions closer than this (rad or m) in every joint are shown merging: a singular set is near
ACCEPT = 1e-7  # a closed-form root whose residual is above this × L is not a solution (never expected)
MAX_REACH = 1e6  # m: a target position beyond it is an input mistake, not a pose
NUMERIC_SEEDS = 16  # starting points of the numeric fallback
NUMERIC_ITERATIONS = 40
WARM_UP = 8  # targets of one compiled model the float solver answers before its compiled solver is asked for (0.15–0.6 s
# of compiling): a model asked once (a parameter slider's every value is a model) never costs one

# The degenerate cases, by the formula that degenerates (each note of IKResult.degenerate is one of them):
SHOULDER = "shoulder"  # θ1's equation A cos θ1 + B sin θ1 = C: a double root (the shoulder branches meet) or θ1 free
ELBOW = "elbow"  # the law of cosines: D = ±1, elbow up = elbow down
BOOM = "boom"  # the boom's quadratic in d3: one double root
AXIS_2 = "axis 2"  # the point the arm places on axis 2: θ2 free
WRIST = "wrist"  # s5 = 0: axes 4 and 6 aligned (UR: axis 6 parallel to axes 2, 3, 4)
UNREACHABLE = "unreachable"  # no solution at all


@dataclass(frozen=True)
class IKSolution:
    """One configuration that reaches the target."""

    q: tuple[float, ...]
    branch: dict[str, str]  # e.g. {"shoulder": "right", "elbow": "up", "wrist": "noflip"}; {} for the numeric method
    within_limits: bool
    residual: float  # ‖[Δp; Δφ]‖ over the robot's task rows (m, rad), from forward kinematics
    degenerate: tuple[str, ...] = ()  # the notes (IKResult.degenerate) of the degenerate cases this solution represents


@dataclass(frozen=True)
class IKResult:
    """Every solution found, how, and which degenerate sets the target lies on."""

    solutions: tuple[IKSolution, ...]
    method: str  # "closed-form" | "numeric"
    structure: str  # what the method relied on, in words
    degenerate: tuple[str, ...] = ()  # one note per degenerate set the target is on (empty in general position)
    cases: tuple[str, ...] = ()  # the case of each note (SHOULDER, ELBOW, BOOM, AXIS_2, WRIST, UNREACHABLE), in the same order


Roots = tuple[list[list[float]], "list[dict[str, str]] | None", np.ndarray, dict[str, str], list[tuple[str, ...]]]
"""What a closed-form solver returns: the roots (motion values), their branch names (None: named from their frames),
the point the branch names are seen from, the degenerate notes (note → case) and the notes of each root."""


def _note(notes: dict[str, str], case: str, note: str) -> str:
    notes[note] = case
    return note


# -- elementary transforms --------------------------------------------------------------------------
def _rz(v: float) -> np.ndarray:
    c, s = math.cos(v), math.sin(v)
    return np.array([[c, -s, 0.0, 0.0], [s, c, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def _rx(v: float) -> np.ndarray:
    c, s = math.cos(v), math.sin(v)
    return np.array([[1.0, 0.0, 0.0, 0.0], [0.0, c, -s, 0.0], [0.0, s, c, 0.0], [0.0, 0.0, 0.0, 1.0]])


def _translation(axis: int, v: float) -> np.ndarray:
    T = np.eye(4)
    T[axis, 3] = v
    return T


_ELEMENTARY = {"Rz": _rz, "Rx": _rx, "Tz": lambda v: _translation(2, v), "Tx": lambda v: _translation(0, v)}


def _inverse(T: np.ndarray) -> np.ndarray:
    R, p = T[:3, :3], T[:3, 3]
    result = np.eye(4)
    result[:3, :3] = R.T
    result[:3, 3] = -R.T @ p
    return result


def _apply(T: np.ndarray, p: np.ndarray) -> np.ndarray:
    return T[:3, :3] @ p + T[:3, 3]


def _angle(v: np.ndarray) -> float:
    return math.atan2(v[1], v[0])


def triple(a: Any, b: Any, c: Any) -> Any:
    """(a × b)·c for 3-sequences: of floats, of numpy columns (:func:`_triples`) or of symengine expressions."""
    return (a[1] * b[2] - a[2] * b[1]) * c[0] + (a[2] * b[0] - a[0] * b[2]) * c[1] + (a[0] * b[1] - a[1] * b[0]) * c[2]


# -- the joint chain ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class JointChain:
    """T0^n = C_0 Z_1(v_1) C_1 ⋯ Z_n(v_n) C_n with v = G q + v_0 (module docstring)."""

    constants: tuple[np.ndarray, ...]  # C_0 … C_n, 4 × 4
    kinds: tuple[str, ...]  # "R" (Z = Rot_z) or "P" (Z = Trans_z), per joint
    G_inverse: np.ndarray  # q = G⁻¹ (v − v_0)
    v0: np.ndarray
    shiftable: tuple[bool, ...]  # q_j + 2π gives the same pose (it drives only rotations, by integer factors)
    length: float  # the arm's length scale (Σ |constant translations|), for tolerances


def joint_chain(model: Compiled) -> JointChain | None:
    """The joint chain of a compiled robot, or None when its table does not have that form.

    It has it when every joint drives exactly one motion, θ_i (Rot_z) or d_i
    (Trans_z), affinely (θ2 = q2 − π/2 and θ2 = q2 − q1 are fine) with an
    invertible G.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> chain = joint_chain(compile_robot(load_robot("abb-irb120")))
    >>> chain.kinds, chain.v0.round(4).tolist()        # θ2 = q2 − π/2
    (('R', 'R', 'R', 'R', 'R', 'R'), [0.0, -1.5708, 0.0, 0.0, 0.0, 0.0])
    """
    n = model.n
    if model.G is None or model.main_variables != n or n == 0:
        return None
    G = np.asarray(model.G[:n], dtype=float)
    if G.shape != (n, n) or abs(np.linalg.det(G)) < 1e-9:
        return None
    motions = [m for m in model.motions if m.where.startswith("joint ")]
    constants, kinds, current = [], [], np.eye(4)
    for motion in motions:
        if motion.constant:
            current = current @ _ELEMENTARY[motion.kind](float(motion.value))
            continue
        if motion.kind not in ("Rz", "Tz") or motion.index != len(kinds):
            return None
        constants.append(current)
        kinds.append("R" if motion.kind == "Rz" else "P")
        current = np.eye(4)
    constants.append(current)
    v0 = np.array(model.values(*([0.0] * n))[:n], dtype=float)
    shiftable = tuple(
        all(G[m, j] == 0.0 or (kinds[m] == "R" and float(G[m, j]).is_integer()) for m in range(n)) for j in range(n)
    )
    chain = JointChain(tuple(constants), tuple(kinds), np.linalg.inv(G), v0, shiftable, max(model.main_constant_length, 1e-3))
    # the rewriting must give the model's own forward kinematics (it always should: a guard, not a branch)
    q = np.linspace(0.3, 0.9, n)
    if not np.allclose(chain_pose(chain, G @ q + v0), end_pose(model, q.tolist()), atol=1e-12 * (1.0 + chain.length)):
        return None  # pragma: no cover
    return chain


def _joint_motion(kind: str, v: float) -> np.ndarray:
    return _rz(v) if kind == "R" else _translation(2, v)


def chain_pose(chain: JointChain, v: Any) -> np.ndarray:
    """T0^n from the motion values v.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> float(chain_pose(joint_chain(compile_robot(load_robot("planar-2r"))), [0.0, 0.0])[0, 3])   # l1 + l2
    1.8
    """
    T = chain.constants[0]
    for kind, value, C in zip(chain.kinds, v, chain.constants[1:]):
        T = T @ _joint_motion(kind, value) @ C
    return T


def axis_frames(chain: JointChain, v: Any) -> list[np.ndarray]:
    """The frame just before each Z_i: its z is joint i's axis, its origin a point of that axis."""
    frames, T = [], chain.constants[0]
    for kind, value, C in zip(chain.kinds, v, chain.constants[1:]):
        frames.append(T)
        T = T @ _joint_motion(kind, value) @ C
    return frames


# -- A cos θ + B sin θ = C --------------------------------------------------------------------------
def cos_sin_roots(A: float, B: float, C: float, tolerance: float) -> tuple[list[float], str]:
    """The roots of A cos θ + B sin θ = C: θ = atan2(B, A) ± arccos(C / √(A² + B²)).

    Returns the roots and what kind they are: "two", "double" (|C| = ρ: the
    branches meet), "free" (A = B = C = 0: any θ, one representative 0) or
    "none".

    >>> [round(r, 6) for r in cos_sin_roots(1.0, 0.0, 0.5, 1e-12)[0]]   # cos θ = 1/2
    [1.047198, -1.047198]
    >>> cos_sin_roots(0.0, 2.0, 2.0, 1e-12)                           # sin θ = 1: one double root
    ([1.5707963267948966], 'double')
    """
    rho = math.hypot(A, B)
    if rho <= tolerance:
        return ([0.0], "free") if abs(C) <= tolerance else ([], "none")
    x = C / rho
    if abs(x) > 1.0 + 1e-12:
        return [], "none"
    phi = math.atan2(B, A)
    if 1.0 - abs(x) < DOUBLE_ROOT:
        return [phi + (0.0 if x > 0 else math.pi)], "double"
    gamma = math.acos(x)
    return [phi + gamma, phi - gamma], "two"


# -- the planar two-link problem ------------------------------------------------------------------------
@dataclass(frozen=True)
class TwoLink:
    """Position the point w (constant in the frame after Z_b) in the plane of axis a:

    p = R_z(θ_a) C_a Z_b(v_b) w, axes a and b parallel (or b a slide in the plane).
    |p_xy|² = f(v_b) = K + A cos v_b + B sin v_b (revolute b: the law of cosines)
    or a v_b² + b v_b + c (prismatic b); θ_a is then the angle from u_xy(v_b) to p_xy.
    """

    C_a: np.ndarray
    w: np.ndarray
    prismatic: bool
    coefficients: tuple[float, float, float]  # (K, A, B) or (a, b, c)

    def u(self, v: float) -> np.ndarray:
        return _apply(self.C_a @ _joint_motion("P" if self.prismatic else "R", v), self.w)

    @cached_property
    def _u_terms(self) -> tuple[float, float, float, float, float, float]:
        """u_xy(v) = b + cos v c + sin v s (revolute b; R_z(v) w = cos v (w_x, w_y, 0) + sin v (−w_y, w_x, 0) + (0, 0, w_z))
        or b + v c, s = 0 (prismatic b: Trans_z(v) w = w + v k), as plain floats (b_x, b_y, c_x, c_y, s_x, s_y)."""
        R, t, (wx, wy, wz) = self.C_a[:3, :3], self.C_a[:3, 3], self.w.tolist()
        if self.prismatic:
            b, c, s = R @ self.w + t, R[:, 2], np.zeros(3)
        else:
            b, c, s = R[:, 2] * wz + t, R @ [wx, wy, 0.0], R @ [-wy, wx, 0.0]
        return (float(b[0]), float(b[1]), float(c[0]), float(c[1]), float(s[0]), float(s[1]))

    def u_xy(self, v: Any, ops: Any = math) -> tuple[Any, Any]:
        """u_xy(v); ``ops`` gives cos and sin (the math module, or symengine for :mod:`app.numeric.ik_compiled`)."""
        bx, by, cx, cy, sx, sy = self._u_terms
        if self.prismatic:
            return bx + v * cx, by + v * cy
        c, s = ops.cos(v), ops.sin(v)
        return bx + c * cx + s * sx, by + c * cy + s * sy

    def solve(self, p: np.ndarray, tolerance: float) -> tuple[list[tuple[float, float]], str]:
        """The (θ_a, v_b) pairs and the kind of the v_b roots ("two", "double", "free", "none"); θ_a free → "free-a" added."""
        px, py = float(p[0]), float(p[1])
        r2 = px * px + py * py
        if self.prismatic:
            a, b, c = self.coefficients
            disc = b * b - 4.0 * a * (c - r2)
            if disc < -tolerance * max(1.0, r2):
                return [], "none"
            root = math.sqrt(max(disc, 0.0))
            kind = "double" if root <= 1e-7 * max(1.0, abs(b)) else "two"
            roots = [(-b + root) / (2.0 * a)] if kind == "double" else [(-b + root) / (2.0 * a), (-b - root) / (2.0 * a)]
        else:
            K, A, B = self.coefficients
            roots, kind = cos_sin_roots(A, B, r2 - K, tolerance * max(1.0, abs(K)))
        pairs = []
        for v in roots:
            ux, uy = self.u_xy(v)
            if math.hypot(ux, uy) <= tolerance:  # the point on axis a (then so is p): θ_a is free
                kind += "+free-a"
                pairs.append((0.0, v))
            else:
                pairs.append((math.atan2(py, px) - math.atan2(uy, ux), v))
        return pairs, kind


def two_link(C_a: np.ndarray, w: np.ndarray, prismatic: bool, tolerance: float) -> TwoLink | None:
    """The two-link problem of axis a, the constant C_a and joint b, or None when it is not planar or has no elbow."""
    if prismatic:
        g = C_a[:3, :3] @ np.array([0.0, 0.0, 1.0])
        if abs(g[2]) > 1e-12 or math.hypot(g[0], g[1]) < 1e-9:
            return None
    elif math.hypot(C_a[0, 2], C_a[1, 2]) > 1e-12:
        return None  # axis b not parallel to axis a
    trial = TwoLink(C_a, np.asarray(w, dtype=float), prismatic, (0.0, 0.0, 0.0))

    def f(v: float) -> float:
        u = trial.u(v)
        return float(u[0] ** 2 + u[1] ** 2)

    if prismatic:  # exactly quadratic: three samples fix it
        c = f(0.0)
        coefficients = ((f(1.0) + f(-1.0)) / 2.0 - c, (f(1.0) - f(-1.0)) / 2.0, c)
    else:  # exactly K + A cos + B sin
        K = (f(0.0) + f(math.pi)) / 2.0
        coefficients = (K, (f(0.0) - f(math.pi)) / 2.0, f(math.pi / 2.0) - K)
        if math.hypot(coefficients[1], coefficients[2]) <= tolerance * max(1.0, K):
            return None  # a zero link: no elbow
    return TwoLink(C_a, trial.w, prismatic, coefficients)


# -- structures with a closed form ------------------------------------------------------------------------
@dataclass(frozen=True)
class SphericalWrist:
    """Six joints, the last three axes meeting at the wrist centre; joints 1–3 an elbow (or a boom) arm."""

    chain: JointChain
    centre_in_tool: np.ndarray  # the wrist centre in the end frame: o_c = T c
    pair: TwoLink  # joints 2 and 3 positioning the wrist centre in the plane of axis 2
    axis2: np.ndarray  # n: the axis of joint 2 in the frame after Z_1 (C_1's z)
    height: float  # h + n·t_1: the fixed coordinate of the wrist centre along axis 2, from the frame after Z_1
    description: str

    @cached_property
    def plan(self) -> WristPlan:
        """Everything the solver needs that depends on the table only, computed once."""
        C = self.chain.constants
        return WristPlan(
            1e-9 * self.chain.length, tuple(self.centre_in_tool.tolist()), _rows(C[0]), tuple(self.axis2.tolist()), _rows(C[1]),
            chain_factors(self.chain), C[6][:3, :3].T.copy(), wrist_terms(C[4][:3, :3], C[5][:3, :3]),
            tuple(C[2][:3, 3].tolist()), None if self.chain.kinds[2] == "R" else tuple(C[2][:3, 2].tolist()),
            (float(C[1][2, 0]), float(C[1][2, 1])))


@dataclass(frozen=True)
class WristPlan:
    """The constants of :func:`_solve_spherical_wrist`, as plain floats where the per-target work is scalar."""

    tolerance: float
    centre_in_tool: tuple[float, float, float]
    base: tuple[tuple[float, ...], ...]  # rows (R | t) of C_0
    axis2: tuple[float, float, float]
    after1: tuple[tuple[float, ...], ...]  # rows of C_1
    arm_factors: ChainFactors  # for R_0^3 C_3 of joints 1–3
    tool_rotation_T: np.ndarray  # R(C_6)ᵀ
    wrist: WristTerms
    elbow_offset: tuple[float, float, float]  # the translation of C_2
    boom_axis: tuple[float, float, float] | None  # C_2 k for a prismatic joint 3
    up: tuple[float, float]  # z1 seen from axis 2's frame (x, y): the third row of C_1's rotation


def _rows(C: np.ndarray) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(row) for row in C[:3].tolist())


@dataclass(frozen=True)
class Planar:
    """Two or three parallel revolute axes, and at most one prismatic joint along them (a lift: the SCARA): the two-link
    problem for the tool point (2R) or the last revolute axis (3R) in the plane ⟂ the axes, the lift from the height.

    The two-link problem is that of the revolute joints alone, the lift at 0 (``constants``: the chain's, the two around
    the lift's Z multiplied): a lift moves every point along the axes, so neither the plane's coordinates nor a rotation
    depend on it.
    """

    chain: JointChain
    centre_in_tool: np.ndarray
    pair: TwoLink
    description: str
    constants: tuple[np.ndarray, ...]  # C_0 … C_m of the revolute joints alone (the chain's own without a lift)
    revolute: tuple[int, ...]  # their indices in the chain (0-based)
    lift: int | None = None  # the prismatic joint's index in the chain
    lift_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)  # its direction u in the base frame (constant: all axes ∥)
    lift_height: float = 0.0  # u · o at the lift's 0 (the same for every θ): d = u · o − this


@dataclass(frozen=True)
class Cartesian:
    """Prismatic joints only, along independent directions: o = o_0 + Σ d_i u_i, one solution (a linear system)."""

    chain: JointChain
    directions: np.ndarray  # 3 × n: u_i, each axis in the base frame (constant: nothing turns)
    origin: np.ndarray  # o_0: the tool's position with every d_i = 0
    description: str


@dataclass(frozen=True)
class ParallelAxes:
    """Six revolute joints, axes 2, 3, 4 parallel (the Universal Robots family): no wrist centre, but

    the point c of axis 6 nearest the wrist keeps a fixed height along axis 2
    (θ1, two roots), axis 6's direction along axis 2 depends on θ5 only (two
    roots, the wrist up and down), axis 2 seen from the tool gives θ6, and
    θ2, θ3 position the point of axis 4 in the plane (elbow up and down), θ4
    closing the rotation about the parallel axes.
    """

    chain: JointChain
    point_in_tool: np.ndarray  # c: the origin of the frame before Z_6 (on axis 6), in the end frame
    pair: TwoLink  # joints 2, 3 positioning the point of axis 4
    axis2: np.ndarray  # n: axis 2 in the frame after Z_1
    height: float  # h + n·t_1 for c
    parallel_sign: float  # σ: axis 4 = σ · axis 2
    description: str

    @cached_property
    def plan(self) -> ParallelPlan:
        """Everything :func:`_solve_parallel_axes` needs that depends on the table only, computed once."""
        C = self.chain.constants
        R4, R5, t5 = C[4][:3, :3], C[5][:3, :3], C[5][:3, 3]
        f, g = R4[2], R5[:, 2]  # C4ᵀ k and C5 k
        F = self.parallel_sign * f
        m = (R5.T @ [0.0, 0.0, F[2]], R5.T @ [F[0], F[1], 0.0], R5.T @ [F[1], -F[0], 0.0])  # C5ᵀ R_z(−θ5) σ f
        w = -R4.T @ C[4][:3, 3]  # inv(C_4) 0
        y = (R5.T @ (np.array([0.0, 0.0, w[2]]) - t5), R5.T @ [w[0], w[1], 0.0], R5.T @ [w[1], -w[0], 0.0])
        return ParallelPlan(
            1e-9 * self.chain.length, tuple(self.point_in_tool.tolist()), _rows(C[0]), tuple(self.axis2.tolist()), self.height,
            self.parallel_sign, tuple(C[6][2, :3].tolist()),
            (float(f[0] * g[0] + f[1] * g[1]), float(f[1] * g[0] - f[0] * g[1]), float(f[2] * g[2])),
            tuple(float(x) for v in m for x in v[:2]), tuple(tuple(row) for row in C[6][:2, :3].tolist()),
            tuple(tuple(v.tolist()) for v in y), tuple(tuple(row) for row in C[6][:3, :3].tolist()), tuple(C[6][:3, 3].tolist()),
            _rows(C[1]), chain_factors(self.chain))


@dataclass(frozen=True)
class ParallelPlan:
    """The constants of :func:`_solve_parallel_axes`, as plain floats."""

    tolerance: float
    point_in_tool: tuple[float, float, float]  # c, on axis 6, in the end frame
    base: tuple[tuple[float, ...], ...]  # rows (R | t) of C_0
    axis2: tuple[float, float, float]  # n
    height: float
    sigma: float
    axis6_in_tool: tuple[float, float, float]  # C6ᵀ k: axis 6 in the end frame
    wrist: tuple[float, float, float]  # θ5's A cos θ5 + B sin θ5 = σ d_z − f_z g_z: (A, B, f_z g_z)
    m_terms: tuple[float, ...]  # C5ᵀ R_z(−θ5) σ f = M0 + c5 M1 + s5 M2: (M0x, M0y, M1x, M1y, M2x, M2y)
    tool_xy: tuple[tuple[float, ...], ...]  # the first two rows of C6's rotation
    y_terms: tuple[tuple[float, ...], ...]  # inv(C_5) R_z(−θ5) inv(C_4) 0 = Y0 + c5 Y1 + s5 Y2
    tool_R: tuple[tuple[float, ...], ...]  # C6's rotation
    tool_t: tuple[float, float, float]  # C6's translation
    after1: tuple[tuple[float, ...], ...]  # rows (R | t) of C_1
    factors: ChainFactors


def closed_form_structure(chain: JointChain | None) -> SphericalWrist | Planar | ParallelAxes | Cartesian | None:
    """The closed-form structure of a joint chain, or None (then only the numeric method applies).

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> [type(closed_form_structure(joint_chain(compile_robot(load_robot(name))))).__name__
    ...  for name in ("puma560", "stanford", "planar-3r", "ur5e", "scara", "cartesian-3p", "panda")]
    ['SphericalWrist', 'SphericalWrist', 'Planar', 'ParallelAxes', 'Planar', 'Cartesian', 'NoneType']
    """
    if chain is None:
        return None
    n, tol = len(chain.kinds), 1e-9 * chain.length
    if n == 6 and chain.kinds[3:] == ("R", "R", "R") and chain.kinds[:2] == ("R", "R"):
        structure = _spherical_wrist(chain, tol)
        if structure is None and chain.kinds[2] == "R":
            structure = _parallel_axes(chain, tol)
        return structure
    if all(k == "P" for k in chain.kinds):
        return _cartesian(chain)
    return _planar(chain, tol)


def _planar(chain: JointChain, tol: float) -> Planar | None:
    """Two or three revolute joints and at most one prismatic joint, every axis parallel to axis 1."""
    C, kinds = chain.constants, chain.kinds
    revolute = tuple(i for i, kind in enumerate(kinds) if kind == "R")
    lifts = [i for i, kind in enumerate(kinds) if kind == "P"]
    if len(revolute) not in (2, 3) or len(lifts) > 1:
        return None
    if any(math.hypot(Ci[0, 2], Ci[1, 2]) > 1e-12 for Ci in C[1:len(kinds)]):
        return None  # an axis not parallel to axis 1 (C_i takes z to ±z)
    lift = lifts[0] if lifts else None
    P = C if lift is None else (*C[:lift], C[lift] @ C[lift + 1], *C[lift + 2:])  # the lift at 0
    m = len(revolute)
    centre_in_tool = np.zeros(3) if m == 2 else _apply(_inverse(P[3]), np.zeros(3))
    pair = two_link(P[1], _apply(P[2], np.zeros(3)), False, tol)
    if pair is None:
        return None
    if lift is None:
        return Planar(chain, centre_in_tool, pair, f"planar {m}R: all axes parallel, a two-link problem (law of cosines)",
                      C, revolute)
    v = np.zeros(len(kinds))  # the revolute joints at 0: turning about parallel axes leaves every later z where it is
    axis = axis_frames(chain, v)[lift][:3, 2]
    height = float(axis @ chain_pose(chain, v)[:3, 3])
    order = "".join(kinds)
    return Planar(chain, centre_in_tool, pair,
                  f"SCARA ({order}): axes parallel, a two-link problem (law of cosines) in the plane, the lift d{lift + 1} "
                  "from the height", P, revolute, lift, tuple(float(x) for x in axis), height)


def _cartesian(chain: JointChain) -> Cartesian | None:
    """Up to three prismatic joints along independent directions (the constants turn nothing that moves)."""
    n = len(chain.kinds)
    if n > 3:
        return None
    v = np.zeros(n)
    origin = chain_pose(chain, v)[:3, 3]
    directions = np.column_stack([frame[:3, 2] for frame in axis_frames(chain, v)])  # each slide's axis
    if np.linalg.svd(directions, compute_uv=False).min() < 1e-9:
        return None  # two axes parallel: the slides do not fix the point
    return Cartesian(chain, directions, origin, f"Cartesian ({n} prismatic joints): o = o_0 + Σ d_i u_i, one solution")


def _spherical_wrist(chain: JointChain, tol: float) -> SphericalWrist | None:
    C = chain.constants
    wrist = [C[3], C[3] @ C[4], C[3] @ C[4] @ C[5]]  # axes 4, 5, 6 in the frame after Z_3 (wrist joints at 0)
    points, dirs = [F[:3, 3] for F in wrist], [F[:3, 2] for F in wrist]
    if min(np.linalg.norm(np.cross(dirs[0], dirs[1])), np.linalg.norm(np.cross(dirs[1], dirs[2]))) < 1e-6:
        return None  # consecutive wrist axes parallel: not a wrist that reaches every orientation
    projectors = [np.eye(3) - np.outer(u, u) for u in dirs]
    centre = np.linalg.solve(sum(projectors), sum(P @ p for P, p in zip(projectors, points)))
    if max(np.linalg.norm(P @ (centre - p)) for P, p in zip(projectors, points)) > tol:
        return None  # the wrist axes do not meet
    centre_in_tool = _apply(_inverse(wrist[2] @ C[6]), centre)
    axis2 = C[1][:3, 2].copy()
    if math.hypot(axis2[0], axis2[1]) < 1e-9:
        return None  # axes 1 and 2 parallel: θ1 does not follow from the height along axis 2
    pair = two_link(C[2], centre, chain.kinds[2] == "P", tol)
    if pair is None:
        return None
    height = float(pair.u(0.0)[2] + axis2 @ C[1][:3, 3])  # h + n·t_1 (u_z is the same for every v3)
    if abs(pair.u(1.0)[2] - pair.u(0.0)[2]) > tol:
        return None  # pragma: no cover - two_link already asked for it
    arm = "a boom (joint 3 prismatic, ⟂ axis 2)" if chain.kinds[2] == "P" else "an elbow (axes 2 ∥ 3)"
    return SphericalWrist(chain, centre_in_tool, pair, axis2, height,
                          f"6 joints, spherical wrist (axes 4, 5, 6 meet), {arm}: kinematic decoupling")


def _parallel_axes(chain: JointChain, tol: float) -> ParallelAxes | None:
    C = chain.constants
    if max(math.hypot(C[2][0, 2], C[2][1, 2]), math.hypot(C[3][0, 2], C[3][1, 2])) > 1e-12:
        return None  # axes 2, 3, 4 not parallel
    axis2 = C[1][:3, 2].copy()
    if math.hypot(axis2[0], axis2[1]) < 1e-9:
        return None
    f, g = C[4][:3, :3].T @ [0.0, 0.0, 1.0], C[5][:3, 2]
    if math.hypot(f[0] * g[0] + f[1] * g[1], f[1] * g[0] - f[0] * g[1]) < 1e-9:
        return None  # θ5 does not turn axis 6 away from the parallel axes
    pair = two_link(C[2], C[3][:3, 3].copy(), False, tol)
    if pair is None:
        return None

    def height(t: np.ndarray) -> float:  # c (axis 6's point) along axis 2, from the frame before Z_2
        T = C[2] @ _rz(t[1]) @ C[3] @ _rz(t[2]) @ C[4] @ _rz(t[3]) @ C[5]
        return float(T[2, 3])

    samples = [height(np.array(t)) for t in ((0.0, 0.0, 0.0, 0.0), (0.0, 0.7, -1.3, 2.1), (0.0, -2.2, 0.4, -0.9))]
    if max(samples) - min(samples) > tol:
        return None  # axis 6's point moves along axis 2 with q2..q5: θ1 is not decoupled
    sign = float(np.sign(C[2][2, 2] * C[3][2, 2]))
    return ParallelAxes(chain, _apply(_inverse(C[6]), np.zeros(3)), pair, axis2, samples[0] + float(axis2 @ C[1][:3, 3]), sign,
                        "6 joints, axes 2, 3, 4 parallel (the Universal Robots family): θ1, θ5, θ6, then a planar two-link problem")


# -- the solvers --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class WristTerms:
    """The constants of :func:`wrist_angles` for one wrist (R4, R5), as plain floats.

    f = R4ᵀ k, g = R5 k; M_33 = fᵀ R_z(θ5) g = a cos θ5 + b sin θ5 + c; the
    direction R4 R_z(θ5) g (its x, y) = v0 + cos θ5 v1 + sin θ5 v2 and
    R5ᵀ R_z(θ5)ᵀ f = w0 + cos θ5 w1 + sin θ5 w2.
    """

    R4: np.ndarray
    R5: np.ndarray
    abc: tuple[float, float, float]
    v: tuple[float, ...]  # v0x, v0y, v1x, v1y, v2x, v2y
    w: tuple[float, ...]
    k: tuple[float, float]  # (R4 k)_x, (R4 k)_y: z5 seen from the frame of axis 4


def wrist_terms(R4: np.ndarray, R5: np.ndarray) -> WristTerms:
    f, g = R4[2], R5[:, 2]  # R4ᵀ k, R5 k
    v = (R4[:, 2] * g[2], R4 @ [g[0], g[1], 0.0], R4 @ [-g[1], g[0], 0.0])
    w = (R5[2] * f[2], R5.T @ [f[0], f[1], 0.0], R5.T @ [f[1], -f[0], 0.0])
    abc = (float(f[0] * g[0] + f[1] * g[1]), float(f[1] * g[0] - f[0] * g[1]), float(f[2] * g[2]))
    return WristTerms(R4, R5, abc, tuple(float(x) for u in v for x in u[:2]), tuple(float(x) for u in w for x in u[:2]),
                      (float(R4[0, 2]), float(R4[1, 2])))


def wrist_angles(M: np.ndarray, R4: np.ndarray, R5: np.ndarray) -> tuple[list[tuple[float, float, float]], bool]:
    """θ4, θ5, θ6 with M = R_z(θ4) R4 R_z(θ5) R5 R_z(θ6) (Euler angles of the wrist), and whether s5 = 0.

    θ5 from M_33 = fᵀ R_z(θ5) g (f = R4ᵀ k, g = R5 k): two roots, the wrist
    flip; θ4 turns R4 R_z(θ5) g onto M k, θ6 turns Mᵀ k onto R5ᵀ R_z(θ5)ᵀ f.
    With axes 4 and 6 aligned only θ4 + θ6 (or θ4 − θ6) is fixed: θ6 = 0.

    >>> R = _rx(-math.pi / 2)[:3, :3]; Rb = _rx(math.pi / 2)[:3, :3]    # the ZYZ wrist of Spong's arm
    >>> M = _rz(0.3)[:3, :3] @ R @ _rz(0.5)[:3, :3] @ Rb @ _rz(0.7)[:3, :3]
    >>> [tuple(round(x, 9) for x in s) for s in wrist_angles(M, R, Rb)[0]][0]
    (0.3, 0.5, 0.7)
    """
    return _wrist_angles(np.asarray(M, dtype=float).ravel().tolist(), wrist_terms(R4, R5))[:2]


def _wrist_angles(M: list[float], terms: WristTerms) -> tuple[list[tuple[float, float, float]], bool, list[float]]:
    """:func:`wrist_angles` with M row-major in a list and the wrist's constants precomputed; also z5·(z4 × z6) per root.

    Seen from the frame R_0^3 C_3 R_z(θ4): z4 = k, z5 = R4 k and z6 = R4 R_z(θ5) g = v, so that
    z5·(z4 × z6) = (R4 k)·(−v_y, v_x, 0), the wrist flip of :func:`_solve_spherical_wrist`'s names.
    """
    a, b, c = terms.abc
    m33 = M[8]
    roots, kind = cos_sin_roots(a, b, m33 - c, 1e-12)
    if kind == "none":  # |M_33| rounded past the reach of R4 R5: the nearest root
        roots = [math.atan2(b, a) + (0.0 if m33 - c > 0 else math.pi)]
    result, aligned, flips = [], False, []
    for t5 in roots:
        vx, vy, flip, t4, t6 = wrist_root(M, terms, t5)
        flips.append(flip)
        if math.hypot(vx, vy) <= ALIGNED:
            aligned = True
            N = np.reshape(M, (3, 3)) @ (terms.R4 @ _rz(t5)[:3, :3] @ terms.R5).T  # = R_z(θ4) with θ6 = 0
            result.append((math.atan2(N[1, 0], N[0, 0]), t5, 0.0))
            continue
        result.append((t4, t5, t6))
    return result, aligned, flips


def wrist_root(M: list[Any], terms: WristTerms, t5: Any, ops: Any = math) -> tuple[Any, Any, Any, Any, Any]:
    """For one θ5 of :func:`wrist_angles` (M row-major): z6 seen from the frame of axis 4, (v_x, v_y); the wrist flip
    z5·(z4 × z6); θ4 and θ6.  Meaningful while (v_x, v_y) ≠ 0 (s5 ≠ 0); ``ops``: math, or symengine."""
    v0x, v0y, v1x, v1y, v2x, v2y = terms.v
    w0x, w0y, w1x, w1y, w2x, w2y = terms.w
    c5, s5 = ops.cos(t5), ops.sin(t5)
    vx, vy = v0x + c5 * v1x + s5 * v2x, v0y + c5 * v1y + s5 * v2y
    t4 = ops.atan2(M[5], M[2]) - ops.atan2(vy, vx)
    t6 = ops.atan2(w0y + c5 * w1y + s5 * w2y, w0x + c5 * w1x + s5 * w2x) - ops.atan2(M[7], M[6])
    return vx, vy, vx * terms.k[1] - vy * terms.k[0], t4, t6


def _shoulder_roots(rows: list[list[float]], in_tool: tuple[float, float, float], base, axis2: tuple[float, float, float],
                    height: float, tol: float) -> tuple[tuple[float, float, float], tuple[float, float, float], Any, str]:
    """θ1 from a point fixed in the end frame (the wrist centre; a UR arm's point on axis 6), in plain floats.

    ``rows`` are T's top three rows: the point in the base frame, then p in C_0's frame, where axis 2's direction
    n turned by θ1 must put it at ``height``: a cos θ1 + b sin θ1 = c (:func:`cos_sin_roots`).
    Returns (the point in the base frame, p, the roots, their kind)."""
    point, p, (a, b, c) = shoulder_equation(rows, in_tool, base, axis2, height)
    roots, kind = cos_sin_roots(a, b, c, tol)
    return point, p, roots, kind


def shoulder_equation(rows: Any, in_tool: tuple[float, float, float], base: Any, axis2: tuple[float, float, float],
                      height: float) -> tuple[tuple[Any, Any, Any], tuple[Any, Any, Any], tuple[Any, Any, Any]]:
    """The point, p and the coefficients (a, b, c) of θ1's equation of :func:`_shoulder_roots`: arithmetic only, on floats
    or on symengine expressions (:mod:`app.numeric.ik_compiled`)."""
    (r00, r01, r02, x), (r10, r11, r12, y), (r20, r21, r22, z) = rows
    cx, cy, cz = in_tool
    point = (r00 * cx + r01 * cy + r02 * cz + x, r10 * cx + r11 * cy + r12 * cz + y, r20 * cx + r21 * cy + r22 * cz + z)
    p = _inverse_apply(base, point)
    n0, n1, n2 = axis2
    return point, p, (n0 * p[0] + n1 * p[1], n0 * p[1] - n1 * p[0], height - n2 * p[2])


def shoulder_turn(plan: WristPlan, c1: Any, s1: Any, p: tuple[Any, Any, Any]) -> tuple[Any, tuple[Any, Any, Any]]:
    """For one θ1 (c1, s1) of a spherical wrist: the shoulder's side value (z1 × z2)·(o_c − o1) ("right" > 0), seen from
    C_0's frame (z1 = k, o1 = 0, z2 = R_z(θ1) n, the wrist centre p), and the wrist centre p1 seen from axis 2's frame."""
    n0, n1, _ = plan.axis2
    side = (c1 * n0 - s1 * n1) * p[1] - (s1 * n0 + c1 * n1) * p[0]
    return side, _inverse_apply(plan.after1, (c1 * p[0] + s1 * p[1], c1 * p[1] - s1 * p[0], p[2]))


def _solve_spherical_wrist(s: SphericalWrist, T: np.ndarray) -> Roots:
    """Decoupling in plain floats (per target only a handful of numbers), the wrist's M for every arm solution in one batch.

    The branch names follow from the same numbers, each seen from a convenient frame, with z_i the axis of joint i and
    o_i a point on it: shoulder "right" when (z1 × z2)·(o_c − o1) > 0, else "left"; elbow "up" when the elbow (axis 3)
    lies on the +z1 side of the shoulder–wrist-centre line in the plane ⟂ z2 (a boom: "forward" when
    (o_c − o3)·z3 > 0); wrist "flip" when z5·(z4 × z6) > 0; "singular" within 1e-12 of 0.  For the PUMA 560 these are
    the l/r, u/d, n/f configurations of Robotics Toolbox's ``ikine_a`` (tests/numeric/test_ik_closed.py).
    """
    plan = s.plan
    tol = plan.tolerance
    centre, p, t1_roots, t1_kind = _shoulder_roots(T[:3].tolist(), plan.centre_in_tool, plan.base, plan.axis2, s.height, tol)
    notes: dict[str, str] = {}
    everywhere: tuple[str, ...] = ()  # the notes of every root
    if t1_kind == "free":
        everywhere = (_note(notes, SHOULDER, "wrist centre on axis 1 (the shoulder singularity): θ1 is free, one representative θ1 = 0 is given"),)
    elif t1_kind == "double":
        everywhere = (_note(notes, SHOULDER, "wrist centre at the shoulder offset's distance from axis 1: the two shoulder solutions coincide"),)
    arms, arm_names, arm_notes = [], [], []
    for t1 in t1_roots:
        side, p1 = shoulder_turn(plan, math.cos(t1), math.sin(t1), p)
        shoulder = _side(side, "right", "left")
        pairs, kind = s.pair.solve(p1, tol)
        these = everywhere
        if kind.startswith("double"):
            these += ((_note(notes, ELBOW, "D = ±1: the elbow is stretched or folded, elbow up and down coincide") if s.chain.kinds[2] == "R"
                       else _note(notes, BOOM, "the boom's two extensions coincide")),)
        if "free-a" in kind:
            these += (_note(notes, AXIS_2, "wrist centre on axis 2: θ2 is free, one representative θ2 = 0 is given"),)
        for t2, v3 in pairs:
            arms.append([t1, t2, v3])
            arm_names.append((shoulder, _arm_side(plan, t2, p1)))
            arm_notes.append(these)
    found: list[list[float]] = []
    names: list[dict[str, str]] = []
    on: list[tuple[str, ...]] = []
    if arms:
        K3C3 = batch_end_poses(plan.arm_factors, np.array(arms))[:, :3, :3]  # R_0^3 C_3 of each arm solution
        Ms = (K3C3.transpose(0, 2, 1) @ (T[:3, :3] @ plan.tool_rotation_T)).reshape(-1, 9).tolist()  # M = (R_0^3 C_3)ᵀ R C_6ᵀ, row-major
        key = "boom" if s.chain.kinds[2] == "P" else "elbow"
        for arm, (shoulder, side), these, M in zip(arms, arm_names, arm_notes, Ms):
            angles, aligned, flips = _wrist_angles(M, plan.wrist)
            if aligned:
                these += (_note(notes, WRIST, "s5 = 0: axes 4 and 6 are aligned, only θ4 ± θ6 is determined; one representative θ6 = 0 is given"),)
            found += [arm + [t4, t5, t6] for t4, t5, t6 in angles]
            names += [{"shoulder": shoulder, key: side, "wrist": _side(flip, "flip", "noflip")} for flip in flips]
            on += [these] * len(angles)
    return found, names, np.array(centre), notes, on


def compiled_solver(structure: Any) -> GeneralPosition | None:
    """The compiled solver of targets in general position of a closed-form structure
    (:func:`app.numeric.ik_compiled.spherical_wrist_kernel`, :func:`~app.numeric.ik_compiled.parallel_axes_kernel`,
    :func:`~app.numeric.ik_compiled.planar_kernel`, :func:`~app.numeric.ik_compiled.cartesian_kernel`), or None: joints
    coupled (G ≠ I, where the kernel's q = v − v_0 does not hold), or a kernel that disagrees with the float solver (a
    guard, never expected).  0.05–0.6 s, most of it holding the GIL in LLVM: the server runs it in a worker process
    (:func:`listen`).
    """
    build = _KERNELS.get(type(structure))
    if build is None or not np.array_equal(structure.chain.G_inverse, np.eye(len(structure.chain.kinds))):
        return None
    kernel = build(structure)
    return kernel if _kernel_agrees(structure, kernel) else None


_builder: Any = None  # the server's: builds compiled_solver(structure) elsewhere, then calls install(kernel, retry)


def listen(builder: Any) -> None:
    """Register ``builder(structure, install)``, called (from any thread, once per compiled model) when a model has been
    asked more than WARM_UP targets; it builds :func:`compiled_solver` of ``structure`` out of this process and calls
    ``install(kernel, retry)`` with the result (None: none; ``retry``: ask again later).  Without one the solver is built
    in the thread that asks (the CLI, scripts, tests)."""
    global _builder
    _builder = builder


def unlisten(builder: Any) -> None:
    """Remove ``builder`` if it is the registered one."""
    if _builder == builder:
        listen(None)


def _request_solver(entry: _Entry) -> None:
    entry.requested = True
    builder = _builder
    if builder is None:
        _install(entry, compiled_solver(entry.structure))
    else:
        builder(entry.structure, partial(_install, entry))


def _install(entry: _Entry, kernel: GeneralPosition | None, retry: bool = False) -> None:
    entry.kernel = kernel
    if kernel is None and retry:
        entry.requested = False  # the workers were busy or stopping: a later target asks again


def _kernel_agrees(s: SphericalWrist | ParallelAxes | Planar | Cartesian, kernel: GeneralPosition, targets: int = 6) -> bool:
    """Does ``kernel`` give the float solver's solutions (joint values to 1e-9) at targets from random configurations?"""
    rng = np.random.default_rng(6)
    n = len(s.chain.kinds)
    for _ in range(targets):
        T = chain_pose(s.chain, rng.uniform(-2.5, 2.5, n) + s.chain.v0)
        ours = _kernel_rows(kernel, T)
        if ours is None:
            continue  # a target near a degenerate set, where the float solver answers
        roots = _SOLVERS[type(s)][0](s, T)[0]  # those that reach T (as _closed_form_solutions keeps them)
        accept = ACCEPT * max(1.0, s.chain.length)
        compared = slice(3, 4) if positions_only(s) else slice(0, 4)  # the columns of T a solution must reach
        theirs = np.array([v for v in roots if np.abs(chain_pose(s.chain, v)[:3, compared] - T[:3, compared]).max() < accept])
        theirs = theirs.reshape(-1, n) - s.chain.v0
        Q = np.array([row[0] for row in ours])
        if len(theirs) != len(Q):
            return False
        d = joint_differences(Q[:, None, :] - theirs[None, :, :], s.chain.shiftable)
        if not (np.abs(d).max(axis=2).min(axis=1) < 1e-9).all():
            return False
    return True


def _kernel_rows(kernel: GeneralPosition, T: np.ndarray) -> list[tuple[list[float], list[float]]] | None:
    """(q, then the values of its branch names and its pose error (Δp, Δφ)) of each solution of T by the compiled
    solver (:class:`app.numeric.ik_compiled.GeneralPosition`), or None: a test that is not a reach test is not
    positive, or no branch has a solution (the float solver then says why)."""
    out = np.empty(kernel.size)
    kernel.function.unsafe_real(np.ascontiguousarray(T[:3].ravel()), out)  # unchecked: the sizes are the kernel's own
    if not (out[:kernel.margins] > 0.0).all():  # a NaN is not positive either
        return None
    block = out[kernel.margins:].reshape(kernel.solutions, kernel.width)
    tests = kernel.tests
    joints = tests + kernel.joints
    if (block[:, :tests] > 0.0).all():  # every branch in general position (the usual case): no test to read in order
        return [(row[tests:joints], row[joints:]) for row in block.tolist()]
    rows = []
    for row in block.tolist():
        for index, value in enumerate(row[:tests]):
            if not value > 0.0:
                if index not in kernel.reach:
                    return None  # near a degenerate set or a tolerance: the float solver decides
                break  # beyond this branch's reach: no such solution
        else:
            rows.append((row[tests:joints], row[joints:]))
    return rows or None


def compiled_solutions(arm: NumericRobot, kernel: GeneralPosition, T: np.ndarray) -> list[IKSolution] | None:
    """The solutions of T (from :func:`check_pose`) by the arm's compiled solver of targets in general position
    (:func:`compiled_solver`), or None: joint limits that leave :func:`_to_joints` a choice, or T near a degenerate set
    or a tolerance (a test not positive), where :func:`float_solutions` decides.

    Where every test passes, each equation's two roots differ by more than 2 acos(1 − 2e-10) ≈ 4e-5 rad (the boom's
    by more than 2e-7), more than SAME, so no two of the solutions are one and none needs merging; no joint is within
    1e-9 of ±π, so q is :func:`_to_joints`'s representative; no side value is within 2e-12 of 0, so no name is
    "singular"."""
    entry = _entry(arm)
    structure, limits = entry.structure, entry.limits
    if not limits.simple:
        return None
    rows = _kernel_rows(kernel, T)
    if rows is None:
        return None
    accept = ACCEPT * max(1.0, structure.chain.length)
    task_rows = arm.task_rows
    low, high = limits.low.tolist(), limits.high.tolist()
    solutions = []
    every_row = task_rows == _ALL_ROWS
    for q, rest in rows:
        error = rest[-6:]  # ‖(Δp, Δφ)[task rows]‖, as _residuals
        residual = math.hypot(*error) if every_row else math.hypot(*[error[r] for r in task_rows])
        if not residual <= accept:
            return None  # never expected: the float solver decides
        solutions.append(IKSolution(tuple(q), _compiled_branch(structure, rest), all(lo <= x <= hi for x, lo, hi in zip(q, low, high)), residual))
    return solutions


def _compiled_branch(structure: Any, values: list[float]) -> dict[str, str]:
    """The branch names of a compiled solution from its name values (every one far from 0: the kernel's tests)."""
    if isinstance(structure, Planar):
        return {"elbow": "up" if values[0] > 0.0 else "down"}
    if isinstance(structure, Cartesian):
        return {}
    shoulder, side, _, flip = values[:4]
    key, names = ("boom", ("forward", "reversed")) if isinstance(structure, SphericalWrist) and structure.plan.boom_axis is not None else ("elbow", ("up", "down"))
    return {"shoulder": "right" if shoulder > 0.0 else "left", key: names[0] if side > 0.0 else names[1],
            "wrist": "flip" if flip > 0.0 else "noflip"}


def _arm_side(plan: WristPlan, t2: float, p1: tuple[float, float, float]) -> str:
    """The elbow (or boom) name of :func:`_solve_spherical_wrist` (:func:`arm_side_value`)."""
    value, size2 = arm_side_value(plan, t2, p1)
    if plan.boom_axis is not None:
        return _side(value, "forward", "reversed")
    return "singular" if size2 < 1e-24 else _side(value / size2, "up", "down")


def arm_side_value(plan: WristPlan, t2: Any, p1: tuple[Any, Any, Any], ops: Any = math) -> tuple[Any, Any]:
    """The elbow's side value and |p1_xy|², from axis 2's frame: o2 = 0, z2 = k, the wrist centre p1, o3 = R_z(θ2) t_2
    (t_2 the translation of C_2), z3 = R_z(θ2) C_2 k and z1 = C_1ᵀ k (the third row of C_1's rotation).

    Elbow: "up" when the elbow lies on the +z1 side of the line from o2 to p1, value / |p1_xy|² the (signed) distance;
    boom: (p1 − o3)·z3 ("forward" > 0) and 1.  ``ops``: math, or symengine."""
    c2, s2 = ops.cos(t2), ops.sin(t2)
    tx, ty, tz = plan.elbow_offset
    ex, ey = c2 * tx - s2 * ty, s2 * tx + c2 * ty
    if plan.boom_axis is not None:
        ax, ay, az = plan.boom_axis
        return (p1[0] - ex) * (c2 * ax - s2 * ay) + (p1[1] - ey) * (s2 * ax + c2 * ay) + (p1[2] - tz) * az, 1.0
    dx, dy = p1[0], p1[1]
    size2 = dx * dx + dy * dy
    along = ex * dx + ey * dy
    up_x, up_y = plan.up
    return (size2 * ex - along * dx) * up_x + (size2 * ey - along * dy) * up_y, size2


def _inverse_apply(frame: tuple[tuple[float, ...], ...], p: tuple[float, float, float]) -> tuple[float, float, float]:
    """C⁻¹ p = Rᵀ (p − t) in plain floats, ``frame`` the rows (R | t) of C."""
    (a, b, c, x), (d, e, f, y), (g, h, i, z) = frame
    u, v, w = p[0] - x, p[1] - y, p[2] - z
    return a * u + d * v + g * w, b * u + e * v + h * w, c * u + f * v + i * w


def _side(x: float, positive: str, negative: str) -> str:
    return positive if x > 1e-12 else negative if x < -1e-12 else "singular"


def _sides(x: np.ndarray, positive: str, negative: str) -> list[str]:
    return [_side(value, positive, negative) for value in x.tolist()]


def _triples(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(a × b)·c row by row for (N, 3) arrays (:func:`triple` on their columns; numpy's general ``cross`` is slow on small arrays)."""
    return triple(a.T, b.T, c.T)


def _dots(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a * b).sum(axis=1)


def _axes(frames: np.ndarray, i: int) -> tuple[np.ndarray, np.ndarray]:
    """o_i, z_i of joint i (1-based) for every solution: the origin and z of the frame just before Z_i."""
    return frames[:, i - 1, :3, 3], frames[:, i - 1, :3, 2]


def _elbow_sides(shoulder: np.ndarray, axis: np.ndarray, elbow: np.ndarray, wrist: np.ndarray, up: np.ndarray) -> list[str]:
    """"up" when the elbow lies on the +up side of the shoulder–wrist line, in the plane ⟂ axis through the shoulder (row by
    row, :func:`elbow_side_value` on the columns)."""
    value, size2 = elbow_side_value(*(tuple(v.T) for v in (shoulder, axis, elbow, wrist, up)))
    with np.errstate(divide="ignore", invalid="ignore"):
        x = value / size2
    return ["singular" if s2 < 1e-24 else _side(v, "up", "down") for s2, v in zip(size2.tolist(), x.tolist())]


def elbow_side_value(shoulder: Any, axis: Any, elbow: Any, wrist: Any, up: Any) -> tuple[Any, Any]:
    """(S x, S) for the elbow's side x of :func:`_elbow_sides`, S = |d|², d the shoulder–wrist line ⟂ axis: arithmetic on
    3-sequences of floats, of numpy columns or of symengine expressions (:mod:`app.numeric.ik_compiled`)."""
    e = [elbow[k] - shoulder[k] for k in range(3)]
    along = e[0] * axis[0] + e[1] * axis[1] + e[2] * axis[2]
    e = [e[k] - along * axis[k] for k in range(3)]
    d = [wrist[k] - shoulder[k] for k in range(3)]
    along = d[0] * axis[0] + d[1] * axis[1] + d[2] * axis[2]
    d = [d[k] - along * axis[k] for k in range(3)]
    size2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    ed = e[0] * d[0] + e[1] * d[1] + e[2] * d[2]
    return sum((size2 * e[k] - ed * d[k]) * up[k] for k in range(3)), size2


def _solve_parallel_axes(s: ParallelAxes, T: np.ndarray) -> Roots:
    """Hawkins' order in plain floats (:class:`ParallelPlan`: every table-only constant once per robot), θ4 of every
    root at the end in one batch: with θ4 = 0 the chain gives the frame B4 before Z_4 and the end pose T0, and
    R = B4 R_z(θ4) W, T0 = B4 W give R_z(θ4) = B4ᵀ R T0ᵀ B4."""
    plan = s.plan
    tol = plan.tolerance
    rows = T[:3].tolist()
    point, _, t1_roots, t1_kind = _shoulder_roots(rows, plan.point_in_tool, plan.base, plan.axis2, plan.height, tol)
    tool = tool_in_base(plan, rows)
    notes: dict[str, str] = {}
    everywhere: tuple[str, ...] = ()
    if t1_kind == "free":
        everywhere = (_note(notes, SHOULDER, "axis 6's wrist point on axis 1 (the shoulder singularity): θ1 is free, one representative θ1 = 0 is given"),)
    elif t1_kind == "double":
        everywhere = (_note(notes, SHOULDER, "axis 6's wrist point at the shoulder offset's distance from axis 1: the two shoulder solutions coincide"),)
    A5, B5, fg = plan.wrist
    on: list[tuple[str, ...]] = []
    found = []
    for t1 in t1_roots:
        c1, s1 = math.cos(t1), math.sin(t1)
        wrist_c, (a2x, a2y) = axis2_seen(plan, rows, tool, c1, s1)
        t5_roots, t5_kind = cos_sin_roots(A5, B5, wrist_c, 1e-12)
        if t5_kind == "none":  # |d_z| rounded past 1: the nearest root
            t5_roots = [math.atan2(B5, A5) + (0.0 if wrist_c > 0 else math.pi)]
        for t5 in t5_roots:
            c5, s5 = math.cos(t5), math.sin(t5)
            mx, my = axis2_before_joint6(plan, c5, s5)
            these = everywhere
            if math.hypot(mx, my) <= ALIGNED or math.hypot(a2x, a2y) <= ALIGNED:
                these += (_note(notes, WRIST, "s5 = 0: axis 6 is parallel to axes 2, 3, 4, θ6 is free; one representative is given "
                                              "(θ6 = 0 unless that puts the point of axis 4 out of the arm's reach)"),)
                t6 = _free_theta6(s.pair, lambda t6, c5=c5, s5=s5, c1=c1, s1=s1: axis4_point(plan, tool, c1, s1, c5, s5, t6), tol)
            else:
                t6 = math.atan2(my, mx) - math.atan2(a2y, a2x)
            pairs, kind = s.pair.solve(axis4_point(plan, tool, c1, s1, c5, s5, t6), tol)
            if kind.startswith("double"):
                these += (_note(notes, ELBOW, "D = ±1: the elbow is stretched or folded, elbow up and down coincide"),)
            if "free-a" in kind:
                these += (_note(notes, AXIS_2, "the point of axis 4 on axis 2: θ2 is free, one representative θ2 = 0 is given"),)
            for t2, t3 in pairs:
                found.append([t1, t2, t3, 0.0, t5, t6])
                on.append(these)
    if found:  # θ4 of every root: R_z(θ4) e1 = B4ᵀ R T0ᵀ B4 e1, with θ4 = 0 in the chain
        frames = batch_axis_frames(plan.factors, np.array(found))
        B4, T0 = frames[:, 3, :3, :3], frames[:, 6, :3, :3]
        y = np.einsum("nji,nj->ni", T0, B4[:, :, 0]) @ T[:3, :3].T
        for row, t4 in zip(found, np.arctan2(_dots(B4[:, :, 1], y), _dots(B4[:, :, 0], y)).tolist()):
            row[3] = t4
    return found, None, np.array(point), notes, on


def tool_in_base(plan: ParallelPlan, rows: Any) -> tuple[Any, Any]:
    """P = R0ᵀ R and p_o = R0ᵀ (o − t0) from T's top rows: a point q of the end frame is P q + p_o in C_0's frame.
    Arithmetic only (floats, or symengine expressions for :mod:`app.numeric.ik_compiled`)."""
    (r00, r01, r02, ox), (r10, r11, r12, oy), (r20, r21, r22, oz) = rows
    (b00, b01, b02, _), (b10, b11, b12, _), (b20, b21, b22, _) = plan.base
    P = tuple(tuple(b0i * r0j + b1i * r1j + b2i * r2j for r0j, r1j, r2j in ((r00, r10, r20), (r01, r11, r21), (r02, r12, r22)))
              for b0i, b1i, b2i in ((b00, b10, b20), (b01, b11, b21), (b02, b12, b22)))
    return P, _inverse_apply(plan.base, (ox, oy, oz))


def axis2_seen(plan: ParallelPlan, rows: Any, tool: tuple[Any, Any], c1: Any, s1: Any) -> tuple[Any, tuple[Any, Any]]:
    """For one θ1 (c1, s1): the right side σ d_z − f_z g_z of θ5's equation A cos θ5 + B sin θ5 = σ d_z − f_z g_z (d_z: axis 6
    along axis 2), and axis 2 seen from the tool, C6 Rᵀ z2 (x, y), that θ6 turns.  Arithmetic only."""
    n0, n1, n2 = plan.axis2
    (b00, b01, b02, _), (b10, b11, b12, _), (b20, b21, b22, _) = plan.base
    (r00, r01, r02, _), (r10, r11, r12, _), (r20, r21, r22, _) = rows
    ax, ay, az = plan.axis6_in_tool
    axis6 = (r00 * ax + r01 * ay + r02 * az, r10 * ax + r11 * ay + r12 * az, r20 * ax + r21 * ay + r22 * az)  # base frame
    u0, u1 = c1 * n0 - s1 * n1, s1 * n0 + c1 * n1  # z2 = R0 R_z(θ1) n, the axis of joint 2
    z2 = (b00 * u0 + b01 * u1 + b02 * n2, b10 * u0 + b11 * u1 + b12 * n2, b20 * u0 + b21 * u1 + b22 * n2)
    dz = z2[0] * axis6[0] + z2[1] * axis6[1] + z2[2] * axis6[2]  # axis 6 along axis 2: σ fᵀ R_z(θ5) g
    v0 = r00 * z2[0] + r10 * z2[1] + r20 * z2[2]  # Rᵀ z2
    v1 = r01 * z2[0] + r11 * z2[1] + r21 * z2[2]
    v2 = r02 * z2[0] + r12 * z2[1] + r22 * z2[2]
    (e00, e01, e02), (e10, e11, e12) = plan.tool_xy
    return plan.sigma * dz - plan.wrist[2], (e00 * v0 + e01 * v1 + e02 * v2, e10 * v0 + e11 * v1 + e12 * v2)


def axis2_before_joint6(plan: ParallelPlan, c5: Any, s5: Any) -> tuple[Any, Any]:
    """Axis 2 seen from the frame before Z_6 for one θ5 (c5, s5): C5ᵀ R_z(−θ5) σ f (x, y).  Arithmetic only."""
    m0x, m0y, m1x, m1y, m2x, m2y = plan.m_terms
    return m0x + c5 * m1x + s5 * m2x, m0y + c5 * m1y + s5 * m2y


def axis4_point(plan: ParallelPlan, tool: tuple[Any, Any], c1: Any, s1: Any, c5: Any, s5: Any, t6: Any, ops: Any = math) -> tuple[Any, Any, Any]:
    """The point of axis 4 seen from the frame of axis 2: inv(C_6) R_z(−θ6) inv(C_5) R_z(−θ5) inv(C_4) 0 in the end
    frame (y = Y0 + c5 Y1 + s5 Y2 before R_z(−θ6)), then in C_0's frame (``tool``: :func:`tool_in_base`), R_z(−θ1),
    inv(C_1).  ``ops``: math, or symengine."""
    P, p_o = tool
    (y00, y01, y02), (y10, y11, y12), (y20, y21, y22) = plan.y_terms
    y0, y1, y2 = y00 + c5 * y10 + s5 * y20, y01 + c5 * y11 + s5 * y21, y02 + c5 * y12 + s5 * y22
    c6, s6 = ops.cos(t6), ops.sin(t6)
    (g00, g01, g02), (g10, g11, g12), (g20, g21, g22) = plan.tool_R
    w0, w1, w2 = c6 * y0 + s6 * y1 - plan.tool_t[0], c6 * y1 - s6 * y0 - plan.tool_t[1], y2 - plan.tool_t[2]
    q0, q1, q2 = g00 * w0 + g10 * w1 + g20 * w2, g01 * w0 + g11 * w1 + g21 * w2, g02 * w0 + g12 * w1 + g22 * w2
    x0, x1, x2 = (P[0][0] * q0 + P[0][1] * q1 + P[0][2] * q2 + p_o[0], P[1][0] * q0 + P[1][1] * q1 + P[1][2] * q2 + p_o[1],
                  P[2][0] * q0 + P[2][1] * q1 + P[2][2] * q2 + p_o[2])
    return _inverse_apply(plan.after1, (c1 * x0 + s1 * x1, c1 * x1 - s1 * x0, x2))


def _free_theta6(pair: TwoLink, point: Any, tolerance: float) -> float:
    """θ6 of a UR-family arm at s5 = 0, where it is free: axis 6 is parallel to axes 2, 3, 4, and turning θ6 moves the
    point of axis 4 on a circle about axis 6's wrist point in their plane, so |p4_xy(θ6)|² = K6 + A6 cos θ6 + B6 sin θ6
    exactly.  θ6 = 0 when it leaves p4 within the two links' reach [K − ρ, K + ρ] (the law of cosines |u(θ3)|² =
    K + A cos θ3 + B sin θ3, ρ = √(A² + B²)); else the root nearest 0 that puts |p4|² in the middle of the part of the
    reach the circle passes through; 0 when it passes through none (then the target is out of reach).
    """
    def reach2(t6: float) -> float:
        p = point(t6)
        return float(p[0] * p[0] + p[1] * p[1])

    K, A, B = pair.coefficients
    rho = math.hypot(A, B)
    at_zero = reach2(0.0)
    if K - rho - tolerance <= at_zero <= K + rho + tolerance:
        return 0.0
    K6 = (at_zero + reach2(math.pi)) / 2.0
    A6, B6 = (at_zero - reach2(math.pi)) / 2.0, reach2(math.pi / 2.0) - K6
    rho6 = math.hypot(A6, B6)
    low, high = max(K - rho, K6 - rho6), min(K + rho, K6 + rho6)
    if low > high:
        return 0.0
    roots, _ = cos_sin_roots(A6, B6, (low + high) / 2.0 - K6, tolerance)
    return min((math.remainder(r, TWO_PI) for r in roots), key=abs, default=0.0)


def _parallel_axes_branches(s: ParallelAxes, frames: np.ndarray, point: np.ndarray) -> list[dict[str, str]]:
    """The names of :func:`_solve_spherical_wrist` from the frames of each solution (:func:`batch_axis_frames`), with
    axis 6's wrist point for the shoulder and axis 4's point for the elbow."""
    (o1, z1), (o2, z2), (o3, _), (o4, z4) = (_axes(frames, i) for i in (1, 2, 3, 4))
    z5, z6 = _axes(frames, 5)[1], _axes(frames, 6)[1]
    shoulder = _sides(_triples(z1, z2, point - o1), "right", "left")
    elbow = _elbow_sides(o2, z2, o3, o4, z1)
    wrist = _sides(_triples(z4, z6, z5), "flip", "noflip")
    return [{"shoulder": a, "elbow": b, "wrist": c} for a, b, c in zip(shoulder, elbow, wrist)]


def _solve_planar(s: Planar, T: np.ndarray) -> Roots:
    C, tol = s.constants, 1e-9 * s.chain.length
    centre = _apply(T, s.centre_in_tool)
    p = _apply(_inverse(C[0]), centre)
    pairs, kind = s.pair.solve(p, tol)
    notes: dict[str, str] = {}
    these: tuple[str, ...] = ()
    a = s.revolute[0] + 1
    if kind.startswith("double"):
        these += (_note(notes, ELBOW, "D = ±1: the elbow is stretched or folded, elbow up and down coincide"),)
    if "free-a" in kind:
        these += (_note(notes, SHOULDER, f"target on axis {a} with the arm folded: θ{a} is free, one representative θ{a} = 0 is given"),)
    lift = None if s.lift is None else float(np.dot(s.lift_axis, T[:3, 3])) - s.lift_height
    found = []
    for t1, t2 in pairs:
        v = [t1, t2]
        if len(s.revolute) == 3:
            K2 = C[0] @ _rz(t1) @ C[1] @ _rz(t2) @ C[2]
            M = K2[:3, :3].T @ T[:3, :3] @ C[3][:3, :3].T
            v.append(math.atan2(M[1, 0], M[0, 0]))
        if lift is not None:
            v.insert(s.lift, lift)
        found.append(v)
    return found, None, centre, notes, [these] * len(found)


def positions_only(s: Any) -> bool:
    """Does the structure place its tool without turning it at will (two revolute joints in a plane, slides)?  Then
    a solution is one that reaches T's position: its residual has no rotation (the arm's task rows are positions)."""
    return isinstance(s, Cartesian) or (isinstance(s, Planar) and len(s.revolute) == 2)


def _solve_cartesian(s: Cartesian, T: np.ndarray) -> Roots:
    """d = the least-squares solution of U d = o − o_0 (exact for three slides; the residual check drops a target off
    the reachable line or plane of fewer)."""
    d = np.linalg.lstsq(s.directions, T[:3, 3] - s.origin, rcond=None)[0]
    return [d.tolist()], [{}], T[:3, 3], {}, [()]


def _planar_branches(s: Planar, frames: np.ndarray, centre: np.ndarray) -> list[dict[str, str]]:
    """elbow "up" when the elbow's axis lies to the left of the line from the first axis to the target point, seen
    down the first axis (the first two revolute joints: joints 1 and 2 unless a lift comes first)."""
    (o1, z1), (o2, _) = _axes(frames, s.revolute[0] + 1), _axes(frames, s.revolute[1] + 1)
    d = centre - o1
    return [{"elbow": side} for side in _sides(_triples(d - _dots(d, z1)[:, None] * z1, o2 - o1, z1), "up", "down")]


# -- from motion values to joint values, and the result -----------------------------------------------------
@dataclass(frozen=True)
class ChainFactors:
    """Z_i(v) C_i = w0 P0_i + w1 P1_i + P2_i, so that N poses are a few array operations and n batched products.

    Revolute: Rot_z(v) = cos v diag(1, 1, 0, 0) + sin v [e2 e1ᵀ − e1 e2ᵀ] + diag(0, 0, 1, 1), (w0, w1) = (cos v, sin v);
    prismatic: Trans_z(d) = d e3 e4ᵀ + I, (w0, w1) = (d, 0).  C_0 is folded into joint 1's factors.
    """

    first: np.ndarray  # C_0, the frame before Z_1
    P0: np.ndarray  # (n, 4, 4)
    P1: np.ndarray
    P2: np.ndarray
    revolute: np.ndarray  # (n,) bool
    G_inverse_T: np.ndarray  # (G⁻¹)ᵀ: Q = (V − v_0) (G⁻¹)ᵀ row by row
    G_T: np.ndarray
    shiftable: np.ndarray  # (n,) bool
    v0: np.ndarray
    direct: bool  # G = I and v_0 = 0: the motion values are the joint values
    all_revolute: bool  # the flags of the arrays above as plain bools (numpy's all/any cost more than the work they guard)
    any_shiftable: bool
    all_shiftable: bool


def chain_factors(chain: JointChain) -> ChainFactors:
    cos_part, sin_part, rest = np.diag([1.0, 1.0, 0.0, 0.0]), np.zeros((4, 4)), np.diag([0.0, 0.0, 1.0, 1.0])
    sin_part[0, 1], sin_part[1, 0] = -1.0, 1.0
    slide = np.zeros((4, 4))
    slide[2, 3] = 1.0
    P0, P1, P2 = [], [], []
    for i, (kind, C) in enumerate(zip(chain.kinds, chain.constants[1:])):
        before = chain.constants[0] if i == 0 else np.eye(4)
        if kind == "R":
            parts = (cos_part, sin_part, rest)
        else:
            parts = (slide, np.zeros((4, 4)), np.eye(4))
        for store, part in zip((P0, P1, P2), parts):
            store.append(before @ part @ C)
    G_inverse = chain.G_inverse
    return ChainFactors(chain.constants[0], np.array(P0), np.array(P1), np.array(P2), np.array([k == "R" for k in chain.kinds]),
                        G_inverse.T.copy(), np.linalg.inv(G_inverse).T.copy(), np.array(chain.shiftable), chain.v0,
                        bool(np.array_equal(G_inverse, np.eye(len(chain.kinds))) and not chain.v0.any()),
                        all(k == "R" for k in chain.kinds), any(chain.shiftable), all(chain.shiftable))


def batch_axis_frames(factors: ChainFactors, V: np.ndarray) -> np.ndarray:
    """(N, n + 1, 4, 4): for N rows of motion values, the frame just before each Z_i (z = joint i's axis), then T0^n.

    Rows of m < n values give the first m frames and C_0 Z_1 C_1 ⋯ Z_m C_m.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> chain = joint_chain(compile_robot(load_robot("puma560")))
    >>> v = np.array([[0.3, -0.4, 0.5, 0.6, 0.7, 0.8]])
    >>> bool(np.allclose(batch_axis_frames(chain_factors(chain), v)[0], axis_frames(chain, v[0]) + [chain_pose(chain, v[0])]))
    True
    """
    F = _factor_matrices(factors, V)
    N, n = V.shape
    frames = np.empty((N, n + 1, 4, 4))
    frames[:, 0] = factors.first
    T = frames[:, 1] = F[:, 0]
    for i in range(1, n):
        T = frames[:, i + 1] = T @ F[:, i]
    return frames


def batch_end_poses(factors: ChainFactors, V: np.ndarray) -> np.ndarray:
    """(N, 4, 4): T0^n for N rows of motion values (the last of :func:`batch_axis_frames`, without the others)."""
    F = _factor_matrices(factors, V)
    T = F[:, 0]
    for i in range(1, V.shape[1]):
        T = T @ F[:, i]
    return T


def _factor_matrices(factors: ChainFactors, V: np.ndarray) -> np.ndarray:
    """(N, n, 4, 4): Z_i(v_i) C_i (C_0 Z_1 C_1 for the first) for the first n = V.shape[1] joints."""
    n = V.shape[1]  # all joints, or the arm of a wrist-partitioned solver
    P0, P1, P2 = (factors.P0, factors.P1, factors.P2) if n == len(factors.P0) else (factors.P0[:n], factors.P1[:n], factors.P2[:n])
    if factors.all_revolute:
        W0, W1 = np.cos(V), np.sin(V)
    else:
        revolute = factors.revolute[:n]
        W0, W1 = np.where(revolute, np.cos(V), V), np.where(revolute, np.sin(V), 0.0)
    return W0[:, :, None, None] * P0 + W1[:, :, None, None] * P1 + P2


@dataclass(frozen=True)
class Limits:
    """A robot's joint limits, widened by 1e-12, and what they leave :func:`_to_joints` to choose.

    A joint whose limits lie within (−π, π) admits no representative but base (|base + 2πk| ≥ π for k ≠ 0); one whose
    limits contain [−π, π] admits base, of least |·| but for base = π, where −π = π − 2π comes first (a tie).  When every
    joint that may turn by 2π is one of these, the choice is ``simple``.
    """

    low: np.ndarray
    high: np.ndarray
    simple: bool
    ties: np.ndarray  # (n,) bool: the joints with limits containing [−π, π]
    any_ties: bool


def limits_of(model: Compiled, shiftable: tuple[bool, ...]) -> Limits:
    lower, upper = np.array(model.limits, dtype=float).reshape(-1, 2).T
    low, high = lower - 1e-12, upper + 1e-12
    narrow, wide = (low > -math.pi) & (high < math.pi), (low <= -math.pi) & (high >= math.pi)
    turning = np.array(shiftable, dtype=bool)
    return Limits(low, high, bool((narrow | wide | ~turning).all()), wide & turning, bool((wide & turning).any()))


def _to_joints(factors: ChainFactors, V: np.ndarray, limits: Limits) -> np.ndarray:
    """Q = G⁻¹ (v − v_0) row by row, each joint that may turn by 2π put at its representative within limits nearest 0.

    The representatives are base + 2πk, k = −2 … 2, base = q mod 2π in
    [−π, π]; among those within the limits the one of least |·| (the first of equals), else base.
    """
    if not factors.all_shiftable and not factors.direct:
        V = _turn_motions(factors, V, limits)
    Q = V if factors.direct else (V - factors.v0) @ factors.G_inverse_T
    if not factors.any_shiftable:
        return Q
    base = Q - TWO_PI * np.round(Q / TWO_PI)  # math.remainder(q, 2π), but for the rounding of q / 2π:
    near = np.abs(base) > math.pi - 1e-9
    if near.any():  # near ±π that rounding decides the sign, so ask math.remainder
        for i, j in np.argwhere(near).tolist():
            base[i, j] = math.remainder(Q[i, j], TWO_PI)
    if limits.simple:  # no joint's limits leave a choice (:class:`Limits`): base, but for the ties
        chosen = base if not limits.any_ties else np.where(limits.ties & (base == math.pi), -math.pi, base)
        return chosen if factors.all_shiftable else np.where(factors.shiftable, chosen, Q)
    candidates = base[:, :, None] + _TURNS
    inside = (candidates >= limits.low[:, None]) & (candidates <= limits.high[:, None])
    pick = np.where(inside, np.abs(candidates), np.inf).argmin(axis=2)
    chosen = np.where(inside.any(axis=2), base + _TURNS[pick], base)
    return chosen if factors.all_shiftable else np.where(factors.shiftable, chosen, Q)


_TURNS = TWO_PI * np.arange(-2.0, 3.0)


def _turn_motions(factors: ChainFactors, V: np.ndarray, limits: Limits) -> np.ndarray:
    """V with revolute motions turned by 2πk (k = −2 … 2: the same pose) so that the joints that cannot turn by 2π
    themselves land within their limits, nearest 0 (Σ |q_j| over them); unchanged where no choice does.

    Such a joint drives a motion by a non-integer factor or a slide (a gear ratio θ1 = q1/2, a ball screw
    d3 = q3 + 0.02 q4): q_j + 2π is another pose, so its value follows from V, and V's angles only modulo 2π.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> model = compile_robot(load_robot({"name": "geared", "convention": "standard", "parameters": {}, "joints": [
    ...     {"type": "R", "q": "q1", "a": "0.5", "alpha": "0", "d": "0", "theta": "q1/2 + 3", "limits": [-3.1, 3.1]}]}))
    >>> chain = joint_chain(model)   # θ1 = 4.45 (q1 = 2.9) is 4.45 − 2π as an angle: q1 = −9.67 unless θ1 turns by 2π
    >>> _turn_motions(chain_factors(chain), np.array([[4.45 - 2 * np.pi]]), limits_of(model, chain.shiftable)).round(4).tolist()
    [[4.45]]
    """
    fixed = ~factors.shiftable
    G_inverse = factors.G_inverse_T.T
    feeding = np.flatnonzero(factors.revolute & (G_inverse[fixed] != 0.0).any(axis=0))
    if not 0 < len(feeding) <= 3:
        return V
    shifts = np.zeros((5 ** len(feeding), len(factors.revolute)))
    shifts[:, feeding] = TWO_PI * np.array(list(itertools.product(range(-2, 3), repeat=len(feeding))), dtype=float)
    Q = ((V[:, None, :] + shifts[None]) - factors.v0) @ factors.G_inverse_T  # (roots, choices, joints)
    q = Q[:, :, fixed]
    inside = ((q >= limits.low[fixed]) & (q <= limits.high[fixed])).all(axis=2)
    cost = np.where(inside, np.abs(q).sum(axis=2), np.inf)
    best = cost.argmin(axis=1)
    found = np.isfinite(cost[np.arange(len(V)), best])
    return V + np.where(found[:, None], shifts[best], 0.0)


def _residuals(ends: np.ndarray, T: np.ndarray, task_rows: tuple[int, ...]) -> np.ndarray:
    """‖pose_error(T0^n, T)[task rows]‖ for each of N poses (:func:`app.numeric.ik.pose_error`, row by row)."""
    dp = T[:3, 3] - ends[:, :3, 3]
    if max(task_rows) < 3:  # positions only (a planar 2R): no rotation to measure
        rows = dp[:, list(task_rows)]
        return np.sqrt(_dots(rows, rows))
    R = T[:3, :3] @ ends[:, :3, :3].transpose(0, 2, 1)
    axis = (R - R.transpose(0, 2, 1))[:, [2, 0, 1], [1, 2, 0]]  # (R32 − R23, R13 − R31, R21 − R12) = 2 sin θ · u
    axis2 = _dots(axis, axis)
    sin_angle = 0.5 * np.sqrt(axis2)
    angle = np.arctan2(sin_angle, (np.trace(R, axis1=1, axis2=2) - 1.0) / 2.0)
    small = angle < 1e-9
    if task_rows == _ALL_ROWS and small.all():  # every root a solution: first order, R ≈ I + [φ]×, Δφ = axis / 2
        return np.sqrt(_dots(dp, dp) + 0.25 * axis2)
    error = np.empty((len(ends), 6))
    error[:, :3] = dp
    if small.all():
        error[:, 3:] = 0.5 * axis
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            error[:, 3:] = np.where(small[:, None], 0.5 * axis, angle[:, None] * axis / (2.0 * sin_angle)[:, None])
        for i in np.flatnonzero(math.pi - angle < 1e-6).tolist():  # near a half turn: the careful formula
            error[i, 3:] = rotation_vector(R[i])
    rows = error if task_rows == _ALL_ROWS else error[:, list(task_rows)]
    return np.sqrt(_dots(rows, rows))


_ALL_ROWS = (0, 1, 2, 3, 4, 5)


def joint_differences(d: np.ndarray, shiftable: Any) -> np.ndarray:
    """Differences of joint values, those of the joints that may turn by 2π (``shiftable``; None: all) modulo 2π in
    [−π, π): how far apart two solutions are.

    >>> joint_differences(np.array([6.0, 6.0]), [True, False]).round(4).tolist()
    [-0.2832, 6.0]
    """
    wrapped = np.remainder(d + math.pi, TWO_PI) - math.pi
    return wrapped if shiftable is None else np.where(shiftable, wrapped, d)


def joint_distances(Q: np.ndarray, shiftable: Any) -> np.ndarray:
    """(N, N): max_k |Q_ik − Q_jk| for every pair of rows (:func:`joint_differences`)."""
    return np.abs(joint_differences(Q[:, None, :] - Q[None, :, :], shiftable)).max(axis=2)


def _duplicates(Q: np.ndarray, shiftable: np.ndarray | None) -> list[list[bool]]:
    """close[i][j]: rows i and j are one solution (every joint within SAME, angles of shiftable joints modulo 2π; None: all)."""
    return (joint_distances(Q, shiftable) < SAME).tolist()


_KERNELS: dict[type, Any] = {SphericalWrist: spherical_wrist_kernel, ParallelAxes: parallel_axes_kernel, Planar: planar_kernel,
                             Cartesian: cartesian_kernel}
_SOLVERS: dict[type, tuple[Any, Any]] = {  # (the float solver, the namer of the solutions' frames when it gives no names)
    SphericalWrist: (_solve_spherical_wrist, None),
    ParallelAxes: (_solve_parallel_axes, _parallel_axes_branches),
    Planar: (_solve_planar, _planar_branches),
    Cartesian: (_solve_cartesian, None),
}


@dataclass
class _Entry:
    """What a compiled model's inverse kinematics needs, built once per model."""

    model: weakref.ref
    structure: SphericalWrist | ParallelAxes | Planar | Cartesian | None
    factors: ChainFactors | None  # the structure's chain factors
    limits: Limits | None
    targets: int = 0  # targets asked of this model: its compiled solver is asked for after WARM_UP of them
    requested: bool = False
    kernel: GeneralPosition | None = None  # the compiled solver, once built (:func:`_request_solver`)


_STRUCTURES: dict[int, _Entry] = {}


def _entry(arm: NumericRobot) -> _Entry:
    """The :class:`_Entry` of the robot's compiled model (found by identity, dropped with the model)."""
    model = arm.compiled
    entry = _STRUCTURES.get(id(model))
    if entry is not None and entry.model() is model:
        return entry
    structure = closed_form_structure(joint_chain(model))
    key = id(model)
    entry = _Entry(weakref.ref(model, lambda _ref, key=key, table=_STRUCTURES: table.pop(key, None)), structure,
                   None if structure is None else chain_factors(structure.chain),
                   None if structure is None else limits_of(model, structure.chain.shiftable))
    _STRUCTURES[key] = entry
    return entry


def structure_of(arm: NumericRobot) -> SphericalWrist | ParallelAxes | Planar | Cartesian | None:
    """The closed-form structure of a compiled robot, found once per compiled model."""
    return _entry(arm).structure


def check_pose(T: Any) -> np.ndarray:
    """T as a 4 × 4 float array with a rotation block and last row (0, 0, 0, 1), or a ValueError saying what is wrong.

    >>> check_pose(np.eye(4)).shape
    (4, 4)
    >>> check_pose(np.diag([2.0, 1.0, 1.0, 1.0]))
    Traceback (most recent call last):
    ...
    ValueError: T's rotation block is not a rotation (‖RᵀR − I‖ = 3, det R = 2)
    """
    try:
        array = np.array(T, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("T must be a 4 × 4 matrix of numbers") from None
    if array.shape != (4, 4):
        raise ValueError(f"T must be a 4 × 4 matrix, got shape {array.shape}")
    values = array.ravel().tolist()  # plain floats: sixteen numbers are checked faster than numpy calls
    if not all(map(math.isfinite, values)):
        raise ValueError("T must contain only finite numbers")
    if max(abs(values[3]), abs(values[7]), abs(values[11])) > MAX_REACH:
        raise ValueError(f"T's position must be within {MAX_REACH:g} of the base (a robot arm's reach)")
    if max(abs(values[12]), abs(values[13]), abs(values[14]), abs(values[15] - 1.0)) > 1e-9:
        raise ValueError("T's last row must be 0 0 0 1")
    R = (values[0:3], values[4:7], values[8:11])
    (a, b, c), (d, e, f), (g, h, i) = R
    diagonal = (a * a + d * d + g * g - 1.0, b * b + e * e + h * h - 1.0, c * c + f * f + i * i - 1.0)  # RᵀR − I
    across = (a * b + d * e + g * h, a * c + d * f + g * i, b * c + e * f + h * i)
    off = math.sqrt(sum(x * x for x in diagonal) + 2.0 * sum(x * x for x in across))
    det = _det(R)
    if off > 1e-6 or abs(det - 1.0) > 1e-6:
        raise ValueError(f"T's rotation block is not a rotation (‖RᵀR − I‖ = {off:.3g}, det R = {det:.3g})")
    array[:3, :3] = nearest_rotation(R)  # rounding in the input does not become a residual
    return array


def _det(R: Any) -> float:
    (a, b, c), (d, e, f), (g, h, i) = R
    return a * (e * i - f * h) + b * (f * g - d * i) + c * (d * h - e * g)


def nearest_rotation(R: Any) -> list[list[float]]:
    """The rotation nearest R (the polar factor U Vᵀ of R = U Σ Vᵀ), for R within 1e-6 of one (‖RᵀR − I‖ ≤ 1e-6, det > 0).

    Newton's iteration for the polar decomposition, X ← (X + X⁻ᵀ)/2 with X⁻ᵀ = cof X / det X (the rows of cof X the
    cross products of the other two rows of X), keeps U Vᵀ and takes each singular value 1 + ε to 1 + ε²/2: two steps
    reach rounding from 1e-6.

    >>> R = nearest_rotation([[1.0, 1e-7, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    >>> U, _, Vt = np.linalg.svd([[1.0, 1e-7, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    >>> float(np.abs(np.array(R) - U @ Vt).max()) < 1e-15
    True
    """
    (a, b, c), (d, e, f), (g, h, i) = R
    for _ in range(2):
        A, B, C = e * i - f * h, f * g - d * i, d * h - e * g  # row 2 × row 3
        D, E, F = h * c - i * b, i * a - g * c, g * b - h * a  # row 3 × row 1
        G, H, I = b * f - c * e, c * d - a * f, a * e - b * d  # row 1 × row 2
        k = 0.5 / (a * A + b * B + c * C)
        a, b, c, d, e, f, g, h, i = (0.5 * a + k * A, 0.5 * b + k * B, 0.5 * c + k * C, 0.5 * d + k * D, 0.5 * e + k * E,
                                     0.5 * f + k * F, 0.5 * g + k * G, 0.5 * h + k * H, 0.5 * i + k * I)
    return [[a, b, c], [d, e, f], [g, h, i]]


def inverse_kinematics(arm: NumericRobot, T: Any, hint: Any = None) -> IKResult:
    """Every solution q of T0^n(q) = T: in closed form when the structure allows, else numerically.

    ``hint`` (a configuration) is the first seed of the numeric method.  The
    solutions are sorted by branch names, then by q.
    """
    T = check_pose(T)
    entry = _entry(arm)
    structure = entry.structure
    if structure is None:
        return numeric_inverse_kinematics(arm, T, hint)
    entry.targets += 1
    if entry.targets > WARM_UP and not entry.requested:
        _request_solver(entry)
    solutions = None if entry.kernel is None else compiled_solutions(arm, entry.kernel, T)
    notes: dict[str, str] = {}
    if solutions is None:
        solutions, notes = float_solutions(arm, structure, T)
    solutions.sort(key=lambda s: (tuple(sorted(s.branch.items())), s.q))
    if not notes:
        return IKResult(tuple(solutions), "closed-form", structure.description)
    ordered = tuple(sorted(notes))
    return IKResult(tuple(solutions), "closed-form", structure.description, ordered, tuple(notes[note] for note in ordered))


def float_solutions(arm: NumericRobot, structure: Any, T: np.ndarray) -> tuple[list[IKSolution], dict[str, str]]:
    """The closed-form solutions of T by the structure's float solver, and the degenerate notes (note → case)."""
    solver, namer = _SOLVERS[type(structure)]
    found, names, point, notes, on = solver(structure, T)
    solutions = _closed_form_solutions(arm, structure, found, T, names if names is not None else (lambda frames: namer(structure, frames, point)), on)
    if not solutions:
        _note(notes, UNREACHABLE, "unreachable: no configuration reaches this pose")
    return solutions, notes


def _closed_form_solutions(arm: NumericRobot, structure: Any, found: list[list[float]], T: np.ndarray,
                           names: list[dict[str, str]] | Any, on: list[tuple[str, ...]]) -> list[IKSolution]:
    """The roots as solutions: joint values, one batched forward kinematics for the residuals, duplicates dropped.

    ``names``: the branch names of the roots, or a function giving them from :func:`batch_axis_frames` of the solutions;
    ``on``: the degenerate notes of each root (a duplicate's go to the solution it duplicates).
    """
    if not found:
        return []
    chain = structure.chain
    entry = _entry(arm)
    factors, limits = entry.factors, entry.limits
    low, high = limits.low, limits.high
    Q = _to_joints(factors, np.array(found, dtype=float), limits)
    V = Q if factors.direct else Q @ factors.G_T + chain.v0  # forward kinematics of the joint values themselves
    frames = batch_axis_frames(factors, V) if callable(names) else None
    residuals = _residuals(batch_end_poses(factors, V) if frames is None else frames[:, -1], T, arm.task_rows)
    within = ((Q >= low) & (Q <= high)).all(axis=1).tolist()
    accept = ACCEPT * max(1.0, chain.length)
    good = (residuals <= accept).tolist()  # a root not finite has no finite residual
    close = _duplicates(Q, None if factors.all_shiftable else factors.shiftable)
    kept: list[int] = []
    notes = on if any(on) else None  # the notes of each kept root, a duplicate's added (None: no root has any)
    for i, ok in enumerate(good):
        if not ok:
            continue
        same = next((j for j in kept if close[i][j]), None)
        if same is None:
            kept.append(i)
        elif notes is not None and on[i]:
            notes[same] = tuple(sorted(set(notes[same] + on[i])))
    branches = names(frames[kept]) if frames is not None else [names[i] for i in kept]
    rows, values = Q.tolist(), residuals.tolist()
    if notes is None:
        return [IKSolution(tuple(rows[i]), branch, within[i], values[i]) for i, branch in zip(kept, branches)]
    return [IKSolution(tuple(rows[i]), branch, within[i], values[i], tuple(sorted(notes[i]))) for i, branch in zip(kept, branches)]


def _residual(arm: NumericRobot, q: np.ndarray, T: np.ndarray) -> float:
    error = pose_error(arm.end_pose(q.tolist()), T)[list(arm.task_rows)]
    return float(np.linalg.norm(error))


def _within(arm: NumericRobot, q: np.ndarray) -> bool:
    lower, upper = np.array(arm.limits).T
    return bool(np.all(q >= lower - 1e-12) and np.all(q <= upper + 1e-12))


def _already(q: np.ndarray, solutions: list[IKSolution], shiftable: tuple[bool, ...]) -> bool:
    """Is q one of ``solutions`` (every joint within SAME, angles of shiftable joints modulo 2π)?"""
    if not solutions:
        return False
    d = joint_differences(np.array([s.q for s in solutions]) - q, shiftable)
    return bool(np.min(np.max(np.abs(d), axis=1)) < SAME)


def _descend(arm: NumericRobot, q: np.ndarray, T: np.ndarray) -> np.ndarray | None:
    """Damped steps from q toward T, almost undamped (Newton) once close; None when the run stalls far away."""
    small, residual = 0, math.inf
    for iteration in range(NUMERIC_ITERATIONS):
        step = ik_step(arm, q, T, DAMPING if residual > 1e-3 else 1e-6)
        q, residual = step.q, step.residual
        small = small + 1 if residual < 1e-12 else 0
        if small == 2:  # the residual is a linear prediction: one more step confirms it (and polishes q)
            break
        if iteration >= 30 and residual > 1e-2:
            return None  # stuck (a limit, a singularity) far from the target: another seed will do better
    return q if np.all(np.isfinite(q)) else None


def numeric_inverse_kinematics(arm: NumericRobot, T: np.ndarray, hint: Any = None, seeds: int = NUMERIC_SEEDS) -> IKResult:
    """Damped least squares (:func:`app.numeric.ik.solve_toward`) from ``seeds`` starting points, duplicates merged.

    The seeds are the hint (if any), then fixed pseudo-random points within the
    limits (revolute joints within ±π of the middle), so one target always gives
    the same answer.  Only converged runs count (residual below 1e-9 of the
    dimensionless error); the steps keep q within the limits.

    >>> from app.model import load_robot
    >>> from app.numeric.numeric_robot import NumericRobot
    >>> arm = NumericRobot.from_robot(load_robot("scara"))
    >>> result = numeric_inverse_kinematics(arm, arm.end_pose([0.4, 1.0, 0.1, 0.2]))
    >>> result.method, len(result.solutions) >= 1, all(s.residual < 1e-9 for s in result.solutions)
    ('numeric', True, True)
    """
    T = check_pose(T)
    rng = np.random.default_rng(17)
    lower, upper = np.array(arm.limits).T
    middle, half = (lower + upper) / 2.0, (upper - lower) / 2.0
    span = np.where(np.array(arm.joint_types) == "R", np.minimum(half, math.pi), half)
    starts = [] if hint is None else [np.clip(np.array(check_vector(hint, arm.n, "q")), lower, upper)]
    starts += [middle + span * rng.uniform(-1.0, 1.0, arm.n) for _ in range(seeds)]
    shiftable = tuple(kind == "R" for kind in arm.joint_types)
    solutions: list[IKSolution] = []
    accept = 1e-10 * max(1.0, arm.characteristic_length(middle.tolist()))
    for start in starts:
        q = _descend(arm, start, T)
        if q is None or not _residual(arm, q, T) < accept:
            continue
        if _already(q, solutions, shiftable):
            continue
        solutions.append(IKSolution(tuple(float(x) for x in q), {}, _within(arm, q), _residual(arm, q, T)))
    notes = () if solutions else ("no seed converged: the pose may be out of reach",)
    return IKResult(tuple(solutions), "numeric", "no closed form for this structure: damped least squares from many seeds", notes,
                    (UNREACHABLE,) * len(notes))


def nearest_solutions(Q: Any, revolute: Any) -> list[tuple[int, float] | None]:
    """For each solution (row of Q), the nearest other one and the distance max_k |q_k − q'_k| (revolute joints
    modulo 2π); None when there is no other.

    As the target nears a singular set, solutions merge pairwise and this distance goes to 0: elbow up and down as
    D → ±1 (the law of cosines, Spong §5.3), the wrist and its flip as s5 → 0, shoulder left and right as the wrist
    centre nears z0.

    >>> [(j, round(d, 12)) for j, d in nearest_solutions([[0.0, 0.1], [0.0, -0.1], [3.0, 0.0]], [True, True])]
    [(1, 0.2), (0, 0.2), (0, 3.0)]
    >>> nearest_solutions([[3.1, 0.0], [-3.1, 0.0]], [True, False])[0][1] < 0.1  # 3.1 and −3.1 rad: 0.08 apart
    True
    """
    if len(Q) < 2:
        return [None] * len(Q)
    d = joint_distances(np.asarray(Q, dtype=float), np.asarray(revolute, dtype=bool))
    np.fill_diagonal(d, np.inf)
    nearest = d.argmin(axis=1)
    return [(int(j), float(d[i, j])) for i, j in enumerate(nearest)]


def inverse_kinematics_answer(arm: NumericRobot, T: Any = None, q: Any = None, sets: SingularSets | None = None,
                              unavailable: str | None = None) -> dict[str, Any]:
    """The answer of ``POST /api/ik`` and ``dhlab ik`` (docs/contract.md, 'Inverse kinematics'), plain JSON types.

    Exactly one of ``T`` (the target pose) and ``q`` (a configuration whose
    pose is the target; also the numeric method's first seed) is given.
    ``sets``: the singular sets of the kinematics derivation, which ``degenerate_sets`` ties each degenerate case to
    (:mod:`app.numeric.ik_sets`); without them ``unavailable`` says why.

    >>> from app.model import load_robot
    >>> from app.numeric.numeric_robot import NumericRobot
    >>> answer = inverse_kinematics_answer(NumericRobot.from_robot(load_robot("planar-2r")), q=[0.3, 1.2])
    >>> answer["method"], [s["branch"]["elbow"] for s in answer["solutions"]]
    ('closed-form', ['down', 'up'])
    """
    if (T is None) == (q is None):
        raise ValueError("give exactly one of T (the target pose) and q (a configuration whose pose is the target)")
    if q is not None:
        q = check_vector(q, arm.n, "q")
        T = arm.end_pose(q)
    result = inverse_kinematics(arm, T, hint=q)
    answer = {
        "T": check_pose(T).tolist(),
        "method": result.method,
        "structure": result.structure,
        "degenerate": list(result.degenerate),
        "degenerate_sets": [],
        "solutions": [{"q": list(s.q), "branch": dict(s.branch), "within_limits": s.within_limits, "residual": s.residual}
                      for s in result.solutions],
    }
    revolute = [kind == "R" for kind in arm.joint_types]
    for solution, near in zip(answer["solutions"], nearest_solutions([s.q for s in result.solutions], revolute)):
        solution["nearest"] = None if near is None else {"solution": near[0], "distance": near[1], "merging": near[1] < MERGING}
    if result.degenerate:
        from app.numeric.ik_sets import NOT_CONSULTED, name_degenerate

        answer["degenerate_sets"] = name_degenerate(arm, result, sets, unavailable or NOT_CONSULTED)
    return answer
