"""app.numeric.kernels: compiled kernels give the direct algorithms' answer, to 1e-10, on random robots and states.

The direct algorithms of app.numeric are the reference here (they are themselves checked against Newton–Euler,
Pinocchio and the Robotics Toolbox elsewhere); a kernel is read back from dhlab's symbolic derivations, a
different computation (simplified closed forms compiled by LLVM), so agreement is a real check of both.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.model import load_robot
from app.numeric import kernels
from app.numeric.evaluate import compiled_robot, evaluate
from app.symbolic.derivation import derive_dynamics, derive_kinematics

try:
    from numeric_support import assert_same_answer, random_q
    from test_numeric_evaluate import random_specs
except ModuleNotFoundError:  # pragma: no cover - tests/numeric not on sys.path
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from numeric_support import assert_same_answer, random_q
    from test_numeric_evaluate import random_specs

SMALL_BUILTINS = ["planar-2r", "planar-2r-remote", "planar-3r", "cartesian-3p", "scara"]  # derived in seconds


@functools.cache
def derivations(robot_id: str):
    robot = load_robot(robot_id)
    return derive_kinematics(robot), derive_dynamics(robot) if robot.has_dynamics else None


def both_answers(robot, kernel, states):
    """(compiled, direct) evaluate answers at each (q, qd, qdd, parameters, christoffel) of ``states``."""
    key = kernels.robot_key(robot)
    kernels.install(key, kernel)
    try:
        compiled = [evaluate(robot, *state) for state in states]
    finally:
        kernels.forget(key)
    assert kernels.kernel_for(key) is None
    direct = [evaluate(robot, *state) for state in states]
    return compiled, direct


def random_states(robot, rng, count, parameters=None):
    model = compiled_robot(robot, parameters)
    n = robot.dof
    return [(random_q(model, rng).tolist(), rng.uniform(-2, 2, n).tolist(), rng.uniform(-2, 2, n).tolist(), parameters, bool(i % 2))
            for i in range(count)]


@pytest.mark.parametrize("robot_id", SMALL_BUILTINS)
def test_compiled_answer_is_the_direct_one_for_builtin_robots(robot_id):
    robot = load_robot(robot_id)
    kinematics, dynamics = derivations(robot_id)
    kernel = kernels.build_kernel(robot, kinematics, dynamics)
    rng = np.random.default_rng(14)
    states = random_states(robot, rng, 40)
    # other parameter values: the kernel takes them as inputs, compiled once per robot
    name, value = sorted(robot.parameters.items())[0]
    states += random_states(robot, rng, 10, {name: 1.5 * value + 0.1})
    # singular and boundary configurations: q = 0 (planar arms stretched out), the limits
    model = compiled_robot(robot)
    states += [([0.0] * robot.dof, None, None, None, False), ([lo for lo, _ in model.limits], None, None, None, True)]
    compiled, direct = both_answers(robot, kernel, states)
    for a, b in zip(compiled, direct):
        assert_same_answer(a, b, 1e-10)


def small_specs():
    return random_specs().filter(lambda spec: len(spec["joints"]) <= 3)


# derandomized: a fresh random draw now and then is a 3-joint arm whose Christoffel symbols sympy simplifies for
# minutes (358 s in one run), which tests sympy, not the kernels; these 12 fixed draws include a 3R and a 3P with links
@settings(max_examples=12, deadline=None, database=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(spec=small_specs(), seed=st.integers(0, 2**32 - 1))
def test_compiled_answer_is_the_direct_one_for_random_robots(spec, seed):
    if spec["links"] is None:
        del spec["links"]
    robot = load_robot(spec)
    kernel = kernels.build_kernel(robot, derive_kinematics(robot), derive_dynamics(robot) if robot.has_dynamics else None)
    states = random_states(robot, np.random.default_rng(seed), 30)
    compiled, direct = both_answers(robot, kernel, states)
    for a, b in zip(compiled, direct):
        assert_same_answer(a, b, 1e-10)


def test_a_kernel_that_disagrees_is_refused():
    robot = load_robot("planar-2r")
    kinematics, dynamics = derivations("planar-2r")
    wrong = {**dynamics, "D": {**dynamics["D"], "entries": [row[:] for row in dynamics["D"]["entries"]]}}
    wrong["D"]["entries"][1][1] = "I2 + lc2**2*m2 + 0.001"  # a printed-solution slip
    with pytest.raises(ValueError, match="disagree"):
        kernels.build_kernel(robot, kinematics, wrong)


def test_a_closed_chain_keeps_the_direct_path():
    robot = load_robot("five-bar-parallelogram")
    with pytest.raises(ValueError, match="direct"):
        kernels.build_kernel(robot, {"A": []}, None)


def test_a_non_finite_kernel_value_is_reported_like_the_direct_path():
    # d2 = q2² overflows for q2 = 1e200 on either path; the direct path names what is not finite
    spec = {"joints": [{"type": "R", "a": "1", "theta": "q1"}, {"type": "P", "d": "q2**2", "a": "0.5"}]}
    robot = load_robot(spec)
    kernel = kernels.build_kernel(robot, derive_kinematics(robot))
    compiled, direct = both_answers(robot, kernel, [([0.3, 0.2], None, None, None, False)])
    assert_same_answer(compiled[0], direct[0])
    key = kernels.robot_key(robot)
    kernels.install(key, kernel)
    try:
        for where in ([0.1, 1e200], [float("nan"), 0.0]):
            with pytest.raises(ValueError) as compiled_error:
                evaluate(robot, where)
            kernels.forget(key)
            with pytest.raises(ValueError) as direct_error:
                evaluate(robot, where)
            assert str(compiled_error.value) == str(direct_error.value)
            kernels.install(key, kernel)
    finally:
        kernels.forget(key)


def test_the_kernel_travels_from_a_worker():
    import pickle

    robot = load_robot("planar-2r")
    kernel = pickle.loads(pickle.dumps(kernels.build_kernel(robot, *derivations("planar-2r"))))
    compiled, direct = both_answers(robot, kernel, random_states(robot, np.random.default_rng(3), 5))
    for a, b in zip(compiled, direct):
        assert_same_answer(a, b, 1e-10)


def test_evaluate_asks_once_per_robot_for_a_kernel():
    asked = []
    robot = load_robot("planar-3r")
    kernels.forget(kernels.robot_key(robot))
    kernels.listen(lambda robot, key: asked.append(key))
    try:
        for _ in range(3):
            evaluate(robot, [0.1, 0.2, 0.3])
    finally:
        kernels.listen(None)
    assert asked == [kernels.robot_key(robot)]
