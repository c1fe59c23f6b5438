"""Fixtures for the export tests (tests/export): derivations cached for the session, random robots, a C compiler."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


@pytest.fixture(scope="session")
def answers():
    """answers(robot or built-in id, dynamics=True) -> (robot, kinematics answer, dynamics answer or None), cached."""
    from app.model import load_robot
    from app.symbolic.derivation import derive_dynamics, derive_kinematics

    cache: dict = {}

    def get(source, dynamics: bool = True):
        robot = load_robot(source)
        key = (robot.name, str(robot.spec), dynamics)
        if key not in cache:
            kinematics = derive_kinematics(robot)
            cache[key] = (robot, kinematics, derive_dynamics(robot) if dynamics and robot.has_dynamics else None)
        return cache[key]

    return get
