"""The SCARA family and Cartesian arms in closed form (app.numeric.ik_closed), checked against independent references.

* forward kinematics of every solution by the textbook DH product (numeric_support.Reference, not the app);
* the known counts: a SCARA (parallel revolute axes and a lift along them) has the two-link problem's two solutions,
  elbow up and down, in general position and one with the elbow stretched; a Cartesian arm one;
* Robotics Toolbox's ``ikine_LM`` started near each of our solutions converging back to it;
* random tables of both kinds, the lift anywhere in the chain, in both conventions.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from app.model import load_robot
from app.numeric import NumericRobot
from app.numeric.ik_closed import Cartesian, Planar, inverse_kinematics, structure_of
from tests.numeric.numeric_support import Reference
from tests.numeric.test_ik_closed import distance, random_configuration, rtb_of


def solve(robot, q):
    """Our solutions of the pose of q (by the DH product), each checked to reach it on the arm's task rows."""
    arm, reference = NumericRobot.from_robot(robot), Reference(robot)
    T = reference.frames(np.asarray(q, float))[-1]
    result = inverse_kinematics(arm, T)
    rows = list(arm.task_rows)
    for solution in result.solutions:
        reached = reference.frames(solution.q)[-1]
        error = np.concatenate([reached[:3, 3] - T[:3, 3], 0.5 * np.cross(reached[:3, :3].T, T[:3, :3].T).sum(axis=0)])
        assert np.abs(error[rows]).max() < 1e-9, (solution, reached, T)
        assert solution.residual < 1e-9
    return arm, result


@pytest.mark.parametrize(("name", "count"), [("scara", 2), ("cartesian-3p", 1)])
def test_the_builtin_arms_are_solved_in_closed_form_with_their_known_count(name, count):
    robot = load_robot(name)
    arm, reference = NumericRobot.from_robot(robot), Reference(robot)
    rng = np.random.default_rng(sum(map(ord, name)))
    for _ in range(8):
        q = random_configuration(arm, reference, rng)
        _, result = solve(robot, q)
        assert result.method == "closed-form" and result.degenerate == ()
        assert len(result.solutions) == count
        assert min(distance(arm, s.q, q) for s in result.solutions) < 1e-9, "the configuration T came from is a solution"
        assert len({tuple(sorted(s.branch.items())) for s in result.solutions}) == count
        lower, upper = np.array(arm.limits).T
        for s in result.solutions:
            assert s.within_limits == bool(np.all(np.array(s.q) >= lower - 1e-12) and np.all(np.array(s.q) <= upper + 1e-12))


def test_the_scara_elbow_up_and_down_are_mirror_images_about_the_line_to_the_target():
    robot = load_robot("scara")
    _, result = solve(robot, [0.5, -0.7, 0.1, 0.2])
    up, down = sorted(result.solutions, key=lambda s: s.branch["elbow"], reverse=True)
    assert (up.branch, down.branch) == ({"elbow": "up"}, {"elbow": "down"})
    assert up.q[1] == pytest.approx(-down.q[1], abs=1e-12) and up.q[1] < 0  # θ2 → −θ2 (Spong's ±√(1 − D²))
    assert up.q[2] == pytest.approx(down.q[2], abs=1e-15) == pytest.approx(0.1, abs=1e-15)  # one lift for both
    # the tool turns by θ1 + θ2 − θ4 (z3 points down): the same for both
    assert math.remainder((up.q[0] + up.q[1] - up.q[3]) - (down.q[0] + down.q[1] - down.q[3]), 2 * math.pi) == pytest.approx(0, abs=1e-12)


def test_the_scara_with_its_elbow_stretched_has_one_solution():
    _, result = solve(load_robot("scara"), [0.4, 0.0, 0.1, 0.3])
    assert len(result.solutions) == 1 and any("D = ±1" in note for note in result.degenerate), result.degenerate


