"""Singular values, rank, manipulability, condition number and the near-singular flag."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.model import load_robot
from app.numeric import NumericRobot
from app.numeric.metrics import CONDITION_CAP, NEAR_SINGULAR_DISTANCE, choose_task_rows

try:
    from numeric_support import BUILTIN, close, random_q
except ModuleNotFoundError:  # pragma: no cover - tests/numeric not on sys.path (e.g. --import-mode=importlib)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from numeric_support import BUILTIN, close, random_q

ROBOTS = {robot_id: NumericRobot.from_robot(load_robot(robot_id)) for robot_id in BUILTIN}


@pytest.mark.parametrize(
    "robot_id, rows, task",
    [
        ("planar-2r", (0, 1, 5), (0, 1)),
        ("planar-2r-remote", (0, 1, 5), (0, 1)),
        ("five-bar-parallelogram", (0, 1, 5), (0, 1)),
        ("planar-3r", (0, 1, 5), (0, 1, 5)),
        ("cartesian-3p", (0, 1, 2), (0, 1, 2)),
        ("scara", (0, 1, 2, 5), (0, 1, 2, 5)),
        ("puma560", tuple(range(6)), tuple(range(6))),
        ("stanford", tuple(range(6)), tuple(range(6))),
        ("articulated-6r-spherical-wrist", tuple(range(6)), tuple(range(6))),
    ],
)
def test_rows_in_use(robot_id, rows, task):
    robot = ROBOTS[robot_id]
    assert robot.rows_in_use == rows
    assert robot.task_rows == task


def test_task_row_rule():
    assert choose_task_rows((0, 1, 2, 3, 4, 5), 2) == (0, 1, 2, 3, 4, 5)  # a 3D arm with 2 joints: all rows, det(JᵀJ)
    assert choose_task_rows((0, 1, 2, 3, 4, 5), 3) == (0, 1, 2)
    assert choose_task_rows((0, 1, 5), 4) == (0, 1, 5)  # redundant planar arm


@settings(max_examples=30, deadline=None, database=None)
@given(q1=st.floats(-3, 3), q2=st.floats(-3, 3))
def test_planar_2r_manipulability_closed_form(q1, q2):
    robot = ROBOTS["planar-2r"]
    m = robot.metrics([q1, q2])
    assert m.manipulability == pytest.approx(1.0 * 0.8 * abs(math.sin(q2)), abs=1e-12)
    J = robot.jacobian([q1, q2])[[0, 1]]
    close(m.singular_values, np.linalg.svd(J, compute_uv=False), 1e-12)
    assert len(m.singular_values) == 2
    assert m.near_singular == (m.rank < 2 or m.singularity_distance < NEAR_SINGULAR_DISTANCE)
    assert 1.0 <= m.condition_number <= CONDITION_CAP


def test_planar_2r_singular_at_straight_elbow():
    robot = ROBOTS["planar-2r"]
    for q in ([0.3, 0.0], [1.0, math.pi], [0.0, 1e-9]):
        m = robot.metrics(q)
        assert m.near_singular
        assert m.rank == 1
        assert m.condition_number == CONDITION_CAP or m.condition_number > 1e8
        assert m.warnings and m.warnings[0].startswith("singular configuration")
    m = robot.metrics([0.3, 0.02])
    assert m.near_singular and m.rank == 2 and m.warnings[0].startswith("near a singularity")
    assert not robot.near_singular([0.3, 1.2])
    assert robot.warnings([0.3, 1.2]) == []
    assert robot.rank([0.3, 1.2]) == 2


@pytest.mark.parametrize("q2", [0.01, -0.03, 0.08, 0.2, math.pi - 0.05])
def test_planar_2r_distance_to_singularity_is_the_elbow_angle(q2):
    m = ROBOTS["planar-2r"].metrics([0.7, q2])
    expected = min(abs(q2), abs(math.pi - q2))
    assert m.singularity_distance == pytest.approx(expected, rel=0.05)
    assert m.near_singular == (expected < math.radians(5))


@pytest.mark.parametrize("robot_id", ["articulated-6r-spherical-wrist", "puma560", "stanford"])
@pytest.mark.parametrize("degrees", [0.5, 2.0, 4.0, 7.0])
def test_wrist_distance_to_singularity_is_q5(robot_id, degrees):
    q = [0.3, 0.6, -1.0 if robot_id != "stanford" else 0.8, 0.5, math.radians(degrees), -0.4]
    m = ROBOTS[robot_id].metrics(q)
    if degrees < 5:  # first order: accurate close to the singularity, an estimate further away
        assert math.degrees(m.singularity_distance) == pytest.approx(degrees, rel=0.1)
    else:
        assert math.degrees(m.singularity_distance) > 5
    assert m.near_singular == (degrees < 5)


def test_articulated_wrist_singularity():
    robot = ROBOTS["articulated-6r-spherical-wrist"]
    generic = [0.3, 0.6, -1.0, 0.5, 0.9, -0.4]
    assert not robot.near_singular(generic)
    assert robot.rank(generic) == 6
    wrist = list(generic)
    wrist[4] = 0.0
    m = robot.metrics(wrist)
    assert m.near_singular and m.rank == 5
    assert m.manipulability < 1e-15
    assert m.condition_number == CONDITION_CAP
    # elbow singularity s3 = 0
    elbow = list(generic)
    elbow[2] = 0.0
    assert robot.near_singular(elbow)


def test_puma_generic_pose_not_near_singular():
    robot = ROBOTS["puma560"]
    assert not robot.near_singular([0.1, -0.5, 0.3, 0.4, 0.9, 0.6])
    assert robot.near_singular([0.1, -0.5, 0.3, 0.4, 0.0, 0.6])


def test_cartesian_never_singular():
    robot = ROBOTS["cartesian-3p"]
    for q in ([0, 0, 0], [0.5, 0.2, 0.9]):
        m = robot.metrics(q)
        assert m.rank == 3 and not m.near_singular
        assert m.manipulability == pytest.approx(1.0)
        assert m.condition_number == pytest.approx(1.0)


def test_metrics_do_not_depend_on_units():
    robot = load_robot("planar-2r")
    metres = NumericRobot.from_robot(robot)
    millimetres = NumericRobot.from_robot(robot, {"l1": 1000.0, "l2": 800.0, "lc1": 500.0, "lc2": 400.0})
    for q in ([0.2, 0.03], [0.2, 0.5], [1.0, 0.0]):
        a, b = metres.metrics(q), millimetres.metrics(q)
        assert (a.near_singular, a.rank) == (b.near_singular, b.rank)
        close(a.scaled_singular_values, b.scaled_singular_values, 1e-12)
        assert b.manipulability == pytest.approx(1e6 * a.manipulability, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("robot_id", BUILTIN)
def test_metrics_consistent_on_builtin_robots(robot_id):
    robot = ROBOTS[robot_id]
    rng = np.random.default_rng(2)
    for _ in range(10):
        q = random_q(robot, rng)
        m = robot.metrics(q)
        J = robot.jacobian(q)[list(robot.task_rows)]
        sv = np.linalg.svd(J, compute_uv=False)
        close(m.singular_values, sv, 1e-12)
        assert m.manipulability == pytest.approx(float(np.prod(sv)), rel=1e-9, abs=1e-14)
        if J.shape[0] <= J.shape[1]:
            assert m.manipulability == pytest.approx(math.sqrt(max(np.linalg.det(J @ J.T), 0.0)), rel=1e-6, abs=1e-9)
        assert 0 <= m.rank <= min(J.shape)
        assert math.isfinite(m.condition_number) and m.condition_number >= 1.0
        assert isinstance(m.near_singular, bool)
        assert robot.characteristic_length(q) > 0


def test_joint_limit_warning():
    robot = ROBOTS["scara"]
    warnings = robot.warnings([0.0, 1.0, 0.5, 0.0])
    assert any("q3 = 0.5 is outside its limits [0, 0.2]" in w for w in warnings)


def test_singular_values_match_numpy_and_a_jacobian_not_finite_is_a_value_error():
    """The metrics' SVD (LAPACK dgesdd through scipy) gives numpy's σ_i; a NaN in J is a ValueError, as numpy's is."""
    from app.numeric.metrics import measures_of_jacobian

    rng = np.random.default_rng(5)
    J, dJ = rng.normal(size=(6, 6)), rng.normal(size=(6, 6, 6))
    m = measures_of_jacobian(J, dJ, range(6), [False] * 6, 1.0)
    assert np.allclose(m.singular_values, np.linalg.svd(J, compute_uv=False), rtol=1e-13, atol=0)
    assert m.manipulability == pytest.approx(abs(np.linalg.det(J)), rel=1e-12)
    J[2, 3] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        measures_of_jacobian(J, dJ, range(6), [False] * 6, 1.0)
