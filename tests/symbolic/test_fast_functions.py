"""Generated fast functions agree with the direct numeric algorithms (an independent implementation)."""

import numpy as np
import pytest

from app.model import load_robot
from app.numeric.numeric_robot import NumericRobot
from app.symbolic.fast_functions import dynamics_function, kinematics_function

KINEMATICS_ROBOTS = [
    "planar-2r",
    "planar-2r-remote",
    "five-bar-parallelogram",
    "cartesian-3p",
    "scara",
    "stanford",
    "puma560",
    "articulated-6r-spherical-wrist",
]
DYNAMICS_ROBOTS = ["planar-2r", "planar-2r-remote", "five-bar-parallelogram", "planar-3r", "scara"]


def random_states(robot, count, rng):
    lows = np.array([j.limits[0] for j in robot.joints])
    highs = np.array([j.limits[1] for j in robot.joints])
    for _ in range(count):
        yield rng.uniform(lows, highs), rng.uniform(-2, 2, robot.dof), rng.uniform(-2, 2, robot.dof)


@pytest.mark.parametrize("robot_id", KINEMATICS_ROBOTS)
def test_generated_kinematics_match_direct_algorithm(robot_id):
    robot = load_robot(robot_id)
    fast = kinematics_function(robot)
    direct = NumericRobot.from_robot(robot)
    for q, _, _ in random_states(robot, 10, np.random.default_rng(5)):
        frames, J = fast(list(q))
        expected_frames, expected_J = direct.frames_and_jacobian(q)
        np.testing.assert_allclose(np.array(frames), expected_frames, atol=1e-12)
        np.testing.assert_allclose(np.array(J), expected_J, atol=1e-12)


@pytest.mark.parametrize("robot_id", DYNAMICS_ROBOTS)
def test_generated_dynamics_match_newton_euler(robot_id):
    robot = load_robot(robot_id)
    fast = dynamics_function(robot)
    direct = NumericRobot.from_robot(robot)
    for q, qd, qdd in random_states(robot, 10, np.random.default_rng(6)):
        D, C, phi, tau = fast(list(q), list(qd), list(qdd))
        np.testing.assert_allclose(D, direct.inertia_matrix(q), atol=1e-10)
        np.testing.assert_allclose(C, direct.coriolis_matrix(q, qd), atol=1e-10)
        np.testing.assert_allclose(phi, direct.gravity_vector(q), atol=1e-10)
        np.testing.assert_allclose(tau, direct.rnea(q, qd, qdd), atol=1e-9)


def test_missing_parameter_is_named():
    robot = load_robot({"joints": [{"type": "R", "a": "l1"}]})
    with pytest.raises(ValueError, match="l1"):
        kinematics_function(robot)
