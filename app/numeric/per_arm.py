"""What is computed once per compiled arm and shared by every page session, room stage and request showing it.

``compiled_robot`` caches one :class:`~app.numeric.numeric_robot.NumericRobot` per robot, so keying on it (weakly: an arm
nobody shows any more takes its entries with it) lets a room's followers and the REST routes share the work.
"""

from __future__ import annotations

import json
import threading
import weakref
from typing import Any

from app.model.robot import Robot
from app.numeric.metrics import home_configuration
from app.numeric.singular_sets import SingularSets

_shared_lock = threading.Lock()
_homes: weakref.WeakKeyDictionary[Any, tuple[float, ...]] = weakref.WeakKeyDictionary()
_sets: weakref.WeakKeyDictionary[Any, dict[str, SingularSets]] = weakref.WeakKeyDictionary()
SETS_PER_ARM = 4  # derivations remembered per compiled arm (one, unless its cache entry changes)


def home_of(arm: Any) -> list[float]:
    """``home_configuration`` of a compiled arm, computed once per arm: every page session showing the same robot
    shares the :class:`NumericRobot` (``compiled_robot`` caches it), so a room's followers share this too."""
    with _shared_lock:
        home = _homes.get(arm)
    if home is None:
        home = tuple(home_configuration(arm.compiled))
        with _shared_lock:
            _homes[arm] = home
    return list(home)


def singular_sets_of(robot: Robot, arm: Any, singularity: dict[str, Any]) -> SingularSets:
    """The named singular sets of ``robot`` (compiled as ``arm``) from its derivation, built once per arm and
    derivation (parsing and lambdifying the factors takes milliseconds; a room's followers all ask for the same).
    A :class:`SingularSets` is read-only, so sessions share it."""
    key = json.dumps(singularity, sort_keys=True, separators=(",", ":"))
    with _shared_lock:
        sets = _sets.get(arm, {}).get(key)
    if sets is None:
        sets = SingularSets.from_derivation(robot, singularity, arm.parameters, length=arm.characteristic_length(home_of(arm)))
        with _shared_lock:
            known = _sets.setdefault(arm, {})
            if len(known) >= SETS_PER_ARM:
                known.pop(next(iter(known)))
            known[key] = sets
    return sets
