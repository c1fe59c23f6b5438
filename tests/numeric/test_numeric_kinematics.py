"""Forward kinematics, the geometric Jacobian and batch mode of app.numeric, against independent references."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.model import load_robot
from app.numeric import NumericRobot

try:
    from numeric_support import BUILTIN, NONLINEAR, Reference, close, oracles, random_q, robot_from_numeric
except ModuleNotFoundError:  # pragma: no cover - tests/numeric not on sys.path (e.g. --import-mode=importlib)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from numeric_support import BUILTIN, NONLINEAR, Reference, close, oracles, random_q, robot_from_numeric

SETTINGS = settings(max_examples=15, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])

_compiled: dict[str, tuple[NumericRobot, Reference]] = {}


def builtin(robot_id: str) -> tuple[NumericRobot, Reference]:
    if robot_id not in _compiled:
        robot = load_robot(robot_id)
        _compiled[robot_id] = (NumericRobot.from_robot(robot), Reference(robot))
    return _compiled[robot_id]


# random oracle robots: 2-7 joints, both conventions, R/P mixes
RANDOM_TYPES = ["RR", "PR", "RP", "RRR", "PRP", "RRRR", "RPRRP", "RRRRRR", "PRRRRR", "RRPRRRR", None, None]
RANDOM_CASES = [(conv, i, t) for conv in ("standard", "modified") for i, t in enumerate(RANDOM_TYPES)]


def random_case(conv, i, types):
    rng = np.random.default_rng(7000 + 100 * (conv == "modified") + i)
    n = len(types) if types else int(rng.integers(2, 8))
    r = oracles.random_robot(rng, n, conv, types=types)
    return r, rng.uniform(-math.pi, math.pi, n)


def _id(case):
    conv, i, t = case
    return f"{conv}-{i}-{t or 'mix'}"


# --------------------------------------------------------------------------------------------
# built-in robots
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("robot_id", BUILTIN)
@SETTINGS
@given(seed=st.integers(0, 2**32 - 1))
def test_frames_equal_product_of_dh_matrices(robot_id, seed):
    numeric, ref = builtin(robot_id)
    q = random_q(numeric, np.random.default_rng(seed))
    frames = numeric.frames(q)
    expected = ref.frames(q)
    assert frames.shape == (numeric.n, 4, 4)
    for k in range(numeric.n):
        close(frames[k], expected[k], 1e-12)
    close(numeric.end_pose(q), expected[-1], 1e-12)
    close(frames[:, 3], np.tile([0, 0, 0, 1.0], (numeric.n, 1)), 0)


@pytest.mark.parametrize("robot_id", BUILTIN)
@SETTINGS
@given(seed=st.integers(0, 2**32 - 1))
def test_jacobian_equals_finite_differences(robot_id, seed):
    numeric, ref = builtin(robot_id)
    q = random_q(numeric, np.random.default_rng(seed))
    J = numeric.jacobian(q)
    assert J.shape == (6, numeric.n)
    close(J, ref.tool_jacobian(q), 1e-8)
    frames, J2 = numeric.frames_and_jacobian(q)
    close(J2, J, 0)
    close(frames, numeric.frames(q), 0)


def test_remote_drive_jacobian_closed_form():
    # theta2 = q2 - q1: x = l1 c1 + l2 c2, y = l1 s1 + l2 s2, link 2's angle is q2
    numeric, _ = builtin("planar-2r-remote")
    q1, q2 = 0.4, -1.1
    J = numeric.jacobian([q1, q2])
    l1, l2 = 1.0, 0.8
    expected = np.zeros((6, 2))
    expected[:2] = [[-l1 * math.sin(q1), -l2 * math.sin(q2)], [l1 * math.cos(q1), l2 * math.cos(q2)]]
    expected[5] = [0.0, 1.0]
    close(J, expected, 1e-14)


def test_stanford_prismatic_column():
    numeric, _ = builtin("stanford")
    q = [0.3, 0.7, 0.5, 0.1, -0.4, 0.9]
    frames = numeric.frames(q)
    J = numeric.jacobian(q)
    close(J[:3, 2], frames[1][:3, 2], 1e-15)  # along z2
    close(J[3:, 2], np.zeros(3), 0)


# --------------------------------------------------------------------------------------------
# random robots against the Robotics Toolbox and finite differences
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", RANDOM_CASES, ids=_id)
def test_random_robot_kinematics_vs_rtb(case):
    r, q = random_case(*case)
    robot = robot_from_numeric(r)
    numeric = NumericRobot.from_robot(robot)
    T = numeric.end_pose(q)
    close(T, oracles.rtb_fk(r, q), 1e-12)
    close(numeric.frames(q)[-1], oracles.first_principles_fk(r, q), 1e-12)
    J = numeric.jacobian(q)
    close(J, oracles.rtb_jacob0(r, q), 1e-12)
    close(J, Reference(robot).tool_jacobian(q), 1e-8)


# --------------------------------------------------------------------------------------------
# batch mode
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("robot_id", BUILTIN)
def test_batch_equals_per_call(robot_id):
    numeric, _ = builtin(robot_id)
    rng = np.random.default_rng(11)
    Q = np.array([random_q(numeric, rng) for _ in range(25)])
    Q[0, :] = 0.0
    out = numeric.batch_kinematics(Q)
    assert out.T.shape == (25, 4, 4) and out.jacobian.shape == (25, 6, numeric.n) and out.manipulability.shape == (25,)
    for k, q in enumerate(Q):
        close(out.T[k], numeric.end_pose(q), 1e-13)
        close(out.jacobian[k], numeric.jacobian(q), 1e-13)
        assert abs(out.manipulability[k] - numeric.manipulability(q)) <= 1e-10 * max(1.0, numeric.manipulability(q))
    T, J, mu = out  # a tuple too
    assert T is out.T


@pytest.mark.parametrize("case", RANDOM_CASES[::3], ids=_id)
def test_batch_equals_per_call_random(case):
    r, _ = random_case(*case)
    numeric = NumericRobot.from_robot(robot_from_numeric(r))
    Q = np.random.default_rng(5).uniform(-3, 3, (10, r.n))
    out = numeric.batch_kinematics(Q)
    for k, q in enumerate(Q):
        close(out.T[k], numeric.end_pose(q), 1e-13)
        close(out.jacobian[k], numeric.jacobian(q), 1e-13)


def test_batch_rejects_bad_shapes():
    numeric, _ = builtin("planar-2r")
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        numeric.batch_kinematics(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="finite"):
        numeric.batch_kinematics(np.array([[0.0, np.nan]]))
    assert numeric.batch_kinematics(np.zeros((0, 2))).T.shape == (0, 4, 4)


# --------------------------------------------------------------------------------------------
# cells that are not affine in q, parameters, errors
# --------------------------------------------------------------------------------------------


def test_nonlinear_cells_jacobian_and_batch():
    robot = load_robot(NONLINEAR)
    numeric = NumericRobot.from_robot(robot)
    assert not numeric.compiled.affine
    ref = Reference(robot)
    rng = np.random.default_rng(3)
    Q = rng.uniform(-1.5, 1.5, (8, 3))
    out = numeric.batch_kinematics(Q)
    for k, q in enumerate(Q):
        close(numeric.frames(q)[-1], ref.frames(q)[-1], 1e-12)
        close(numeric.jacobian(q), ref.tool_jacobian(q), 1e-8)
        close(out.T[k], numeric.end_pose(q), 1e-13)
        close(out.jacobian[k], numeric.jacobian(q), 1e-13)


def test_parameters_override_and_missing_values():
    robot = load_robot("planar-2r")
    longer = NumericRobot.from_robot(robot, {"l1": 2.0, "l2": 1.0})
    close(longer.end_pose([0, 0])[:3, 3], [3.0, 0, 0], 1e-15)
    assert longer.parameters["l1"] == 2.0 and longer.parameters["lc1"] == 0.5
    with pytest.raises(ValueError, match="joint variable"):
        NumericRobot.from_robot(robot, {"q2": 1.0})
    with pytest.raises(ValueError, match="no parameter 'L9'"):
        NumericRobot.from_robot(robot, {"L9": 1.0})
    with pytest.raises(ValueError, match="finite"):
        NumericRobot.from_robot(robot, {"l1": math.inf})
    spec = {"joints": [{"type": "R", "a": "L1"}, {"type": "R", "a": "L2", "d": "h"}]}
    with pytest.raises(ValueError, match="parameters L1, L2, h"):
        NumericRobot.from_robot(load_robot(spec))
    numeric = NumericRobot.from_robot(load_robot(spec), {"L1": 1.0, "L2": 1.0, "h": 0.5})
    close(numeric.end_pose([0, 0])[:3, 3], [2.0, 0.0, 0.5], 1e-15)


@pytest.mark.parametrize(
    "q, message",
    [
        ([0.1], "must have 2 values"),
        ([0.1, 0.2, 0.3], "must have 2 values"),
        ([0.1, math.nan], r"q\[2\] must be a finite number"),
        ([math.inf, 0.0], r"q\[1\] must be a finite number"),
        ([0.1, "x"], r"q\[2\] must be a number"),
        ([True, 0.0], r"q\[1\] must be a number"),
        ("ab", "list of 2 numbers"),
        (np.zeros((2, 1)), "vector"),
    ],
)
def test_bad_q_raises_clear_value_error(q, message):
    numeric, _ = builtin("planar-2r")
    with pytest.raises(ValueError, match=message):
        numeric.frames(q)


def test_numpy_and_integer_q_accepted():
    numeric, _ = builtin("planar-2r")
    close(numeric.frames(np.array([0, 1]))[-1], numeric.frames([0.0, 1.0])[-1], 0)
    close(numeric.frames((0, np.float32(1)))[-1], numeric.frames([0.0, 1.0])[-1], 1e-7)


def test_domain_errors_become_value_errors():
    spec = {"joints": [{"type": "R", "a": "sqrt(q1)", "theta": "q1"}]}
    numeric = NumericRobot.from_robot(load_robot(spec))
    close(numeric.end_pose([0.25])[:3, 3], [0.5 * math.cos(0.25), 0.5 * math.sin(0.25), 0.0], 1e-15)
    with pytest.raises(ValueError, match="cannot be evaluated"):
        numeric.frames([-1.0])


def test_constant_motions_are_marked_and_exact():
    c = NumericRobot.from_robot(load_robot("puma560")).compiled
    assert len(c.variable_exprs) == 6  # only the six θ_i vary
    # alpha = ±pi/2 is an exact quarter turn: zeros are exact zeros
    T = NumericRobot.from_robot(load_robot("puma560")).end_pose([0.0] * 6)
    assert T[2, 0] == 0.0 and T[0, 1] == 0.0


def _fd_jacobian_derivative(numeric, q, h=1e-6):
    q = np.asarray(q, float)
    out = []
    for j in range(numeric.n):
        e = np.zeros(numeric.n)
        e[j] = h
        out.append((numeric.jacobian(q + e) - numeric.jacobian(q - e)) / (2 * h))
    return np.array(out)


@pytest.mark.parametrize("robot_id", BUILTIN + ["nonlinear"])
def test_jacobian_derivative_equals_finite_differences(robot_id):
    robot = load_robot(NONLINEAR if robot_id == "nonlinear" else robot_id)
    numeric = NumericRobot.from_robot(robot)
    rng = np.random.default_rng(17)
    for _ in range(4):
        q = rng.uniform(-1.2, 1.2, numeric.n) if robot_id == "nonlinear" else random_q(numeric, rng)
        dJ = numeric.jacobian_derivative(q)
        assert dJ.shape == (numeric.n, 6, numeric.n)
        close(dJ, _fd_jacobian_derivative(numeric, q), 1e-7)


@pytest.mark.parametrize("case", RANDOM_CASES[1::3], ids=_id)
def test_jacobian_derivative_random_robots(case):
    r, q = random_case(*case)
    numeric = NumericRobot.from_robot(robot_from_numeric(r))
    close(numeric.jacobian_derivative(q), _fd_jacobian_derivative(numeric, q), 1e-7)