def test_a_lift_beyond_its_limit_is_a_solution_flagged_outside_the_limits():
    _, result = solve(load_robot("scara"), [0.5, -0.7, 0.3, 0.2])  # the quill's limit is 0.2
    assert len(result.solutions) == 2 and not any(s.within_limits for s in result.solutions)
    assert all(s.q[2] == pytest.approx(0.3, abs=1e-12) for s in result.solutions)


@pytest.mark.parametrize(("name", "mask"), [("scara", [1, 1, 1, 0, 0, 1]), ("cartesian-3p", [1, 1, 1, 0, 0, 0])])
def test_robotics_toolbox_ikine_lm_from_near_each_solution_converges_to_it(name, mask):
    robot = load_robot(name)
    arm, reference = NumericRobot.from_robot(robot), Reference(robot)
    oracle = rtb_of(robot)
    rng = np.random.default_rng(11)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in range(3):
            q = random_configuration(arm, reference, rng, sigma_floor=0.05)
            T = reference.frames(q)[-1]
            assert np.abs(oracle.fkine(q).A - T).max() < 1e-12  # the same arm
            for solution in inverse_kinematics(arm, T).solutions:
                start = np.array(solution.q) + rng.uniform(-0.03, 0.03, arm.n)
                found = oracle.ikine_LM(T, q0=start, slimit=1, ilimit=200, tol=1e-14, mask=mask, joint_limits=False)
                assert found.success, (solution, found.reason)
                assert distance(arm, found.q, solution.q) < 1e-6, (found.q, solution.q)


def random_scara(rng, convention: str) -> dict:
    """Two or three revolute joints with parallel axes (twists 0 or π) and one lift along them, anywhere in the chain;
    offsets in a, d and θ.  (A modified table ends on its last joint's axis: with two revolute joints the lift comes
    last there, or the tool would sit on the elbow's axis and the arm have no elbow.)"""
    revolute = int(rng.integers(2, 4))
    kinds = ["R"] * revolute
    kinds.insert(revolute if convention == "modified" and revolute == 2 else int(rng.integers(0, revolute + 1)), "P")
    joints = []
    for i, kind in enumerate(kinds, start=1):
        joint = {"type": kind, "q": f"q{i}", "a": str(float(rng.uniform(0.2, 0.6))), "alpha": str(rng.choice(["0", "pi"]))}
        if kind == "R":
            joint.update(theta=f"q{i} + {float(rng.uniform(-1, 1))!r}", d=str(float(rng.uniform(-0.3, 0.3))), limits=[-math.pi, math.pi])
        else:
            joint.update(theta=str(float(rng.uniform(-1, 1))), d=f"q{i} + 0.1", limits=[-1.0, 1.0])
        joints.append(joint)
    return {"name": "random SCARA", "convention": convention, "joints": joints, "parameters": {}}


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_any_scara_table_is_solved_in_closed_form(convention):
    rng = np.random.default_rng(31 if convention == "standard" else 32)
    for _ in range(12):
        spec = random_scara(rng, convention)
        robot = load_robot(spec)
        arm, reference = NumericRobot.from_robot(robot), Reference(robot)
        structure = structure_of(arm)
        assert isinstance(structure, Planar) and structure.lift is not None, spec
        q = random_configuration(arm, reference, rng, sigma_floor=0.05)
        _, result = solve(robot, q)
        assert result.method == "closed-form" and result.degenerate == () and len(result.solutions) == 2, (spec, result)
        assert min(distance(arm, s.q, q) for s in result.solutions) < 1e-9
        assert {s.branch["elbow"] for s in result.solutions} == {"up", "down"}


