"""The answer of POST /api/evaluate (docs/contract.md), computed numerically.

>>> answer = evaluate(load_robot("planar-2r"), [0.0, 0.0])
>>> sorted(answer)
['C', 'D', 'T', 'condition_number', 'frames', 'gravity', 'jacobian', 'manipulability', 'near_singular', 'rank', 'singular_values', 'tau', 'warnings']
>>> answer["near_singular"], answer["rank"], answer["manipulability"]
(True, 1, 0.0)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from functools import lru_cache
from typing import Any

import numpy as np

from app.model import load_robot
from app.model.robot import Robot
from app.numeric.compile import Compiled
from app.numeric.dynamics import christoffel_symbols, dynamics
from app.numeric.kernels import Kernel, kernel_for, request_kernel, robot_key
from app.numeric.kinematics import chain_kinematics, check_vector, frames_to_array, jacobian_from
from app.numeric.metrics import CONDITION_CAP, ROUND_OFF, chain_length, metrics_at, metrics_from  # noqa: F401 (ROUND_OFF: entries below it × their matrix's largest are printed as 0)
from app.numeric.numeric_robot import NumericRobot

CACHE_SIZE = 128


class _Keyed:
    """A robot whose identity, for the cache, is its canonical spec."""

    __slots__ = ("key", "robot")

    def __init__(self, robot: Robot, key: str):
        self.key = key
        self.robot = robot

    def __hash__(self) -> int:
        return hash(self.key)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, _Keyed) and other.key == self.key


@lru_cache(maxsize=CACHE_SIZE)
def _compiled(keyed: _Keyed, items: tuple[tuple[str, float], ...]) -> NumericRobot:
    return NumericRobot.from_robot(keyed.robot, dict(items) or None)


def _parameter_items(parameters: Mapping[str, Any] | None) -> tuple[tuple[str, float], ...]:
    if not parameters:
        return ()
    if not isinstance(parameters, Mapping):
        raise ValueError("parameters must be an object mapping parameter names to numbers")
    items = []
    for name, value in parameters.items():
        if not isinstance(name, str):
            raise ValueError(f"parameter names must be strings, not {name!r}")
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
            raise ValueError(f"parameter {name} must be a number, not {value!r}")
        number = float(value)
        if not math.isfinite(number):
            raise ValueError(f"parameter {name} must be a finite number, not {value!r}")
        items.append((name, number))
    return tuple(sorted(items))


def compiled_robot(robot: Robot | str | dict, parameters: Mapping[str, float] | None = None) -> NumericRobot:
    """The :class:`NumericRobot` of ``robot`` with ``parameters``, compiled once and cached.

    The cache (``functools.lru_cache``, 128 entries) is keyed on the
    canonical spec (:func:`app.model.spec.spec_key`) and the sorted parameter
    overrides, so equal specs share one compiled robot.

    >>> compiled_robot(load_robot("planar-2r")) is compiled_robot(load_robot("planar-2r"))
    True
    """
    if not isinstance(robot, Robot):
        robot = load_robot(robot)
    return _compiled(_Keyed(robot, robot_key(robot)), _parameter_items(parameters))


def _clean(array: np.ndarray, what: str, per_matrix: bool = False) -> list:
    """Plain Python floats, round-off (below ROUND_OFF of the largest entry) as 0; ValueError if not finite.

    With ``per_matrix`` the scale is taken per matrix of a stack (the frames).

    >>> _clean(np.array([[1.0, 6e-17], [-0.0, 2.0]]), "matrix")
    [[1.0, 0.0], [0.0, 2.0]]
    """
    a = np.asarray(array, dtype=float)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"the {what} is not finite at this configuration")
    if a.size:
        magnitude = np.abs(a)
        scale = magnitude.max(axis=(-2, -1), keepdims=True) if per_matrix else magnitude.max()
        a = np.where(magnitude <= ROUND_OFF * scale, 0.0, a) + 0.0  # + 0.0 turns -0.0 into 0.0
    return a.tolist()


def _rows(flat: list[float], start: int, count: int, width: int) -> list[list[float]]:
    """``count`` rows of ``width`` entries of a row-major block of ``flat`` that begins at ``start``.

    >>> _rows([9.0, 1.0, 2.0, 3.0, 4.0], 1, 2, 2)
    [[1.0, 2.0], [3.0, 4.0]]
    """
    return [flat[start + r * width:start + (r + 1) * width] for r in range(count)]


def _shown(singular_values: list[float]) -> list[float]:
    """σ_i as the answer prints them: below 1e-12 of σ_1 (round-off) as 0, as :func:`_clean` does for a matrix.

    >>> _shown([2.0, 1.0, 1e-13])
    [2.0, 1.0, 0.0]
    """
    largest = singular_values[0] if singular_values else 0.0
    if not math.isfinite(largest):
        raise ValueError("the singular values are not finite at this configuration")
    return [s if s > ROUND_OFF * largest else 0.0 for s in singular_values]


def _finite(value: float, what: str) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"the {what} is not finite at this configuration")
    return value


def evaluate(
    robot: Robot | str | dict,
    q: Any,
    qd: Any = None,
    qdd: Any = None,
    parameters: Mapping[str, float] | None = None,
    christoffel: bool = False,
) -> dict[str, Any]:
    """The /api/evaluate answer at (q, q̇, q̈): frames, T, J, singularity measures and, with links, D, C, φ, τ.

    Keys and shapes as in docs/contract.md; every number is a plain finite float
    (``rank`` an int, ``near_singular`` a bool).  The metrics are those of
    :mod:`app.numeric.metrics` (condition number capped at 1e12); at a
    configuration whose rank is below full, ``manipulability`` is 0 and
    ``condition_number`` is the cap 1e12.
    Entries below 1e-12 of their matrix's largest entry are round-off and
    are given as 0.  ``qd`` and ``qdd`` default to zeros.  Raises ValueError,
    with a message for the user, for vectors of the wrong length, non-finite
    values, missing or bad parameters, or a result that is not finite.
    With ``christoffel`` (and links) the answer also has ``christoffel``: every
    c_ijk at q as ``{"i", "j", "k", "value"}`` (1-based, i, j, k = 1..n), round-off
    below 1e-12 of D's largest entry given as 0.

    >>> answer = evaluate(load_robot("planar-2r"), [0.0, 1.5707963267948966], qd=[1.0, 0.0])
    >>> answer["T"][0][3], answer["T"][1][3], round(answer["manipulability"], 12)
    (1.0, 0.8, 0.8)
    >>> [[round(x, 12) for x in row] for row in answer["C"]]
    [[0.0, -0.4], [0.4, 0.0]]
    """
    if not isinstance(robot, Robot):
        robot = load_robot(robot)
    key = robot_key(robot)
    model = _compiled(_Keyed(robot, key), _parameter_items(parameters)).compiled
    n = model.n
    qv = check_vector(q, n, "q")
    qdv = check_vector(qd, n, "qd") if qd is not None else [0.0] * n
    qddv = check_vector(qdd, n, "qdd") if qdd is not None else [0.0] * n
    kernel = kernel_for(key)
    if kernel is None:
        request_kernel(robot, key)
    elif kernel.has_dynamics == model.has_dynamics:
        answer = _compiled_answer(model, kernel, qv, qdv, qddv, christoffel)
        if answer is not None:
            return answer
    return _direct_answer(model, qv, qdv, qddv, christoffel)


def _direct_answer(model: Compiled, qv: list[float], qdv: list[float], qddv: list[float], christoffel: bool) -> dict[str, Any]:
    """The answer from the direct algorithms of :mod:`app.numeric` (the reference)."""
    chain = chain_kinematics(model, qv)
    F = frames_to_array(chain.frames)
    J = jacobian_from(model, chain)
    metrics = metrics_from(model, chain, J)
    full = metrics.rank >= metrics.full_rank
    answer: dict[str, Any] = {
        "frames": _clean(F, "frames T0^i", per_matrix=True),
        "T": _clean(F[-1], "pose T0^n"),
        "jacobian": _clean(J, "Jacobian"),
        "singular_values": _shown(metrics.singular_values.tolist()),
        "rank": int(metrics.rank),
        "manipulability": _finite(metrics.manipulability, "manipulability") if full else 0.0,
        "condition_number": _finite(metrics.condition_number, "condition number") if full else CONDITION_CAP,
        "near_singular": bool(metrics.near_singular),
        "warnings": list(metrics.warnings),
    }
    if model.has_dynamics:
        terms = dynamics(model, qv, qdv, qddv)
        answer["D"] = _clean(terms.D, "inertia matrix D")
        answer["C"] = _clean(terms.C, "Coriolis matrix C")
        answer["gravity"] = _clean(terms.gravity, "gravity vector")
        answer["tau"] = _clean(terms.tau, "joint torque vector")
        if christoffel:  # asked for (the drive-train lab): every c_ijk at q, 1-based, round-off as 0 like D
            # c_ijk has the units of D: round-off is judged against D's scale, so a vanishing set reads 0 exactly
            answer["christoffel"] = _christoffel_entries(model, qv, np.abs(terms.D).max(initial=0.0))
    return answer


def _christoffel_entries(model: Compiled, qv: list[float], scale: float) -> list[dict[str, Any]]:
    """Every c_ijk at q, 1-based, round-off (below 1e-12 of ``scale``, D's largest entry) as 0."""
    n = model.n
    c = christoffel_symbols(model, qv)
    if not np.all(np.isfinite(c)):
        raise ValueError("the Christoffel symbols are not finite at this configuration")
    c = np.where(np.abs(c) <= ROUND_OFF * scale, 0.0, c) + 0.0
    return [{"i": i + 1, "j": j + 1, "k": k + 1, "value": float(c[i, j, k])}
            for i in range(n) for j in range(n) for k in range(n)]


@lru_cache(maxsize=CACHE_SIZE)
def _segments(n: int, has_dynamics: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where each round-off block of a kernel's output starts, the block of every entry, and each block's least scale.

    Blocks: each frame (its scale is at least the 1 of the homogeneous row), J, ∂J/∂q (not shown), then D, C, φ, τ.
    """
    sizes = [12] * n + [6 * n, 6 * n * n] + ([n * n, n * n, n, n] if has_dynamics else [])
    starts = np.cumsum([0] + sizes[:-1])
    floor = np.array([1.0] * n + [0.0] * (len(sizes) - n))
    return _read_only(starts), _read_only(np.repeat(np.arange(len(sizes)), sizes)), _read_only(floor)


def _read_only(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def _compiled_answer(model: Compiled, kernel: Kernel, qv: list[float], qdv: list[float], qddv: list[float],
                     christoffel: bool) -> dict[str, Any] | None:
    """The answer from the robot's compiled kernel: one native call, one vectorised round-off pass.

    The same numbers (to round-off) and shapes as :func:`_direct_answer`; None when a value is not finite, so
    that the direct path says which.
    """
    n = model.n
    values = model.parameters
    try:
        inputs = np.array([*qv, *qdv, *qddv, *(values[name] for name in kernel.parameters)], dtype=float)
    except KeyError:  # cannot happen for a checked kernel (its symbols are the robot's parameters); the direct path says
        return None
    out = kernel.run_inputs(inputs)
    starts, block, floor = _segments(n, kernel.has_dynamics)
    magnitude = np.abs(out)
    scale = np.maximum(np.maximum.reduceat(magnitude, starts), floor)
    if not math.isfinite(scale.max()):  # the blocks' largest magnitudes: NaN and ∞ reach them
        return None
    # one pass over the flat output, then plain list slicing: a numpy call per block costs more than its arithmetic
    flat = (np.where(magnitude <= ROUND_OFF * scale[block], 0.0, out) + 0.0).tolist()
    top = _rows(flat, 0, 3 * n, 4)  # the top three rows of each T0^i
    frames = [[top[3 * i], top[3 * i + 1], top[3 * i + 2], [0.0, 0.0, 0.0, 1.0]] for i in range(n)]
    J = out[kernel.jacobian].reshape(6, n)
    length = chain_length(model, model.values(*qv) if model.main_variable_translations else ())
    metrics = metrics_at(model, qv, length, J, out[kernel.jacobian_derivative].reshape(n, 6, n))
    full = metrics.rank >= metrics.full_rank
    answer: dict[str, Any] = {
        "frames": frames,
        "T": [row[:] for row in frames[-1]],
        "jacobian": _rows(flat, kernel.jacobian.start, 6, n),
        "singular_values": _shown(metrics.singular_values.tolist()),
        "rank": int(metrics.rank),
        "manipulability": _finite(metrics.manipulability, "manipulability") if full else 0.0,
        "condition_number": _finite(metrics.condition_number, "condition number") if full else CONDITION_CAP,
        "near_singular": bool(metrics.near_singular),
        "warnings": list(metrics.warnings),
    }
    if kernel.has_dynamics:
        D, C, gravity, tau = kernel.dynamics_starts
        answer["D"] = _rows(flat, D, n, n)
        answer["C"] = _rows(flat, C, n, n)
        answer["gravity"] = flat[gravity:gravity + n]
        answer["tau"] = flat[tau:tau + n]
        if christoffel:
            answer["christoffel"] = _christoffel_entries(model, qv, float(scale[n + 2]))
    return answer
