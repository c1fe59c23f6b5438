"""Which singular set of the kinematics derivation each degenerate case of the closed-form IK is (Spong §4.3, §4.9).

The closed form (:mod:`app.numeric.ik_closed`) degenerates where one of its formulas does: θ1's equation
A cos θ1 + B sin θ1 = C has a double root or leaves θ1 free (``shoulder``), the law of cosines gives D = ±1
(``elbow``), the boom's quadratic a double root (``boom``), the arm's point lies on axis 2 (``axis 2``), axes 4
and 6 align (``wrist``).  The kinematics derivation factors det J and names each factor's zero set
(:mod:`app.numeric.singular_sets`, the sets the page's banner names).  The two are tied by computation, not by a
table of names:

* once per arm and derivation (:func:`case_sets`): on each singular set S a few configurations, random and moved
  onto f_S = 0 by Newton steps, away from the other sets; the IK of their poses; the cases that arise at every one
  of them, at a solution on S, are S's cases (for the PUMA: the wrist case on s5 = 0, the shoulder case on
  0.4318 c2 + 0.0203 c23 − 0.4318 s23 = 0; for the Stanford arm the shoulder case on s2 = 0 and on d3 = 0 both);
* per answer (:func:`name_degenerate`): a case's sets are those of its sets whose factor vanishes (within
  :data:`NEAR`) at every solution the case gave; if none of them does, every set whose factor vanishes there
  (the condition holds at the degenerate configuration).

A target on two sets at once (s5 = 0 with the elbow stretched) names each case its own set: the configuration
alone could not tell which is which.

>>> from app.model import load_robot
>>> from app.numeric.numeric_robot import NumericRobot
>>> from app.numeric.ik_closed import inverse_kinematics
>>> robot = load_robot("planar-2r")
>>> sets = SingularSets.from_derivation(robot, {"factors": [{"expr": "sin(q2)", "latex": "s_{2}"}],
...     "conditions": [{"latex": "s_{2} = 0", "description": "elbow singularity: the arm is stretched"}]})
>>> arm = NumericRobot.from_robot(robot)
>>> case_sets(arm, sets)
{'elbow': (0,)}
>>> entry = name_degenerate(arm, inverse_kinematics(arm, arm.end_pose([0.4, 0.0])), sets)[0]
>>> entry["case"], entry["status"], entry["singular_sets"][0]["title"], entry["singular_sets"][0]["condition_latex"]
('elbow', 'named', 'elbow singularity', 's_{2} = 0')
"""

from __future__ import annotations

import math
import threading
import weakref
from typing import TYPE_CHECKING, Any

import numpy as np

from app.numeric.ik_closed import (
    UNREACHABLE,
    IKResult,
    inverse_kinematics,
    structure_of,
)
from app.numeric.metrics import home_configuration
from app.numeric.singular_sets import SingularSet, SingularSets

if TYPE_CHECKING:
    from app.model.robot import Robot
    from app.numeric.numeric_robot import NumericRobot

NEAR = 1e-4  # rad (d/L for a prismatic joint): a solution this close to a set (first-order distance) lies on it; the
#              closed form calls a root double within 1 − |C/ρ| < 1e-10, about 1.4e-5 rad from the set
APART = 0.05  # rad: a calibration configuration at least this far from every other set (generic on its own)
SAMPLES = 3  # calibration configurations per set
ATTEMPTS = 12  # random starts per set, at most
NOT_CONSULTED = "the kinematics derivation's singular sets were not given to this answer"

_lock = threading.Lock()
_calibrated: weakref.WeakKeyDictionary[SingularSets, tuple[Any, dict[str, tuple[int, ...]]]] = weakref.WeakKeyDictionary()


def sets_of(robot: Robot, arm: NumericRobot, singularity: dict[str, Any]) -> SingularSets:
    """The singular sets of the ``singularity`` part of a kinematics derivation, with the arm's parameter values and
    length scale (as the page's banner builds them)."""
    return SingularSets.from_derivation(robot, singularity, arm.parameters, length=arm.characteristic_length(home_configuration(arm.compiled)))


def set_record(singular_set: SingularSet) -> dict[str, str]:
    """A set as the banner names it (the words of :meth:`SingularSets.nearest`, without the distances)."""
    return {"title": singular_set.title, "description": singular_set.description,
            "condition_latex": singular_set.condition_latex, "factor_latex": singular_set.factor_latex}


def case_sets(arm: NumericRobot, sets: SingularSets) -> dict[str, tuple[int, ...]]:
    """Each degenerate case of the arm's closed form → the indices (into ``sets.sets``) of the sets it arises on.

    Computed once per ``sets`` (and arm); {} for an arm without a closed form.
    """
    with _lock:
        known = _calibrated.get(sets)
    if known is not None and known[0]() is arm:
        return known[1]
    found = _calibrate(arm, sets)
    with _lock:
        _calibrated[sets] = (weakref.ref(arm), found)
    return found


