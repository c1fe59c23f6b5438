"""Plot data from the batch numerics: a joint sweep of the singularity measures and a sampled reachable workspace.

Both run the vectorised chain of :func:`app.numeric.batch.batch_kinematics`
over all configurations at once; the measures are those of
:mod:`app.numeric.metrics` (singular values of the task rows of J,
manipulability σ_1 ⋯ σ_k, condition number σ_1 / σ_k capped at 1e12).
A sweep step is *singular* when its σ_k is round-off: at most
:data:`app.numeric.metrics.ROUND_OFF` (1e-12) times its σ_1, the threshold
below which ``/api/evaluate`` prints a singular value as 0; its σ_k is then
reported as 0, not as the digits (1e-17 … 1e-15) of whichever SVD ran.

>>> from app.model import load_robot
>>> from app.numeric.numeric_robot import NumericRobot
>>> arm = NumericRobot.from_robot(load_robot("planar-2r"))
>>> sweep = joint_sweep(arm, [0.0, 0.0], joint=2, steps=5)   # q2 over its limits ±3.14159
>>> sweep.values.round(3).tolist(), sweep.manipulability.round(4).tolist()   # l1 l2 |sin q2|
([-3.142, -1.571, 0.0, 1.571, 3.142], [0.0, 0.8, 0.0, 0.8, 0.0])
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from app.numeric.kinematics import check_vector
from app.numeric.metrics import CONDITION_CAP, ROUND_OFF
from app.numeric.numeric_robot import NumericRobot

MAX_SWEEP_STEPS = 2000
MAX_WORKSPACE_SAMPLES = 20000


class Sweep(NamedTuple):
    """Joint j (1-based) from its lower to its upper limit, the others fixed: the measures at each step."""

    joint: int
    values: np.ndarray  # (N,) the values of q_j
    singular_values: np.ndarray  # (N, k)
    manipulability: np.ndarray  # (N,)
    smallest_singular_value: np.ndarray  # (N,) σ_k, 0 where it is round-off
    condition_number: np.ndarray  # (N,)
    singular: np.ndarray  # (N,) bool: σ_k ≤ ROUND_OFF σ_1 (module docstring)


class Workspace(NamedTuple):
    """M configurations drawn uniformly within the joint limits: the tool positions and their manipulability."""

    q: np.ndarray  # (M, n)
    positions: np.ndarray  # (M, 3) origin of the tool frame T0^n, base frame
    manipulability: np.ndarray  # (M,)


def task_singular_values(robot: NumericRobot, J: np.ndarray) -> np.ndarray:
    """σ_1 ≥ … ≥ σ_k of the task rows of each J of an (N, 6, n) stack: (N, k)."""
    rows = list(robot.task_rows)
    if not rows or robot.n == 0:
        return np.zeros((J.shape[0], 0))
    return np.linalg.svd(J[:, rows, :], compute_uv=False)


def condition_numbers(sv: np.ndarray) -> np.ndarray:
    """σ_1 / σ_k per row, capped at 1e12 as in :mod:`app.numeric.metrics` (so a singular J gives 1e12)."""
    if sv.shape[1] == 0:
        return np.full(sv.shape[0], CONDITION_CAP)
    first, last = sv[:, 0], sv[:, -1]
    capped = (last <= 0.0) | (first >= CONDITION_CAP * last)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(capped, CONDITION_CAP, first / np.where(capped, 1.0, last))


def round_off_singular(sv: np.ndarray) -> np.ndarray:
    """Per row of an (N, k) stack of singular values σ_1 ≥ … ≥ σ_k: is σ_k round-off, ≤ ROUND_OFF σ_1?  (N,) bool.

    Relative, so the verdict does not depend on the units of the lengths; no
    singular values at all (no task rows) counts as singular.

    >>> round_off_singular(np.array([[1.0, 6e-17], [2.0, 1e-6], [0.0, 0.0]])).tolist()
    [True, False, True]
    """
    if sv.shape[1] == 0:
        return np.ones(sv.shape[0], dtype=bool)
    return sv[:, -1] <= ROUND_OFF * sv[:, 0]


def joint_sweep(robot: NumericRobot, q: Sequence[float], joint: int, steps: int = 100) -> Sweep:
    """Sweep joint ``joint`` (1-based) over its limits in ``steps`` evenly spaced values, the other joints at ``q``.

    Raises ValueError for a joint number out of range, fewer than 2 or more than
    :data:`MAX_SWEEP_STEPS` steps, or a q of the wrong length.
    """
    n = robot.n
    base = check_vector(q, n, "q")
    if isinstance(joint, bool) or not isinstance(joint, int) or not 1 <= joint <= n:
        raise ValueError(f"joint must be a joint number from 1 to {n}, not {joint!r}")
    if isinstance(steps, bool) or not isinstance(steps, int) or not 2 <= steps <= MAX_SWEEP_STEPS:
        raise ValueError(f"steps must be a whole number from 2 to {MAX_SWEEP_STEPS}, not {steps!r}")
    lower, upper = robot.limits[joint - 1]
    values = np.linspace(lower, upper, steps)
    Q = np.tile(np.array(base, dtype=float), (steps, 1))
    Q[:, joint - 1] = values
    batch = robot.batch_kinematics(Q)
    sv = task_singular_values(robot, batch.jacobian)
    singular = round_off_singular(sv)
    smallest = np.where(singular, 0.0, sv[:, -1]) if sv.shape[1] else np.zeros(steps)
    return Sweep(joint, values, sv, np.prod(sv, axis=1), smallest, condition_numbers(sv), singular)


def workspace_sample(robot: NumericRobot, samples: int = 5000, seed: int = 0) -> Workspace:
    """``samples`` configurations drawn uniformly within the joint limits (numpy ``default_rng(seed)``):
    the tool positions and the manipulability σ_1 ⋯ σ_k at each.  The same seed gives the same points.

    >>> from app.model import load_robot
    >>> w = workspace_sample(NumericRobot.from_robot(load_robot("planar-2r")), 1000, seed=1)
    >>> w.positions.shape, bool(np.linalg.norm(w.positions[:, :2], axis=1).max() <= 1.8)   # within l1 + l2
    ((1000, 3), True)
    """
    if isinstance(samples, bool) or not isinstance(samples, int) or not 1 <= samples <= MAX_WORKSPACE_SAMPLES:
        raise ValueError(f"samples must be a whole number from 1 to {MAX_WORKSPACE_SAMPLES}, not {samples!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a whole number ≥ 0, not {seed!r}")
    rng = np.random.default_rng(seed)
    lower = np.array([lo for lo, _ in robot.limits], dtype=float)
    upper = np.array([hi for _, hi in robot.limits], dtype=float)
    Q = lower + (upper - lower) * rng.random((samples, robot.n))
    batch = robot.batch_kinematics(Q)
    return Workspace(Q, batch.T[:, :3, 3].copy(), batch.manipulability)
