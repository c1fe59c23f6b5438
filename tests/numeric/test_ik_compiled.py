"""The compiled solver of targets in general position (app.numeric.ik_compiled) against the float solver it
replaces there, and against forward kinematics by the textbook DH product (numeric_support.Reference).

Its build in a worker process, and the switch to it in the server, is tests/api/test_api_ik.py's."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from app.model import load_robot
from app.numeric import NumericRobot, ik_closed
from app.numeric.ik_closed import WARM_UP, check_pose, compiled_solutions, compiled_solver, float_solutions, inverse_kinematics, structure_of

try:
    from tests.numeric.numeric_support import Reference
    from tests.numeric.test_ik_closed import SIX_AXIS, arm_of, distance, random_configuration, random_wrist_arm
    from tests.numeric.test_ik_scara_cartesian import random_cartesian, random_scara
except ModuleNotFoundError:  # pragma: no cover
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from numeric_support import Reference
    from test_ik_closed import SIX_AXIS, arm_of, distance, random_configuration, random_wrist_arm
    from test_ik_scara_cartesian import random_cartesian, random_scara

PLANE_AND_SLIDES = {"planar-2r": 2, "planar-3r": 2, "scara": 2, "cartesian-3p": 1}  # the solutions in general position


_solvers: dict[int, tuple[NumericRobot, object]] = {}  # id → (the arm, kept alive so that its id is not reused; its solver)


def solve_compiled(arm: NumericRobot, T):
    """compiled_solutions of T with the arm's compiled solver (built once per arm here, as a worker builds it)."""
    if id(arm) not in _solvers:
        _solvers[id(arm)] = (arm, compiled_solver(structure_of(arm)))
    kept, solver = _solvers[id(arm)]
    assert kept is arm
    assert solver is not None
    return compiled_solutions(arm, solver, T)


def by_branch(solutions):
    return sorted(solutions, key=lambda s: (tuple(sorted(s.branch.items())), s.q))


def assert_same_answer(arm: NumericRobot, ref: Reference, compiled, T):
    """The compiled solutions reach T (by the DH product), and the float solver gives the same ones, names and flags."""
    floats, notes = float_solutions(arm, structure_of(arm), T)
    assert notes == {}, notes
    assert len(compiled) == len(floats)
    lower, upper = np.array(arm.limits).T
    reached = (slice(0, 3), slice(3, 4)) if ik_closed.positions_only(structure_of(arm)) else (slice(0, 3), slice(0, 4))
    for ours, theirs in zip(by_branch(compiled), by_branch(floats)):
        assert np.abs(ref.frames(ours.q)[-1][reached] - T[reached]).max() < 1e-9
        assert ours.residual < 1e-9 and theirs.residual < 1e-9
        assert np.abs(np.subtract(ours.q, theirs.q)).max() < 1e-9, (ours, theirs)  # the same representatives, not only modulo 2π
        assert ours.branch == theirs.branch and ours.degenerate == ()
        q = np.array(ours.q)
        assert ours.within_limits == theirs.within_limits == bool(np.all(q >= lower - 1e-12) and np.all(q <= upper + 1e-12))
        assert np.all(np.abs(q[np.array(arm.joint_types) == "R"]) <= np.pi)