def _calibrate(arm: NumericRobot, sets: SingularSets) -> dict[str, tuple[int, ...]]:
    if structure_of(arm) is None:
        return {}
    rng = np.random.default_rng(17)
    lower, upper = np.array(arm.limits, dtype=float).T
    revolute = np.array(arm.joint_types) == "R"
    low, high = np.where(revolute, np.maximum(lower, -math.pi), lower), np.where(revolute, np.minimum(upper, math.pi), upper)
    cases: dict[str, list[int]] = {}
    for index, singular_set in enumerate(sets.sets):
        seen: list[set[str]] = []
        for _ in range(ATTEMPTS):
            q = _onto(singular_set, rng.uniform(low, high))
            if q is None or any(other.distance(q)[1] < APART for k, other in enumerate(sets.sets) if k != index):
                continue
            result = inverse_kinematics(arm, arm.end_pose(q.tolist()))
            seen.append({case for note, case in zip(result.degenerate, result.cases)
                         if any(singular_set.distance(s.q)[1] <= NEAR for s in result.solutions if note in s.degenerate)})
            if len(seen) == SAMPLES:
                break
        if len(seen) >= 2:
            for case in set.intersection(*seen):
                cases.setdefault(case, []).append(index)
    return {case: tuple(indices) for case, indices in sorted(cases.items())}


def _onto(singular_set: SingularSet, q: np.ndarray, steps: int = 50) -> np.ndarray | None:
    """Newton steps from q onto f = 0 (in the scaled joint space: radians and d/L), or None if they do not get there."""
    scale = np.array(singular_set.scale)
    for _ in range(steps):
        try:
            f = float(singular_set.value(*q.tolist()))
            g = np.array(singular_set.gradient(*q.tolist()), dtype=float) * scale
        except (ValueError, ZeroDivisionError, OverflowError, TypeError):
            return None
        size = float(g @ g)
        if not (math.isfinite(f) and math.isfinite(size)) or size == 0.0:
            return None
        if abs(f) / math.sqrt(size) < 1e-13:
            return q
        q = q - f * g * scale / size
    return None


def name_degenerate(arm: NumericRobot, result: IKResult, sets: SingularSets | None,
                    unavailable: str = NOT_CONSULTED) -> list[dict[str, Any]]:
    """One entry per note of ``result.degenerate`` (same order): the case, the solutions it gave (indices into
    ``result.solutions``) and the singular sets of the kinematics derivation it is (``docs/contract.md``,
    "Inverse kinematics", ``degenerate_sets``); ``unavailable`` says why when ``sets`` is None."""
    entries = []
    calibrated = None
    for note, case in zip(result.degenerate, result.cases):
        members = [i for i, s in enumerate(result.solutions) if note in s.degenerate]
        entry: dict[str, Any] = {"note": note, "case": case, "solutions": members, "singular_sets": []}
        if case == UNREACHABLE:
            entries.append({**entry, "status": "none", "reason": "no configuration reaches this pose: there is no singular set to name"})
            continue
        if sets is None:
            entries.append({**entry, "status": "unavailable", "reason": unavailable})
            continue
        incomplete = _incomplete(sets)
        if not sets.sets:
            entries.append({**entry, "status": "unavailable" if incomplete else "none",
                            "reason": incomplete or "the kinematics derivation found no singular set that depends on the joints"})
            continue
        if calibrated is None:
            calibrated = case_sets(arm, sets)
        on = None
        for i in members:
            here = sets.vanishing(result.solutions[i].q, NEAR)
            on = here if on is None else [k for k in on if k in here]
        on = on or []
        chosen = [k for k in on if k in calibrated.get(case, ())] or on
        if chosen:
            entries.append({**entry, "singular_sets": [set_record(sets.sets[k]) for k in chosen], "status": "named", "reason": None})
        else:
            entries.append({**entry, "status": "none", "reason": "no singular set of the kinematics derivation holds at these solutions"
                                                                + (f" ({incomplete})" if incomplete else "")})
    return entries


def _incomplete(sets: SingularSets) -> str:
    """Why the singularity analysis behind ``sets`` may lack a set, in words; "" when it is complete."""
    details = "; ".join(sets.unfinished)
    if sets.status == "complete":
        return ""
    if sets.status == "running":
        return "the kinematics derivation's singularity analysis is still running: ask again shortly"
    what = "did not finish" if sets.status == "unfinished" else "is partial"
    return f"the kinematics derivation's singularity analysis {what}" + (f": {details}" if details else "")
