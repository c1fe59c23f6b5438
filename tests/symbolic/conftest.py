"""Shared fixtures for the symbolic-core tests (tests/symbolic).

Expensive symbolic derivations are cached per robot for the whole session,
so several tests can check different properties of one derivation.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:  # so that `tests.oracles` and `tests.symbolic.support` import under plain `pytest`
    sys.path.insert(0, str(ROOT))


@pytest.fixture(scope="session")
def builtin():
    """builtin(robot_id) -> the loaded Robot (cached)."""
    from app.model import load_robot

    cache: dict = {}

    def get(robot_id: str):
        if robot_id not in cache:
            cache[robot_id] = load_robot(robot_id)
        return cache[robot_id]

    return get


@pytest.fixture(scope="session")
def kinematics_of(builtin):
    """kinematics_of(robot_id) -> derive_kinematics(...) of a built-in robot (cached)."""
    from app.symbolic.derivation import derive_kinematics

    cache: dict = {}

    def get(robot_id: str):
        if robot_id not in cache:
            cache[robot_id] = derive_kinematics(builtin(robot_id))
        return cache[robot_id]

    return get


@pytest.fixture(scope="session")
def dynamics_of(builtin):
    """dynamics_of(robot_id) -> derive_dynamics(...) of a built-in robot (cached)."""
    from app.symbolic.derivation import derive_dynamics

    cache: dict = {}

    def get(robot_id: str):
        if robot_id not in cache:
            cache[robot_id] = derive_dynamics(builtin(robot_id))
        return cache[robot_id]

    return get