@pytest.mark.parametrize("name", SIX_AXIS + ["ur5e", "ur20"])
def test_every_solution_in_general_position_reaches_the_target_and_is_the_float_solvers(name):
    arm, ref, _ = arm_of(name)
    rng = np.random.default_rng(sum(map(ord, name)) + 1)
    counts = set()
    for _ in range(12):
        q = random_configuration(arm, ref, rng, sigma_floor=0.05)
        T = check_pose(ref.frames(q)[-1])
        compiled = solve_compiled(arm, T)
        assert compiled is not None
        counts.add(len(compiled))
        assert min(distance(arm, s.q, q) for s in compiled) < 1e-7, "the configuration T came from is a solution"
        assert_same_answer(arm, ref, compiled, T)
    # a spherical wrist reaches every branch; a UR arm's planar problem is out of reach on some (θ1, θ5) branches
    assert counts == {8} if name in SIX_AXIS else 8 in counts and counts <= {2, 4, 6, 8}


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_any_table_with_a_spherical_wrist_gets_the_float_solvers_answer(convention):
    rng = np.random.default_rng(7 if convention == "standard" else 77)
    counts = []
    for _ in range(10):
        robot = load_robot(random_wrist_arm(rng, convention))
        arm, ref = NumericRobot.from_robot(robot), Reference(robot)
        q = random_configuration(arm, ref, rng)
        T = check_pose(ref.frames(q)[-1])
        compiled = solve_compiled(arm, T)
        assert compiled is not None
        counts.append(len(compiled))
        assert_same_answer(arm, ref, compiled, T)
    assert 8 in counts and min(counts) < 8  # some arms' elbows do not reach from the other shoulder


@pytest.mark.parametrize(("name", "q"), [
    ("puma560", [0.4, 0.5, -1.1, 0.3, 0.0, -0.5]),  # s5 = 0
    ("stanford", [0.4, 0.7, 0.8, 0.3, 0.0, -0.5]),  # s5 = 0
    ("articulated-6r-spherical-wrist", [0.4, 0.5, 0.0, 0.3, 0.9, -0.5]),  # the elbow stretched
    ("articulated-6r-spherical-wrist", [0.4, 0.5, 1e-6, 0.3, 0.9, -0.5]),  # 1e-6 rad from it: D = 1 − O(1e-13)
    ("puma560", [0.4, 0.5, -1.1, 0.3, 1e-10, -0.5]),  # 1e-10 rad from s5 = 0
    ("ur5e", [0.3, -1.2, 1.4, -1.8, 0.0, 0.3]),  # s5 = 0: axis 6 parallel to axes 2, 3, 4
    ("ur5e", [0.3, -1.2, 0.0, -1.8, -1.4, 0.3]),  # the elbow stretched
])
def test_a_target_on_or_next_to_a_degenerate_set_is_left_to_the_float_solver(name, q):
    arm, ref, _ = arm_of(name)
    T = check_pose(ref.frames(np.array(q))[-1])
    assert solve_compiled(arm, T) is None
    assert float_solutions(arm, structure_of(arm), T)[1], "the float solver names the degenerate set"


def test_the_wrist_centre_on_axis_1_and_an_unreachable_pose_are_left_to_the_float_solver():
    arm, ref, robot = arm_of("articulated-6r-spherical-wrist")
    a2, a3 = robot.parameters["a2"], robot.parameters["a3"]
    q2 = np.arctan2(a2 + a3 * np.cos(1.0), a3 * np.sin(1.0))  # a2 c2 + a3 c23 = 0: the wrist centre above the base
    far = ref.frames(np.zeros(6))[-1]
    far[0, 3] += 5.0
    for T in (ref.frames(np.array([0.7, q2, 1.0, 0.3, 0.9, -0.5]))[-1], far):
        assert solve_compiled(arm, check_pose(T)) is None


def test_a_model_is_compiled_only_after_its_warm_up_and_answers_the_same_before_and_after(monkeypatch):
    monkeypatch.setattr(ik_closed, "_builder", None)  # no server here (an app in this process would build it in a worker)
    rng = np.random.default_rng(2027)
    robot = load_robot(random_wrist_arm(rng, "standard"))
    arm, ref = NumericRobot.from_robot(robot), Reference(robot)
    answers = []
    for target in range(WARM_UP + 3):
        T = ref.frames(random_configuration(arm, ref, rng))[-1]
        answers.append((T, inverse_kinematics(arm, T)))
        assert (ik_closed._entry(arm).kernel is not None) == (target >= WARM_UP), target
    kernel = ik_closed._entry(arm).kernel
    for T, result in answers:
        assert compiled_solutions(arm, kernel, check_pose(T)) is not None
        again = inverse_kinematics(arm, T)  # by the compiled solver
        assert [s.branch for s in again.solutions] == [s.branch for s in result.solutions]
        assert max(distance(arm, a.q, b.q) for a, b in zip(again.solutions, result.solutions)) < 1e-9
        for solution in again.solutions:
            assert np.abs(ref.frames(solution.q)[-1] - T).max() < 1e-9


