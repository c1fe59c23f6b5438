"""How close a configuration is to a singularity: singular values, rank, manipulability, condition number.

Which rows of J count
---------------------
Rows of J that are identically zero over the robot's motion (z, ω_x, ω_y of
a planar arm; ω of a Cartesian robot) are dropped: they are found once per
robot by evaluating J at a few random configurations within the joint limits.
Of the remaining *rows in use* the *task rows* are chosen as in
:mod:`app.symbolic.singularity`: the rows in use when there are n of them,
else the position rows in use when there are n of those (the planar 2R arm:
x, y, whose determinant is l1 l2 sin q2), else all rows in use.

Definitions (J_t = the task rows of J, k = min(rows, n))
-------------------------------------------------------
* ``singular_values``: the k singular values σ_1 ≥ … ≥ σ_k of J_t, in the
  units of J (m/rad, 1/rad, 1);
* ``manipulability`` (Yoshikawa): σ_1 ⋯ σ_k, i.e. √det(J_t J_tᵀ) when
  J_t has at most n rows and √det(J_tᵀ J_t) otherwise; |det J_t| when square;
* ``condition_number``: σ_1 / σ_k, capped at :data:`CONDITION_CAP` (1e12)
  so that it stays a finite JSON number at a singularity;
* ``rank`` and ``near_singular`` use the *dimensionless* Jacobian
  J_n = diag(1/L on linear rows, 1 on angular rows) · J_t · diag(L for
  prismatic joints, 1 for revolute), where L is the characteristic length of
  the arm at q, the sum of the lengths of its translations (Σ |a_i| + |d_i|,
  prismatic extensions included; 1 m if that is 0).  Every entry of J_n is a
  ratio of lengths, so the tests below do not depend on the size or units of
  the robot.  ``rank`` counts the singular values of J_n above
  :data:`RANK_TOLERANCE` (1e-9).
* ``near_singular``: the rank is below k, or the configuration is within
  :data:`NEAR_SINGULAR_DISTANCE` (5°) of a singular configuration, by the
  first-order estimate of the joint-space distance d = σ_k / |∇σ_k| with σ_k
  the smallest singular value of J_n and ∂σ_k/∂q_j = u_kᵀ (∂J_n/∂q_j) v_k
  (u_k, v_k its singular vectors, ∂J/∂q_j exactly, from
  :func:`~app.numeric.kinematics.jacobian_derivative`;
  prismatic joints are measured in units of L).  Where σ_k vanishes linearly,
  as for sin q2 of the planar 2R elbow or sin q5 of a spherical wrist, d is
  the angle to the singular configuration (1° away gives d = 1.0°).  A bare
  threshold on σ_k was not used: a 6-axis arm's σ_k is small at most poses
  (the PUMA's median is 0.07), so no single value separates "near" from
  "far" across robots.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
from scipy.linalg.lapack import dgesdd

from app.numeric.kinematics import (
    ChainKinematics,
    chain_kinematics,
    check_vector,
    jacobian_derivative_from,
    jacobian_from,
    motion_values,
    run_program,
)
from app.numeric.program import Compiled

RANK_TOLERANCE = 1e-9
NEAR_SINGULAR_DISTANCE = math.radians(5.0)
CONDITION_CAP = 1e12
ROUND_OFF = 1e-12  # a singular value below this fraction of σ_1 is round-off (the evaluate answer prints it as 0)
ROW_NAMES = ("v_x", "v_y", "v_z", "ω_x", "ω_y", "ω_z")
_ROW_IN_USE_TOLERANCE = 1e-9
_SAMPLES = 8
_EVERY_ROW = (0, 1, 2, 3, 4, 5)


@dataclass(frozen=True)
class JacobianMetrics:
    """Everything :mod:`app.numeric.metrics` says about J at one configuration."""

    singular_values: np.ndarray
    scaled_singular_values: np.ndarray
    rank: int
    manipulability: float
    condition_number: float
    near_singular: bool
    characteristic_length: float
    singularity_distance: float  # first-order joint-space distance to a singular configuration (inf: none in sight)
    warnings: list[str] = field(default_factory=list)

    @property
    def full_rank(self) -> int:
        return len(self.singular_values)


def choose_task_rows(rows_in_use: Sequence[int], n: int) -> tuple[int, ...]:
    """The task rows of J: the rows in use if there are n, else their position rows if there are n, else all.

    >>> choose_task_rows([0, 1, 5], 2)   # planar 2R: x, y
    (0, 1)
    >>> choose_task_rows([0, 1, 5], 3)   # planar 3R: x, y, ω_z
    (0, 1, 5)
    """
    rows = tuple(rows_in_use)
    position = tuple(r for r in rows if r < 3)
    if len(rows) == n:
        return rows
    if len(position) == n:
        return position
    return rows


def scaled_jacobian(J_task: np.ndarray, task_rows: Sequence[int], prismatic: Sequence[bool], length: float) -> np.ndarray:
    """J_n = diag(1/L linear, 1 angular) J_t diag(L prismatic, 1 revolute): dimensionless.

    Works on a stack too (the ∂J_t/∂q_j, shape (n, rows, n)).

    >>> scaled_jacobian(np.array([[2.0, 1.0], [1.0, 0.0]]), [0, 5], [False, True], 2.0)
    array([[1., 1.],
           [1., 0.]])
    """
    return J_task * _unit_scale(tuple(task_rows), tuple(bool(p) for p in prismatic), float(length))


@lru_cache(maxsize=256)
def _unit_scale(task_rows: tuple[int, ...], prismatic: tuple[bool, ...], length: float) -> np.ndarray:
    """The entrywise factor of :func:`scaled_jacobian`, 1/L on linear rows times L on prismatic columns.

    Cached: an arm without prismatic joints asks with the same L every time.
    """
    factor = np.multiply.outer([1.0 / length if r < 3 else 1.0 for r in task_rows], [length if p else 1.0 for p in prismatic])
    factor.setflags(write=False)
    return factor


def _svd(a: np.ndarray, vectors: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """U, σ, Vᵀ of a by LAPACK's dgesdd through scipy's wrapper (numpy's svd costs twice as much for a 6 × 6).

    Without ``vectors``, U and Vᵀ are placeholders.  A ValueError (as numpy's LinAlgError is) if it fails.
    """
    u, s, vt, info = dgesdd(a, compute_uv=int(vectors))
    if info != 0:
        finite = bool(np.isfinite(a).all())
        raise ValueError("the Jacobian is not finite at this configuration" if not finite
                         else "the singular value decomposition of the Jacobian did not converge")
    return u, s, vt


def singularity_distance(sigma: float, u: np.ndarray, v: np.ndarray, dJ: np.ndarray) -> float:
    """d = σ_k / |∇σ_k| with ∂σ_k/∂q_j = uᵀ (∂J_n/∂q_j) v: the first-order distance to where σ_k = 0.

    ``dJ`` stacks the ∂J_n/∂q_j, shape (n, rows, n).

    >>> # J_n = diag(1, sin q) at q = 0.1: σ_2 = sin 0.1, ∂J_n/∂q = diag(0, cos 0.1)
    >>> d = singularity_distance(math.sin(0.1), np.array([0.0, 1.0]), np.array([0.0, 1.0]), np.array([np.diag([0.0, math.cos(0.1)])]))
    >>> round(d, 6)   # tan 0.1
    0.100335
    """
    if sigma <= 0.0:
        return 0.0
    gradient = math.hypot(*((dJ @ v) @ u).tolist())
    return sigma / gradient if gradient > 0.0 else math.inf


def measures_of_jacobian(
    J: np.ndarray,
    dJ: np.ndarray,
    task_rows: Sequence[int],
    prismatic: Sequence[bool],
    length: float,
) -> JacobianMetrics:
    """Singular values, rank, manipulability, condition number and the near-singular flag of J (module docstring).

    ``dJ`` stacks the ∂J/∂q_j, shape (n, 6, n), prismatic q_j per unit length L.

    >>> J = np.array([[0.0, 0.0], [1.8, 0.8], [0, 0], [0, 0], [0, 0], [1.0, 1.0]])   # planar 2R, q2 = 0
    >>> dJ = np.zeros((2, 6, 2)); dJ[:, 0] = [[-1.8, -0.8], [-0.8, -0.8]]
    >>> m = measures_of_jacobian(J, dJ, (0, 1), [False, False], 1.8)
    >>> m.rank, m.near_singular, m.condition_number, round(m.manipulability, 12), m.singularity_distance
    (1, True, 1000000000000.0, 0.0, 0.0)
    """
    rows = tuple(task_rows)
    sliding = prismatic if type(prismatic) is tuple else tuple(bool(p) for p in prismatic)
    every_row = rows == _EVERY_ROW and J.shape[0] == 6
    if not rows or not sliding:
        sv = svn = np.zeros(0)
        sigma: list[float] = []
    else:
        Jt = J if every_row else J[list(rows)]
        scale = _unit_scale(rows, sliding, float(length))
        sv = _svd(Jt, vectors=False)[1]
        U, svn, Vt = _svd(Jt * scale, vectors=True)
        sigma = sv.tolist()  # the scalar work below is cheaper on Python floats than on numpy scalars
    k = len(sigma)
    rank = sum(1 for s in svn.tolist() if s > RANK_TOLERANCE)
    manipulability = math.prod(sigma) if k else 0.0
    if k == 0 or sigma[-1] <= 0.0 or sigma[0] >= CONDITION_CAP * sigma[-1]:
        condition = CONDITION_CAP
    else:
        condition = sigma[0] / sigma[-1]
    if rank < k or k == 0:
        distance = 0.0
    else:
        dJn = (dJ if every_row else dJ[:, list(rows), :]) * scale
        distance = singularity_distance(float(svn[k - 1]), U[:, k - 1], Vt[k - 1], dJn)
    near = rank < k or k == 0 or distance < NEAR_SINGULAR_DISTANCE
    # round-off (below 1e-12 of σ_1, as the answer prints it) reads 0, not the digits of whichever algorithm ran
    smallest = sigma[-1] if k and sigma[-1] > ROUND_OFF * sigma[0] else 0.0
    warnings = []
    if rank < k:
        warnings.append(
            f"singular configuration: the Jacobian has rank {rank} instead of {k} "
            f"(smallest singular value {smallest:.3g})"
        )
    elif near:
        revolute_only = not any(sliding)
        how_far = f"{math.degrees(distance):.2g}°" if revolute_only else f"{distance:.2g} (radians; prismatic joints in units of {length:.3g} m)"
        warnings.append(
            f"near a singularity: about {how_far} from a singular configuration "
            f"(smallest singular value {smallest:.3g})"
        )
    return JacobianMetrics(sv, svn, rank, manipulability, condition, near, length, distance, warnings)


def batch_manipulability(J: np.ndarray, task_rows: Sequence[int]) -> np.ndarray:
    """σ_1 ⋯ σ_k of the task rows of each J in an (N, 6, n) stack, by determinants.

    >>> J = np.zeros((1, 6, 2)); J[0, 0] = [1.0, 0.0]; J[0, 1] = [0.0, 2.0]
    >>> batch_manipulability(J, (0, 1))
    array([2.])
    """
    Jt = J[:, list(task_rows), :]
    r, n = Jt.shape[1], Jt.shape[2]
    if r == 0 or n == 0:
        return np.zeros(J.shape[0])
    if r == n:
        return np.abs(np.linalg.det(Jt))
    gram = Jt @ np.swapaxes(Jt, 1, 2) if r < n else np.swapaxes(Jt, 1, 2) @ Jt
    return np.sqrt(np.maximum(np.linalg.det(gram), 0.0))


def chain_length(model: Compiled, values: Sequence[float]) -> float:
    """L = Σ |a_i| + |d_i| of the serial chain for motion values v (1 m if 0): constant plus variable translations.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> chain_length(compile_robot(load_robot("cartesian-3p")), [0.5, -0.25, 0.25])
    1.0
    """
    length = model.main_constant_length + sum(abs(values[m]) for m in model.main_variable_translations)
    return length if length > 1e-9 else 1.0


def characteristic_length(model: Compiled, q: Any) -> float:
    """L(q) = Σ |a_i| + |d_i| of the serial chain at q (1 m if 0), the length scale of the metrics.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> characteristic_length(compile_robot(load_robot("planar-2r")), [0.1, 0.2])   # l1 + l2
    1.8
    """
    return chain_length(model, motion_values(model, check_vector(q, model.n, "q")))


def detect_rows_in_use(model: Compiled) -> tuple[int, ...]:
    """The rows of J that are not identically zero: max |J_n| over a few random q within the limits > 1e-9.

    J_n is J made dimensionless as in :func:`scaled_jacobian` (all six rows).
    The samples are fixed (seeded), so the answer is the same on every run;
    if J cannot be evaluated at any sample, all six rows are in use.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> detect_rows_in_use(compile_robot(load_robot("planar-2r")))   # x, y, ω_z
    (0, 1, 5)
    """
    rng = np.random.default_rng(20261214)
    peak = np.zeros(6)
    found = False
    for _ in range(_SAMPLES):
        q = [float(rng.uniform(lo, hi)) for lo, hi in model.limits]
        try:  # q as drawn, not validated: a sample where v(q) or J cannot be evaluated is skipped
            vals = motion_values(model, q)
            frames, axes, _ = run_program(model.main_program, vals)
            chain = ChainKinematics(q, vals, frames, axes)
            J = jacobian_from(model, chain)
        except ValueError:
            continue
        found = True
        L = chain_length(model, chain.values)
        scale = np.array([1 / L] * 3 + [1.0] * 3)[:, None] * np.array([L if t == "P" else 1.0 for t in model.joint_types])[None, :]
        peak = np.maximum(peak, np.abs(J * scale).max(axis=1) if model.n else 0.0)
    return tuple(int(r) for r in np.nonzero(peak > _ROW_IN_USE_TOLERANCE)[0]) if found else tuple(range(6))


def metrics_from(model: Compiled, chain: ChainKinematics, J: np.ndarray) -> JacobianMetrics:
    """:func:`metrics_at` of J = jacobian_from(model, chain), ∂J/∂q_j and L(q) from the same chain pass.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> from app.numeric.kinematics import chain_kinematics, jacobian_from
    >>> model = compile_robot(load_robot("planar-2r"))
    >>> chain = chain_kinematics(model, [0.0, 1.0])
    >>> metrics_from(model, chain, jacobian_from(model, chain)).rank
    2
    """
    return metrics_at(model, chain.q, chain_length(model, chain.values), J, jacobian_derivative_from(model, chain))


def metrics_at(model: Compiled, q: Sequence[float], length: float, J: np.ndarray, dJ: np.ndarray) -> JacobianMetrics:
    """:func:`measures_of_jacobian` of J (6 × n) on the task rows, with joint-limit warnings.

    ``dJ`` stacks ∂J/∂q_j (n × 6 × n); prismatic columns are taken per unit ``length`` L(q).
    The direct path (:func:`metrics_from`) and the compiled kernels (:mod:`app.numeric.kernels`) share it.
    """
    prismatic = _prismatic(model.joint_types)
    if any(prismatic):
        dJ = dJ * np.array([length if p else 1.0 for p in prismatic])[:, None, None]  # per unit q_j / L
    result = measures_of_jacobian(J, dJ, model.task_rows, prismatic, length)
    for name, value, (lo, hi) in zip(model.joint_names, q, model.limits):
        if value < lo - 1e-12 or value > hi + 1e-12:
            result.warnings.append(f"{name} = {value:.4g} is outside its limits [{lo:.4g}, {hi:.4g}]")
    return result


@lru_cache(maxsize=256)
def _prismatic(joint_types: tuple[str, ...]) -> tuple[bool, ...]:
    return tuple(t == "P" for t in joint_types)


def jacobian_metrics(model: Compiled, q: Any) -> JacobianMetrics:
    """All singularity measures at q at once (module docstring): σ_i, rank, μ, κ, near-singular flag, warnings.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> m = jacobian_metrics(compile_robot(load_robot("planar-2r")), [0.0, 4.0])
    >>> m.rank, m.near_singular, m.warnings
    (2, False, ['q2 = 4 is outside its limits [-3.142, 3.142]'])
    """
    chain = chain_kinematics(model, q)
    return metrics_from(model, chain, jacobian_from(model, chain))


def home_configuration(model: Compiled) -> list[float]:
    """A configuration to show a robot in first: the spec's ``home`` if it gives one, else one well inside its
    limits and away from its singularities.

    q = 0 is singular for most textbook arms (the planar 2R is stretched, the
    6R's wrist axes are aligned), a poor first picture and a red banner on
    arrival.  Candidates put each joint a fraction of the way from the middle
    of its range toward an end (revolute joints at most ±0.9 rad), the same
    fraction for all or alternating in sign (θ1 = θ2 is singular for the
    five-bar); the one with the largest smallest dimensionless singular value
    wins.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> q = home_configuration(compile_robot(load_robot("planar-2r")))
    >>> jacobian_metrics(compile_robot(load_robot("planar-2r")), q).near_singular
    False
    """
    if model.home is not None:
        return list(model.home)
    best, best_sigma = None, -1.0
    candidates = [(fraction, sign) for fraction in (0.3, 0.45, 0.6) for sign in (1.0, -1.0)]
    for fraction, alternation in candidates:
        q = []
        for j, (kind, (lower, upper)) in enumerate(zip(model.joint_types, model.limits)):
            middle, half = 0.5 * (lower + upper), 0.5 * (upper - lower)
            reach = min(half, 1.5) if kind == "R" else half  # ±0.9 rad at most for a revolute joint
            q.append(round(middle + fraction * reach * alternation ** j, 2))
        sigma = jacobian_metrics(model, q).scaled_singular_values
        smallest = float(sigma.min()) if sigma.size else 0.0
        if smallest > best_sigma + 1e-9:
            best, best_sigma = q, smallest
    return best
