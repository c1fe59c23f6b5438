"""The arm's line segments (app.numeric.skeleton) against the DH table, computed independently.

Reference: every DH row is a translation along z_{i−1} by d_i and then along x_i by a_i (standard), or
along x_{i−1} by a_{i−1} and then along z_i by d_i (modified); the frames come from the textbook DH
matrices (``numeric_support.Reference``), the cells are evaluated on their own with sympy.  Extra bodies
start at T0^frame and follow their own rows.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.model import load_robot
from app.model.expressions import symbol
from app.numeric import NumericRobot
from app.numeric.skeleton import Skeleton

try:
    from numeric_support import BUILTIN, Reference, dh_modified, dh_standard, oracles, spec_from_numeric
except ModuleNotFoundError:  # pragma: no cover
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from numeric_support import BUILTIN, Reference, dh_modified, dh_standard, oracles, spec_from_numeric

SETTINGS = settings(max_examples=20, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])


def cell_values(robot, row, q, parameters=None):
    """(a, alpha, d, theta) of one DH row at q, each cell evaluated on its own."""
    values = {**robot.parameters, **(parameters or {})}
    subs = {symbol(k): v for k, v in values.items()}
    subs.update({v: float(x) for v, x in zip(robot.joint_variables, q)})
    return tuple(float(sympy.sympify(c).xreplace(subs)) for c in (row.a, row.alpha, row.d, row.theta))


def expected_polylines(robot, q, parameters=None):
    """The points of the chain and of each body: start, then the point after every (nonzero) translation."""
    standard = robot.convention == "standard"
    dh = dh_standard if standard else dh_modified

    def walk(T, rows):
        points = [T[:3, 3].copy()]
        for row in rows:
            a, alpha, d, theta = cell_values(robot, row, q, parameters)
            if standard:  # Rot_z(θ) Trans_z(d) Trans_x(a) Rot_x(α): d along z_{i−1}, then a along x_i
                middle = T[:3, 3] + d * T[:3, 2]
            else:  # Rot_x(α) Trans_x(a) Rot_z(θ) Trans_z(d): a along x_{i−1}, then d along z_i
                middle = T[:3, 3] + a * T[:3, 0]
            T = T @ dh(a, alpha, d, theta)
            points += [middle, T[:3, 3].copy()]
        return points, T

    chain, _ = walk(np.eye(4), [j.row for j in robot.joints])
    frames = Reference(robot, parameters).frames(q)
    lines = [chain]
    for body in robot.bodies:
        start = np.eye(4) if body.frame == 0 else frames[body.frame - 1]
        lines.append(walk(start, body.chain)[0])
    return lines


def expected_segments(robot, q, parameters=None) -> np.ndarray:
    out = []
    for points in expected_polylines(robot, q, parameters):
        for p, r in zip(points[:-1], points[1:]):
            if np.linalg.norm(r - p) > 1e-9:
                out.append([p, r])
    return np.array(out).reshape(-1, 2, 3)


def expected_lengths(robot, q, parameters=None) -> list[float]:
    """|d_i|, |a_i| (standard) or |a_{i−1}|, |d_i| (modified) of every row, zeros dropped, in order."""
    lengths = []
    rows = [j.row for j in robot.joints] + [row for body in robot.bodies for row in body.chain]
    for row in rows:
        a, _, d, _ = cell_values(robot, row, q, parameters)
        pair = (d, a) if robot.convention == "standard" else (a, d)
        lengths += [abs(x) for x in pair if abs(x) > 1e-9]
    return lengths


def random_q(robot, rng):
    return np.array([rng.uniform(*j.limits) for j in robot.joints])


@pytest.mark.parametrize("robot_id", BUILTIN)
def test_builtin_segments_are_the_translations_of_the_dh_table(robot_id):
    robot = load_robot(robot_id)
    arm = NumericRobot.from_robot(robot)
    skeleton = Skeleton(arm.compiled)
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = random_q(robot, rng)
        segments = skeleton.segments(q)
        np.testing.assert_allclose(segments, expected_segments(robot, q), atol=1e-9)
        lengths = np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1)
        np.testing.assert_allclose(lengths, expected_lengths(robot, q), atol=1e-9)
        # every frame origin o_k (and the base) is an endpoint of some segment
        endpoints = segments.reshape(-1, 3)
        for o in [np.zeros(3)] + [T[:3, 3] for T in arm.frames(q)]:
            assert np.min(np.linalg.norm(endpoints - o, axis=1)) < 1e-9, o


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), convention=st.sampled_from(["standard", "modified"]), n=st.integers(1, 7))
def test_random_robot_segments(seed, convention, n):
    rng = np.random.default_rng(seed)
    r = oracles.random_robot(rng, n, convention)
    # some zero a and d cells: those translations must not be drawn
    a = [0.0 if rng.random() < 0.3 else x for x in r.a]
    d = [0.0 if rng.random() < 0.3 else x for x in r.d]
    r = dataclasses.replace(r, a=a, d=d)
    robot = load_robot(spec_from_numeric(r))
    arm = NumericRobot.from_robot(robot)
    q = rng.uniform(-math.pi, math.pi, n)
    segments = Skeleton(arm.compiled).segments(q)
    np.testing.assert_allclose(segments, expected_segments(robot, q), atol=1e-9)
    lengths = np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1)
    np.testing.assert_allclose(lengths, expected_lengths(robot, q), atol=1e-9)
    assert np.all(lengths > 1e-9)
    if len(segments):
        endpoints = segments.reshape(-1, 3)
        for T in arm.frames(q):
            assert np.min(np.linalg.norm(endpoints - T[:3, 3], axis=1)) < 1e-9


def test_planar_2r_segments_by_hand():
    robot = load_robot("planar-2r")
    q1, q2 = 0.4, -1.1
    o1 = np.array([math.cos(q1), math.sin(q1), 0.0])
    o2 = o1 + 0.8 * np.array([math.cos(q1 + q2), math.sin(q1 + q2), 0.0])
    segments = Skeleton(NumericRobot.from_robot(robot).compiled).segments([q1, q2])
    np.testing.assert_allclose(segments, [[np.zeros(3), o1], [o1, o2]], atol=1e-12)


def test_zero_length_translations_are_dropped():
    # the 6R: rows 1 (d1 only), 2 (a2), 3 (a3), 4 and 5 (nothing), 6 (d6): four segments
    arm = NumericRobot.from_robot(load_robot("articulated-6r-spherical-wrist"))
    segments = Skeleton(arm.compiled).segments([0.1, 0.2, 0.3, 0.4, 0.5, 0.6])
    p = arm.parameters
    np.testing.assert_allclose(np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1), [p["d1"], p["a2"], p["a3"], p["d6"]])
    # a prismatic joint at zero extension draws nothing; extended, it draws its extension
    cartesian = Skeleton(NumericRobot.from_robot(load_robot("cartesian-3p")).compiled)
    assert cartesian.segments([0.0, 0.0, 0.0]).shape == (0, 2, 3)
    extended = cartesian.segments([0.0, 0.25, 0.5])
    np.testing.assert_allclose(np.linalg.norm(extended[:, 1] - extended[:, 0], axis=1), [0.25, 0.5])


def five_bar_corners(parameters, q1, q2):
    """The far corner reached by the chain (link 1 then link 4) and by the closing bodies (link 2 then link 3)."""
    l1, l2, l3, l4 = (parameters[k] for k in ("l1", "l2", "l3", "l4"))
    u1 = np.array([math.cos(q1), math.sin(q1), 0.0])
    u2 = np.array([math.cos(q2), math.sin(q2), 0.0])
    return l1 * u1 + l4 * u2, l2 * u2 + l3 * u1


@pytest.mark.parametrize("q", [(0.3, 1.4), (-0.7, 2.2), (1.0, -0.5)])
def test_five_bar_closing_bodies_meet_the_chain_at_the_far_corner(q):
    robot = load_robot("five-bar-parallelogram")
    arm = NumericRobot.from_robot(robot)
    segments = Skeleton(arm.compiled).segments(q)
    chain_end, body_end = five_bar_corners(arm.parameters, *q)
    np.testing.assert_allclose(chain_end, body_end, atol=1e-12)  # l3 = l1, l4 = l2: a parallelogram
    # chain: o0 → o1 → o2; body "link 2": o0 → l2 along q2; body "link 3" (its chain repeats link 2's row):
    # o0 → l2 along q2 → the far corner
    assert segments.shape == (5, 2, 3)
    np.testing.assert_allclose(arm.frames(q)[-1][:3, 3], chain_end, atol=1e-12)
    np.testing.assert_allclose(segments[1, 1], chain_end, atol=1e-12)
    elbow = arm.parameters["l2"] * np.array([math.cos(q[1]), math.sin(q[1]), 0.0])
    np.testing.assert_allclose(segments[2], [np.zeros(3), elbow], atol=1e-12)
    np.testing.assert_allclose(segments[3], [np.zeros(3), elbow], atol=1e-12)
    np.testing.assert_allclose(segments[4], [elbow, chain_end], atol=1e-12)


def test_five_bar_that_is_not_a_parallelogram_does_not_close():
    robot = load_robot("five-bar-parallelogram")
    parameters = {"l3": 0.45}  # l3 ≠ l1
    arm = NumericRobot.from_robot(robot, parameters)
    q = (0.3, 1.4)
    segments = Skeleton(arm.compiled).segments(q)
    chain_end, body_end = five_bar_corners(arm.parameters, *q)
    np.testing.assert_allclose(segments[1, 1], chain_end, atol=1e-12)
    np.testing.assert_allclose(segments[4, 1], body_end, atol=1e-12)
    assert np.linalg.norm(segments[4, 1] - segments[1, 1]) > 0.1
    np.testing.assert_allclose(segments, expected_segments(robot, q, parameters), atol=1e-12)