def rotated(T, axis, angle):
    """T turned by ``angle`` about ``axis`` (in the tool frame), by Rodrigues' formula."""
    u = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
    turn = np.eye(4)
    turn[:3, :3] = np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * K @ K
    return T @ turn


def assert_compiled_or_declined(arm: NumericRobot, ref: Reference, T) -> bool:
    """Whenever the compiled solver answers, its answer is the float solver's; returns whether it answered."""
    T = check_pose(T)
    compiled = solve_compiled(arm, T)
    if compiled is not None:
        assert_same_answer(arm, ref, compiled, T)
    return compiled is not None


NEAR = [0.0, 1e-13, 1e-11, 1e-9, 1e-7, 1e-5, 1e-3]  # offsets from a degenerate value, down to below the tolerances


@pytest.mark.parametrize("name", SIX_AXIS + ["ur5e", "ur20"])
def test_near_s5_zero_a_stretched_elbow_or_a_joint_at_pi_the_compiled_answer_is_the_float_solvers_or_none(name):
    arm, ref, _ = arm_of(name)
    rng = np.random.default_rng(sum(map(ord, name)) + 2)
    elbow = 2 if name != "stanford" else None  # the stretched elbow: q3 = 0 for these tables (the Stanford arm has a boom)
    answered = 0
    for _ in range(6):
        base = random_configuration(arm, ref, rng)
        for offset in NEAR:
            for joint, value in [(4, 0.0), (4, np.pi), (4, -np.pi), (3, np.pi), (0, -np.pi), (elbow, 0.0)]:
                if joint is None:
                    continue
                q = base.copy()
                q[joint] = value + offset * rng.choice([-1.0, 1.0])
                answered += assert_compiled_or_declined(arm, ref, ref.frames(q)[-1])
    assert answered > 0


def test_the_ur5e_at_s5_pi_keeps_every_solution_the_float_solver_finds():
    arm, ref, _ = arm_of("ur5e")
    T = ref.frames(np.array([1.6007, -1.2312, -0.0902, -0.7864, np.pi, 0.3578]))[-1]
    assert solve_compiled(arm, check_pose(T)) is None  # θ6 is free: the float solver names it
    assert any(s.branch["wrist"] == "singular" for s in inverse_kinematics(arm, T).solutions)


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_a_wrist_that_cannot_reach_every_orientation_gets_the_float_solvers_answer_at_its_edge(convention):
    """Random twists: M33 = fᵀ R_z(θ5) g spans only c ± ρ, so targets just past the edge have a wrist branch without
    a root; the float solver keeps its nearest root while the residual is acceptable, and so must the compiled one."""
    rng = np.random.default_rng(8 if convention == "standard" else 88)
    answered = 0
    for _ in range(4):
        robot = load_robot(random_wrist_arm(rng, convention))
        arm, ref = NumericRobot.from_robot(robot), Reference(robot)
        s = structure_of(arm)
        a, b, _ = s.plan.wrist.abc
        for edge in (np.arctan2(b, a), np.arctan2(b, a) + np.pi):  # θ5 where M33 is at an end of its range
            q = random_configuration(arm, ref, rng)
            q[4] = edge - s.chain.v0[4]
            T = ref.frames(q)[-1]
            for angle in (0.0, 1e-9, 3e-8, 1e-7, 1e-6, 1e-4):
                answered += assert_compiled_or_declined(arm, ref, rotated(T, rng.normal(size=3), angle))
    assert answered > 0


