"""Quaternions, axis alignment and warning colours of app.viewer.scene, with scipy's Rotation as the oracle."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from app.viewer.scene import SAFE, WARNING, quaternion_wxyz, rotation_from_wxyz, rotation_taking_z_to, warning_color

SETTINGS = settings(max_examples=25, deadline=None, database=None)


def assert_same_quaternion(q, expected):
    expected = np.asarray(expected, float)
    expected = expected if expected[0] >= 0 else -expected
    np.testing.assert_allclose(q, expected, atol=1e-12)


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1))
def test_quaternion_of_random_rotations_matches_scipy(seed):
    rotation = Rotation.random(random_state=seed)
    R = rotation.as_matrix()
    q = quaternion_wxyz(R)
    assert q[0] >= 0.0 and abs(np.linalg.norm(q) - 1.0) < 1e-12
    assert_same_quaternion(q, rotation.as_quat(scalar_first=True))
    np.testing.assert_allclose(rotation_from_wxyz(q), R, atol=1e-12)
    # and the other way round, for a quaternion of either sign and any length
    scale = 0.3 + (seed % 7)
    np.testing.assert_allclose(rotation_from_wxyz(-scale * q), R, atol=1e-12)
    np.testing.assert_allclose(rotation_from_wxyz(scale * rotation.as_quat(scalar_first=True)), R, atol=1e-12)


# each branch of Shepperd's method: trace > 0, and the largest diagonal entry in x, y or z
HALF_TURNS_AND_NEAR = [(axis, angle) for axis in ([1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [0, -1, 1], [1, 1, 1], [-1, 2, 0.5])
                       for angle in (math.pi, math.pi - 1e-6, math.pi - 0.3, 2.2, 0.4, 1e-9, 0.0)]


@pytest.mark.parametrize("axis, angle", HALF_TURNS_AND_NEAR)
def test_quaternion_in_every_branch(axis, angle):
    rotation = Rotation.from_rotvec(angle * np.asarray(axis, float) / np.linalg.norm(axis))
    R = rotation.as_matrix()
    q = quaternion_wxyz(R)
    if angle < math.pi:  # at a half turn ±q are both w = 0
        assert_same_quaternion(q, rotation.as_quat(scalar_first=True))
    np.testing.assert_allclose(rotation_from_wxyz(q), R, atol=1e-12)
    assert q[0] >= 0.0


def test_quaternion_of_a_half_turn_about_x():
    np.testing.assert_allclose(quaternion_wxyz(np.diag([1.0, -1.0, -1.0])), [0.0, 1.0, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(quaternion_wxyz(np.eye(3)), [1.0, 0.0, 0.0, 0.0])


@SETTINGS
@given(u=st.tuples(*[st.floats(-1, 1) for _ in range(3)]).filter(lambda v: np.linalg.norm(v) > 1e-3))
def test_rotation_taking_z_to_a_direction(u):
    u = np.asarray(u)
    R = rotation_taking_z_to(u)
    np.testing.assert_allclose(R[:, 2], u / np.linalg.norm(u), atol=1e-12)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("u", [[1, 0, 0], [-1, 0, 0], [0, 0, 1], [0, 0, -1], [0.95, 0.1, 0.0], [0.89, 0.0, 0.45], [0, -2, 0]])
def test_rotation_taking_z_to_axes_and_the_helper_switch(u):
    u = np.asarray(u, float)
    R = rotation_taking_z_to(u)
    np.testing.assert_allclose(R[:, 2], u / np.linalg.norm(u), atol=1e-12)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_warning_color_blends_and_clamps():
    assert warning_color(0.0) == tuple(int(c) for c in SAFE)
    assert warning_color(1.0) == tuple(int(c) for c in WARNING)
    assert warning_color(-3.0) == warning_color(0.0) and warning_color(7.0) == warning_color(1.0)
    middle = warning_color(0.5)
    assert middle == tuple(int(round((a + b) / 2)) for a, b in zip(SAFE, WARNING))
    reds = [warning_color(s)[0] for s in np.linspace(0, 1, 11)]
    assert reds == sorted(reds)  # monotone toward red
    assert all(isinstance(c, int) and 0 <= c <= 255 for c in warning_color(0.37))


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1))
def test_the_display_turn_is_the_smallest_rotation_taking_up_to_z(seed):
    """smallest_rotation(u, z): proper, u ↦ z, the same rotation scipy's align_vectors finds, so gravity points
    straight down on screen whatever direction a robot's spec gives it."""
    from app.viewer.scene import smallest_rotation, up_direction

    rng = np.random.default_rng(seed)
    gravity = rng.normal(size=3) * rng.uniform(0.1, 20.0)
    u = up_direction(gravity)
    np.testing.assert_allclose(u, -gravity / np.linalg.norm(gravity), atol=1e-15)
    z = np.array([0.0, 0.0, 1.0])
    R = smallest_rotation(u, z)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R @ u, z, atol=1e-12)
    expected, _ = Rotation.align_vectors([z], [u])
    np.testing.assert_allclose(R, expected.as_matrix(), atol=1e-9)


@pytest.mark.parametrize("u", [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
def test_the_display_turn_at_the_axes(u):
    from app.viewer.scene import smallest_rotation

    R = smallest_rotation(np.array(u), np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(R @ u, [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
