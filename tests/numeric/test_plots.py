"""Plot data (app.numeric.plots): the joint sweep and the workspace sample against per-configuration metrics."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.model import load_robot
from app.model.spec import builtin_robot_ids
from app.numeric.metrics import CONDITION_CAP
from app.numeric.numeric_robot import NumericRobot
from app.numeric.plots import MAX_WORKSPACE_SAMPLES, joint_sweep, workspace_sample
from tests.oracles import NumericDHRobot, first_principles_jacobian

BUILTIN = builtin_robot_ids()


@cache
def arm(name: str) -> NumericRobot:
    return NumericRobot.from_robot(load_robot(name))


def inside(robot: NumericRobot, rng: np.random.Generator) -> list[float]:
    return [float(rng.uniform(lo, hi)) for lo, hi in robot.limits]


@settings(max_examples=20, deadline=None, derandomize=True)
@given(name=st.sampled_from(BUILTIN), joint=st.integers(1, 6), seed=st.integers(0, 2**32 - 1))
def test_sweep_equals_the_metrics_at_each_step(name, joint, seed):
    robot = arm(name)
    joint = (joint - 1) % robot.n + 1
    q = inside(robot, np.random.default_rng(seed))
    sweep = joint_sweep(robot, q, joint, steps=7)
    lo, hi = robot.limits[joint - 1]
    np.testing.assert_allclose(sweep.values, np.linspace(lo, hi, 7))
    for k, value in enumerate(sweep.values):
        at = list(q)
        at[joint - 1] = float(value)
        m = robot.metrics(at)
        scale = max(1.0, float(m.singular_values[0]))
        np.testing.assert_allclose(sweep.singular_values[k], m.singular_values, atol=1e-9 * scale)
        assert sweep.smallest_singular_value[k] == pytest.approx(m.singular_values[-1], abs=1e-9 * scale)
        assert sweep.manipulability[k] == pytest.approx(m.manipulability, rel=1e-7, abs=1e-12 * scale ** len(m.singular_values))
        if m.condition_number < 1e6:  # well conditioned: the same number; near the cap both are huge
            assert sweep.condition_number[k] == pytest.approx(m.condition_number, rel=1e-7)
        else:
            assert sweep.condition_number[k] > 1e5


def test_sweep_through_a_singularity():
    """planar-2r q2 over its limits: manipulability l1 l2 |sin q2|, capped condition number where it is 0."""
    sweep = joint_sweep(arm("planar-2r"), [0.4, 0.0], joint=2, steps=201)
    np.testing.assert_allclose(sweep.manipulability, 0.8 * np.abs(np.sin(sweep.values)), atol=1e-12)
    middle = 100
    assert sweep.values[middle] == 0.0
    assert sweep.smallest_singular_value[middle] < 1e-12 and sweep.condition_number[middle] == CONDITION_CAP
    assert sweep.condition_number.max() == CONDITION_CAP and np.all(np.isfinite(sweep.condition_number))


# the articulated 6R's numbers (robots/articulated-6r-spherical-wrist.yaml), written out for the oracle
SIX_R = NumericDHRobot(
    "standard", ["R"] * 6, [0.0, 0.5, 0.4, 0.0, 0.0, 0.0], [np.pi / 2, 0.0, 0.0, -np.pi / 2, np.pi / 2, 0.0],
    [0.4, 0.0, 0.0, 0.0, 0.0, 0.1], [0.0] * 6, [1.0] * 6, [[0.0, 0.0, 0.0]] * 6, [np.eye(3).tolist()] * 6)


@pytest.mark.parametrize("joint", [1, 2, 3, 4, 6])
def test_a_sweep_singular_throughout_is_flagged_at_every_step(joint):
    """The spherical wrist at q5 = 0 (z3 and z5 in line): singular whatever the swept joint does; σ_min reads 0."""
    q = [0.1, 0.2, 0.3, 0.4, 0.0, 0.5]
    sweep = joint_sweep(arm("articulated-6r-spherical-wrist"), q, joint, steps=60)
    assert sweep.singular.all() and np.all(sweep.smallest_singular_value == 0.0)
    for value in sweep.values[::15]:  # the oracle's own Jacobian: σ_6 is round-off there
        at = list(q)
        at[joint - 1] = float(value)
        sv = np.linalg.svd(first_principles_jacobian(SIX_R, at), compute_uv=False)
        assert sv[-1] < 1e-12 * sv[0]


def test_a_sweep_near_but_off_a_singularity_is_not_flagged():
    """q5 = 1e-4: σ_min is small (≈ 1e-4 × wrist lever) but real, so no step is called singular; the planar 2R
    swept over q2 is singular at q2 = 0 only: its limits ±3.14159 stop 2.7e-6 short of ±π, where sin q2 is small but real."""
    sweep = joint_sweep(arm("articulated-6r-spherical-wrist"), [0.1, 0.2, 0.3, 0.4, 1e-4, 0.5], 1, steps=60)
    assert not sweep.singular.any() and sweep.smallest_singular_value.min() > 1e-7
    planar = joint_sweep(arm("planar-2r"), [0.4, 0.0], joint=2, steps=201)
    np.testing.assert_array_equal(np.flatnonzero(planar.singular), [100])


@pytest.mark.parametrize("name", BUILTIN)
def test_workspace_points_are_the_tool_positions(name):
    robot = arm(name)
    w = workspace_sample(robot, 200, seed=7)
    assert w.q.shape == (200, robot.n) and w.positions.shape == (200, 3) and w.manipulability.shape == (200,)
    lower = np.array([lo for lo, _ in robot.limits])
    upper = np.array([hi for _, hi in robot.limits])
    assert np.all(w.q >= lower) and np.all(w.q <= upper)
    for k in range(0, 200, 40):
        q = w.q[k].tolist()
        np.testing.assert_allclose(w.positions[k], robot.end_pose(q)[:3, 3], atol=1e-12)
        m = robot.metrics(q)
        assert w.manipulability[k] == pytest.approx(m.manipulability, rel=1e-7, abs=1e-12)


def test_workspace_is_seeded_and_bounded():
    robot = arm("planar-2r")
    a, b, c = (workspace_sample(robot, 500, seed=s) for s in (3, 3, 4))
    np.testing.assert_array_equal(a.positions, b.positions)
    assert not np.array_equal(a.positions, c.positions)
    assert np.all(np.linalg.norm(a.positions[:, :2], axis=1) <= 1.8 + 1e-12)  # within l1 + l2
    assert np.all(np.linalg.norm(a.positions[:, :2], axis=1) >= 0.2 - 1e-12)  # outside |l1 − l2|
    assert workspace_sample(robot, MAX_WORKSPACE_SAMPLES, seed=0).positions.shape == (MAX_WORKSPACE_SAMPLES, 3)


@pytest.mark.parametrize("call, message", [
    (lambda r: joint_sweep(r, [0.0, 0.0], 3), "joint must be"),
    (lambda r: joint_sweep(r, [0.0, 0.0], 1, steps=1), "steps must be"),
    (lambda r: joint_sweep(r, [0.0], 1), "q"),
    (lambda r: workspace_sample(r, 0), "samples must be"),
    (lambda r: workspace_sample(r, MAX_WORKSPACE_SAMPLES + 1), "samples must be"),
    (lambda r: workspace_sample(r, 10, seed=-1), "seed must be"),
])
def test_bad_arguments(call, message):
    with pytest.raises(ValueError, match=message):
        call(arm("planar-2r"))
