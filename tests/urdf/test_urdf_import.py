"""URDF import against independent readers: yourdfpy's forward kinematics and Pinocchio's dynamics of shipped arms.

For each arm: base · T0^n(q) · tool of the imported DH robot (app.numeric) equals yourdfpy's pose of the tip at
random configurations to 1e-9, in both conventions; where the file gives inertials, D(q) and τ(q, q̇, q̈) equal
Pinocchio's (the chain's joints; off-chain joints locked at zero) to 1e-6.  The steps name the case of every
pair of axes.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.model import robot_from_spec
from app.numeric.numeric_robot import NumericRobot
from app.symbolic.frames import import_urdf

from .support import ARMS_KINEMATIC, ARMS_WITH_INERTIALS, load_yourdfpy, pinocchio_dynamics, random_q, shipped_urdf, urdf_fk

CONFIGURATIONS = 5


def matrix(answer_matrix) -> np.ndarray:
    if answer_matrix is None:
        return np.eye(4)
    return np.array([[float(entry) for entry in row] for row in answer_matrix["entries"]])


def limits_of(robot):
    return [(max(lo, -3.0), min(hi, 3.0)) for lo, hi in (j.limits for j in robot.joints)]


@pytest.mark.parametrize("convention", ["standard", "modified"])
@pytest.mark.parametrize("path, tip", ARMS_WITH_INERTIALS + ARMS_KINEMATIC, ids=lambda v: getattr(v, "stem", v))
def test_imported_table_reproduces_the_urdf_pose(path, tip, convention):
    text = shipped_urdf(path)
    answer = import_urdf(text, tip, convention)
    robot = robot_from_spec(answer["robot"])
    assert robot.convention == convention and answer["same_T"], answer["max_deviation"]
    numeric = NumericRobot.from_robot(robot)
    base, tool = matrix(answer["base"]), matrix(answer["tool"])
    model = load_yourdfpy(text)
    for seed in range(CONFIGURATIONS):
        q = random_q(robot.dof, seed, limits_of(robot))
        expected = urdf_fk(model, dict(zip(answer["joints"], q)), answer["tip"])
        np.testing.assert_allclose(base @ numeric.end_pose(q) @ tool, expected, atol=1e-9, rtol=0)


@pytest.mark.parametrize("path, tip", ARMS_WITH_INERTIALS, ids=lambda v: getattr(v, "stem", v))
def test_imported_dynamics_equal_pinocchios(path, tip):
    text = shipped_urdf(path)
    answer = import_urdf(text, tip)
    robot = robot_from_spec(answer["robot"])
    assert robot.has_dynamics
    numeric = NumericRobot.from_robot(robot)
    for seed in range(3):
        q, qd, qdd = (random_q(robot.dof, 10 * seed + k, limits_of(robot)) for k in range(3))
        D, tau = pinocchio_dynamics(text, answer["joints"], q, qd, qdd)
        np.testing.assert_allclose(numeric.inertia_matrix(q), D, atol=1e-6, rtol=0)
        np.testing.assert_allclose(numeric.rnea(q, qd, qdd), tau, atol=1e-6, rtol=0)


def test_ur5_steps_name_each_case_and_the_table_is_the_textbooks():
    from .support import EXAMPLE_ROBOT_DATA

    answer = import_urdf(shipped_urdf(EXAMPLE_ROBOT_DATA / "ur_description/urdf/ur5_robot.urdf"))
    titles = [step["title"] for step in answer["steps"]]
    # UR5 at zero: the shoulder axes meet, the three pitch axes are parallel, the wrist axes meet pairwise
    cases = [title.split(" are ")[1].split(";")[0] for title in titles if title.startswith("Step 3.")]
    assert cases == ["intersecting", "parallel", "parallel", "intersecting", "intersecting"], cases
    assert answer["tip"] == "wrist_3_link" and answer["joints"][0] == "shoulder_pan_joint"
    values = answer["robot"]["parameters"]
    # the published UR5 lengths (Universal Robots' DH parameters): d1, a2, a3, d4, d5
    assert sorted(round(abs(v), 6) for v in values.values()) == sorted([0.089159, 0.425, 0.39225, 0.10915, 0.09465])
    assert all(step["latex"] for step in answer["steps"])
    assert answer["frames"]["axes"] and len(answer["frames"]["frames"]) == 7