# -- planar arms, the SCARA family, Cartesian arms ---------------------------------------------------------
@pytest.mark.parametrize("name", sorted(PLANE_AND_SLIDES))
def test_a_planar_scara_or_cartesian_target_in_general_position_gets_the_float_solvers_answer(name):
    arm, ref, _ = arm_of(name)
    rng = np.random.default_rng(sum(map(ord, name)) + 3)
    for _ in range(12):
        q = random_configuration(arm, ref, rng, sigma_floor=0.05)
        T = check_pose(ref.frames(q)[-1])
        compiled = solve_compiled(arm, T)
        assert compiled is not None and len(compiled) == PLANE_AND_SLIDES[name]
        assert min(distance(arm, s.q, q) for s in compiled) < 1e-7
        assert_same_answer(arm, ref, compiled, T)


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_any_scara_or_cartesian_table_gets_the_float_solvers_answer(convention):
    rng = np.random.default_rng(9 if convention == "standard" else 99)
    specs = [random_scara(rng, convention) for _ in range(8)] + [random_cartesian(rng, int(rng.integers(1, 4))) for _ in range(4)]
    for spec in specs:
        robot = load_robot(spec)
        arm, ref = NumericRobot.from_robot(robot), Reference(robot)
        if structure_of(arm) is None:
            continue  # two slides happened to be parallel
        q = random_configuration(arm, ref, rng, sigma_floor=0.05)
        T = check_pose(ref.frames(q)[-1])
        compiled = solve_compiled(arm, T)
        assert compiled is not None, spec
        assert_same_answer(arm, ref, compiled, T)


@pytest.mark.parametrize("name", ["planar-2r", "planar-3r", "scara"])
def test_near_a_stretched_elbow_or_a_joint_at_pi_the_planar_answer_is_the_float_solvers_or_none(name):
    arm, ref, _ = arm_of(name)
    rng = np.random.default_rng(sum(map(ord, name)) + 4)
    revolute = [i for i, kind in enumerate(arm.joint_types) if kind == "R"]
    answered = declined = 0
    for _ in range(6):
        base = random_configuration(arm, ref, rng)
        for offset in NEAR:
            for joint, value in [(revolute[1], 0.0), (revolute[1], np.pi), (revolute[0], np.pi), (revolute[-1], -np.pi)]:
                q = base.copy()
                q[joint] = value + offset * rng.choice([-1.0, 1.0])
                done = assert_compiled_or_declined(arm, ref, ref.frames(q)[-1])
                answered, declined = answered + done, declined + (not done)
    assert answered > 0 and declined > 0


@pytest.mark.parametrize("name", ["planar-3r", "scara"])
def test_a_tilted_target_of_an_arm_that_turns_about_one_axis_gets_the_float_solvers_answer_or_none(name):
    """The arm cannot tilt its tool: the float solver measures the turn about the axes exactly, the compiled one to
    first order, so it must leave a target tilted by more than rounding to the float solver."""
    arm, ref, _ = arm_of(name)
    rng = np.random.default_rng(5)
    answered = 0
    for _ in range(4):
        T = ref.frames(random_configuration(arm, ref, rng))[-1]
        for angle in (0.0, 1e-12, 1e-9, 1e-6, 1e-3, 0.3):
            tilted = rotated(T, [1.0, 0.3, 0.0], angle)
            done = assert_compiled_or_declined(arm, ref, tilted) if angle < 1e-9 else solve_compiled(arm, check_pose(tilted)) is not None
            if angle >= 1e-9:
                assert not done, angle
            answered += done
    assert answered > 0


def test_coupled_joints_have_no_compiled_solver():
    arm, _, _ = arm_of("planar-2r-remote")  # θ2 = q2 − q1
    assert structure_of(arm) is not None and compiled_solver(structure_of(arm)) is None