def random_cartesian(rng, slides: int) -> dict:
    joints = [{"type": "P", "q": f"d{i}", "a": str(float(rng.uniform(-0.3, 0.3))), "d": f"d{i} + 0.05",
               "alpha": str(float(rng.choice([math.pi / 2, -math.pi / 2, rng.uniform(0.5, 2.5)]))),
               "theta": str(float(rng.choice([0.0, math.pi / 2, rng.uniform(-2, 2)]))), "limits": [0.0, 1.0]}
              for i in range(1, slides + 1)]
    return {"name": "random gantry", "convention": str(rng.choice(["standard", "modified"])), "joints": joints, "parameters": {}}


@pytest.mark.parametrize("slides", [1, 2, 3])
def test_any_cartesian_table_has_its_one_solution(slides):
    rng = np.random.default_rng(40 + slides)
    for _ in range(6):
        spec = random_cartesian(rng, slides)
        robot = load_robot(spec)
        arm = NumericRobot.from_robot(robot)
        if not isinstance(structure_of(arm), Cartesian):
            assert slides > 1  # two axes happened to be parallel: the numeric method answers (checked below)
        q = rng.uniform(0.0, 1.0, slides)
        _, result = solve(robot, q)
        assert len(result.solutions) >= 1
        assert min(distance(arm, s.q, q) for s in result.solutions) < 1e-9, (spec, result)
        if isinstance(structure_of(arm), Cartesian):
            assert result.method == "closed-form" and len(result.solutions) == 1


def test_parallel_slides_have_no_closed_form():
    joints = [{"type": "P", "q": f"d{i}", "a": "0.1", "alpha": "0", "d": f"d{i}", "theta": "0", "limits": [0.0, 1.0]} for i in (1, 2)]
    robot = load_robot({"name": "two parallel slides", "convention": "standard", "joints": joints, "parameters": {}})
    assert structure_of(NumericRobot.from_robot(robot)) is None


@pytest.mark.parametrize(("joints", "q"), [
    # a ball-screw SCARA: the quill's turn also drives the lift, d3 = q3 + 0.02 q4 (q4 + 2π is another pose)
    ([{"type": "R", "q": "q1", "a": "0.4", "alpha": "0", "d": "0.3", "theta": "q1", "limits": [-3, 3]},
      {"type": "R", "q": "q2", "a": "0.3", "alpha": "pi", "d": "0", "theta": "q2", "limits": [-3, 3]},
      {"type": "P", "q": "q3", "a": "0", "alpha": "0", "d": "q3 + 0.02*q4", "theta": "0", "limits": [0, 0.3]},
      {"type": "R", "q": "q4", "a": "0", "alpha": "0", "d": "0.05", "theta": "q4 + 2.5", "limits": [-3.1, 3.1]}], [0.5, -0.7, 0.1, 2.0]),
    # a geared shoulder, θ1 = q1/2 + 3: the angle θ1 fixes q1 only modulo 4π
    ([{"type": "R", "q": "q1", "a": "0.5", "alpha": "0", "d": "0", "theta": "0.5*q1 + 3", "limits": [-3.1, 3.1]},
      {"type": "R", "q": "q2", "a": "0.4", "alpha": "0", "d": "0", "theta": "q2", "limits": [-3.1, 3.1]}], [2.9, 0.8]),
])
def test_a_joint_that_cannot_turn_by_two_pi_is_given_within_its_limits(joints, q):
    """Its value follows from the motions, whose angles are known modulo 2π only: the turn of each motion is chosen so
    that such a joint lands within its limits (the generating q, exactly, not modulo 2π)."""
    robot = load_robot({"name": "coupled", "convention": "standard", "joints": joints, "parameters": {}})
    arm, result = solve(robot, q)
    assert result.method == "closed-form"
    assert min(np.abs(np.subtract(s.q, q)).max() for s in result.solutions) < 1e-9, [s.q for s in result.solutions]
    lower, upper = np.array(arm.limits).T
    for s in result.solutions:
        assert s.within_limits == bool(np.all(np.array(s.q) >= lower - 1e-12) and np.all(np.array(s.q) <= upper + 1e-12))
    assert any(s.within_limits for s in result.solutions)
