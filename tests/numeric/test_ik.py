"""Damped least-squares IK (app.numeric.ik) against independent references.

References used here, none taken from app.numeric.ik:

* forward kinematics and finite-difference Jacobians by the textbook DH
  matrices (``numeric_support.Reference``);
* the damped inverse by its SVD form V diag(σ/(σ² + λ²)) Uᵀ, and numpy's pinv;
* scipy's ``Rotation`` for axis-angle vectors;
* the planar 2R elbow in closed form: J_v⁻¹ p̂ = [l2 (l1 c2 + l2), −|p|²] / (l1 l2 s2 |p|)
  for a radial tool motion p̂ = p/|p| (derived in ``test_planar_2r_plain_speed_grows_like_one_over_sin_q2``).
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from app.model import load_robot
from app.numeric import NumericRobot
from app.numeric.ik import DAMPING, damped_inverse, ik_step, pose_error, rotation_vector, solve_toward

try:
    from numeric_support import BUILTIN, Reference, oracles, spec_from_numeric
except ModuleNotFoundError:  # pragma: no cover
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from numeric_support import BUILTIN, Reference, oracles, spec_from_numeric

SETTINGS = settings(max_examples=20, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
QUARTERS = (0.0, math.pi / 2, -math.pi / 2, math.pi)

_builtins: dict[str, tuple[NumericRobot, Reference, object]] = {}


def builtin(robot_id: str):
    if robot_id not in _builtins:
        robot = load_robot(robot_id)
        _builtins[robot_id] = (NumericRobot.from_robot(robot), Reference(robot), robot)
    return _builtins[robot_id]


def random_arm(seed: int, n: int, convention: str):
    """A random DH arm (oracles.random_robot), twists forced to multiples of π/2 as in textbook arms."""
    rng = np.random.default_rng(seed)
    r = oracles.random_robot(rng, n, convention)
    r = dataclasses.replace(r, alpha=[float(rng.choice(QUARTERS)) for _ in range(n)])
    robot = load_robot(spec_from_numeric(r))
    return NumericRobot.from_robot(robot), Reference(robot), rng


def scaled_task_jacobian(arm: NumericRobot, ref: Reference, q) -> np.ndarray:
    """J on the task rows, linear rows / L, prismatic columns × L, J by finite differences of the DH product."""
    rows = list(arm.task_rows)
    L = arm.characteristic_length(q)
    J = ref.tool_jacobian(q)[rows]
    row_scale = np.array([1.0 / L if r < 3 else 1.0 for r in rows])
    col_scale = np.array([L if t == "P" else 1.0 for t in arm.joint_types])
    return J * row_scale[:, None] * col_scale[None, :]


def interior_target(arm: NumericRobot, ref: Reference, rng, sigma_floor: float = 0.12, tries: int = 60):
    """q_target well inside the limits where the dimensionless task Jacobian has σ_min ≥ sigma_floor, or None."""
    for _ in range(tries):
        q = []
        for kind, (lo, hi) in zip(arm.joint_types, arm.limits):
            mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
            reach = min(0.75 * half, 2.4) if kind == "R" else 0.6 * half
            q.append(mid + rng.uniform(-reach, reach))
        q = np.array(q)
        sigma = np.linalg.svd(scaled_task_jacobian(arm, ref, q), compute_uv=False)
        if sigma.size and sigma.min() >= sigma_floor:
            return q
    return None


def start_near(arm: NumericRobot, q_target, rng, radius: float = 0.3):
    lo, hi = np.array(arm.limits).T
    span = np.where(np.array(arm.joint_types) == "R", radius, radius * 0.25 * (hi - lo))
    return np.clip(q_target + rng.uniform(-1, 1, len(q_target)) * span, lo, hi)


def assert_reaches(arm: NumericRobot, ref: Reference, q, T_target, rows):
    T = ref.frames(q)[-1]
    L = arm.characteristic_length(q)
    lin = [r for r in rows if r < 3]
    ang = [r - 3 for r in rows if r >= 3]
    dp = (T_target[:3, 3] - T[:3, 3])[lin]
    assert np.abs(dp).max(initial=0.0) <= 1e-6 * L, f"position error {dp} (L = {L})"
    if ang:
        dphi = Rotation.from_matrix(T_target[:3, :3] @ T[:3, :3].T).as_rotvec()[ang]
        assert np.abs(dphi).max() <= 1e-6, f"orientation error {dphi}"


def assert_within_limits(arm: NumericRobot, q):
    lo, hi = np.array(arm.limits).T
    assert np.all(q >= lo) and np.all(q <= hi), (q, arm.limits)


# --------------------------------------------------------------------------------------------
# convergence
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("robot_id", BUILTIN)
def test_solve_toward_reaches_a_reachable_pose_on_builtin_robots(robot_id):
    arm, ref, _ = builtin(robot_id)
    rng = np.random.default_rng(sum(map(ord, robot_id)))
    for _ in range(6):
        q_target = interior_target(arm, ref, rng)
        assert q_target is not None, "no well-conditioned interior configuration found"
        T_target = ref.frames(q_target)[-1]
        q0 = start_near(arm, q_target, rng)
        step = solve_toward(arm, q0, T_target, iterations=100)
        assert_within_limits(arm, step.q)
        # the rows the arm uses: for the 2-joint planar arms (task rows x, y) the orientation follows from
        # the position on the same elbow branch, so every row in use is checked
        assert_reaches(arm, ref, step.q, T_target, arm.rows_in_use)


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(4, 7), convention=st.sampled_from(["standard", "modified"]))
def test_solve_toward_reaches_a_reachable_pose_on_random_arms(seed, n, convention):
    arm, ref, rng = random_arm(seed, n, convention)
    q_target = interior_target(arm, ref, rng, sigma_floor=0.05, tries=40)
    assume(q_target is not None)  # some random tables are singular everywhere (parallel axes)
    T_target = ref.frames(q_target)[-1]
    q0 = start_near(arm, q_target, rng)
    step = solve_toward(arm, q0, T_target, iterations=100)
    assert_within_limits(arm, step.q)
    assert_reaches(arm, ref, step.q, T_target, arm.task_rows)


def test_solve_toward_at_the_target_stays_there():
    arm, ref, _ = builtin("puma560")
    q = np.array([0.2, -0.4, 0.5, 0.3, 0.8, -0.2])
    step = solve_toward(arm, q, ref.frames(q)[-1], iterations=20)
    np.testing.assert_allclose(step.q, q, atol=1e-9)


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1))
def test_every_step_respects_the_joint_limits(seed):
    """Narrow random limits and targets far outside them: no step ever leaves the box."""
    rng = np.random.default_rng(seed)
    r = oracles.random_robot(rng, int(rng.integers(2, 7)), str(rng.choice(["standard", "modified"])))
    spec = spec_from_numeric(r)
    for joint in spec["joints"]:
        lo = float(rng.uniform(-1.0, 0.5))
        joint["limits"] = [lo, lo + float(rng.uniform(0.05, 0.6))]
    robot = load_robot(spec)
    arm, ref = NumericRobot.from_robot(robot), Reference(robot)
    lo, hi = np.array(arm.limits).T
    T_target = ref.frames(rng.uniform(-math.pi, math.pi, arm.n))[-1]
    q = rng.uniform(lo, hi)
    for _ in range(15):
        q = ik_step(arm, q, T_target).q
        assert np.all(q >= lo) and np.all(q <= hi)
    assert_within_limits(arm, solve_toward(arm, rng.uniform(lo, hi), T_target, iterations=30).q)


def test_planar_2r_pulled_past_its_limits_is_held_at_them():
    spec = {
        "name": "limited 2R", "convention": "standard", "parameters": {"l1": 1.0, "l2": 0.8},
        "joints": [
            {"type": "R", "q": "q1", "a": "l1", "alpha": "0", "d": "0", "theta": "q1", "limits": [-0.2, 0.2]},
            {"type": "R", "q": "q2", "a": "l2", "alpha": "0", "d": "0", "theta": "q2", "limits": [0.3, 1.0]},
        ],
    }
    robot = load_robot(spec)
    arm, ref = NumericRobot.from_robot(robot), Reference(robot)
    T_target = ref.frames([0.9, 1.6])[-1]  # both joints beyond their upper limits
    q = np.array([0.0, 0.5])
    for _ in range(60):
        q = ik_step(arm, q, T_target).q
        assert -0.2 <= q[0] <= 0.2 and 0.3 <= q[1] <= 1.0, q
    assert q[1] == 1.0  # the elbow is held at its limit (clipped exactly), not past it


# --------------------------------------------------------------------------------------------
# the damped inverse
# --------------------------------------------------------------------------------------------

matrices = st.tuples(st.integers(1, 6), st.integers(1, 8), st.integers(0, 2**32 - 1), st.integers(0, 3))


def random_matrix(shape_seed):
    m, n, seed, condition = shape_seed
    rng = np.random.default_rng(seed)
    U, _ = np.linalg.qr(rng.normal(size=(m, m)))
    V, _ = np.linalg.qr(rng.normal(size=(n, n)))
    k = min(m, n)
    sigma = np.sort(rng.uniform(0.2, 3.0, k))[::-1] * np.logspace(0, -3 * condition, k)  # down to σ ~ 1e-9
    S = np.zeros((m, n))
    S[:k, :k] = np.diag(sigma)
    return U @ S @ V.T, (U, sigma, V)


@SETTINGS
@given(shape_seed=matrices)
def test_damped_inverse_with_no_damping_is_numpys_pinv(shape_seed):
    J, (U, sigma, V) = random_matrix(shape_seed)
    plain = damped_inverse(J, 0.0)
    np.testing.assert_allclose(plain, np.linalg.pinv(J), rtol=1e-9, atol=1e-12 * np.abs(plain).max())
    # and the SVD form V Σ⁻¹ Uᵀ of the matrix as built: equal up to round-off amplified by the condition number
    k = sigma.size
    tolerance = 1e-13 * sigma.max() / sigma.min()
    np.testing.assert_allclose(plain, V[:, :k] @ np.diag(1.0 / sigma) @ U[:, :k].T, rtol=tolerance, atol=tolerance * np.abs(plain).max())


def test_damped_inverse_with_no_damping_of_an_exactly_singular_matrix():
    J = np.array([[0.0, 0.0], [1.8, 0.8], [1.0, 1.0]])[:2]  # the planar 2R at q = 0: the x row vanishes
    np.testing.assert_allclose(damped_inverse(J, 0.0), np.linalg.pinv(J), atol=1e-12)


@SETTINGS
@given(shape_seed=matrices, damping=st.floats(1e-3, 5.0))
def test_damped_inverse_is_the_svd_filter_and_bounded_by_one_over_two_lambda(shape_seed, damping):
    J, (U, sigma, V) = random_matrix(shape_seed)
    damped = damped_inverse(J, damping)
    k = sigma.size
    expected = V[:, :k] @ np.diag(sigma / (sigma**2 + damping**2)) @ U[:, :k].T
    np.testing.assert_allclose(damped, expected, rtol=1e-7, atol=1e-14 * (sigma.max() / damping) ** 2 / damping)
    assert np.linalg.norm(damped, 2) <= (1.0 + 1e-9) / (2.0 * damping)


def test_damped_inverse_bound_is_reached_at_sigma_equal_lambda():
    lam = 0.05
    J = np.diag([2.0, lam])
    assert np.linalg.norm(damped_inverse(J, lam), 2) == pytest.approx(1.0 / (2.0 * lam), rel=1e-12)


# --------------------------------------------------------------------------------------------
# speeds and the stall flag near the planar 2R elbow singularity
# --------------------------------------------------------------------------------------------


def radial_pull(arm: NumericRobot, q, distance: float = 1e-3) -> np.ndarray:
    """The current tool pose moved straight out from the base by ``distance`` (orientation kept)."""
    T = arm.end_pose(q).copy()
    p = T[:3, 3]
    T[:3, 3] = p + distance * p / np.linalg.norm(p)
    return T


def planar_2r_radial_speeds(l1, l2, q1, q2, lam):
    """(plain, damped) dimensionless joint speed per unit radial tool speed, in closed form / by SVD.

    J_v = [[−(l1 s1 + l2 s12), −l2 s12], [l1 c1 + l2 c12, l2 c12]], det J_v = l1 l2 s2, and with
    p = (l1 c1 + l2 c12, l1 s1 + l2 s12), using c12 p_x + s12 p_y = l1 c2 + l2:
        J_v⁻¹ p/|p| = [l2 (l1 c2 + l2), −|p|²] / (l1 l2 s2 |p|).
    Dimensionless (J_n = J_v / L, L = l1 + l2, task direction unchanged): ‖J_n⁻¹ ê‖ = L ‖J_v⁻¹ p̂‖.
    """
    L = l1 + l2
    c1, s1, c12, s12 = math.cos(q1), math.sin(q1), math.cos(q1 + q2), math.sin(q1 + q2)
    p = np.array([l1 * c1 + l2 * c12, l1 * s1 + l2 * s12])
    norm_p = float(np.linalg.norm(p))
    plain = L * math.hypot(l2 * (l1 * math.cos(q2) + l2), norm_p**2) / abs(l1 * l2 * math.sin(q2) * norm_p)
    J_n = np.array([[-(l1 * s1 + l2 * s12), -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]]) / L
    U, sigma, Vt = np.linalg.svd(J_n)
    damped = float(np.linalg.norm(Vt.T @ ((sigma / (sigma**2 + lam**2)) * (U.T @ (p / norm_p)))))
    return plain, damped, float(sigma.min())


@pytest.mark.parametrize("q2", [0.3, 0.1, 0.03, 0.01, 3e-3, 1e-3, -0.02])
def test_planar_2r_plain_speed_grows_like_one_over_sin_q2(q2):
    arm, _, _ = builtin("planar-2r")
    l1, l2 = arm.parameters["l1"], arm.parameters["l2"]
    q = [0.4, q2]
    step = ik_step(arm, q, radial_pull(arm, q))
    plain, damped, _ = planar_2r_radial_speeds(l1, l2, 0.4, q2, DAMPING)
    assert step.plain_speed == pytest.approx(plain, rel=1e-5)
    assert step.damped_speed == pytest.approx(damped, rel=1e-5)
    # 1/σ_min growth: plain · |sin q2| tends to L √(l2² + L²) / (l1 l2), the damped speed stays ≤ 1/(2λ)
    L = l1 + l2
    if abs(q2) <= 0.01:
        assert step.plain_speed * abs(math.sin(q2)) == pytest.approx(L * math.hypot(l2, L) / (l1 * l2), rel=0.02)
    assert step.damped_speed <= 1.0 / (2.0 * DAMPING) + 1e-9


def test_planar_2r_stalls_near_the_elbow_singularity_and_not_far_from_it():
    arm, _, _ = builtin("planar-2r")
    l1, l2 = arm.parameters["l1"], arm.parameters["l2"]
    for q2 in (0.002, 0.01, 0.03, -0.01):
        q = [0.3, q2]
        _, _, sigma_min = planar_2r_radial_speeds(l1, l2, 0.3, q2, DAMPING)
        assert sigma_min < DAMPING  # the damping dominates in the radial direction
        step = ik_step(arm, q, radial_pull(arm, q))
        assert step.stalled, q2
        assert step.damped_speed < 0.5 * step.plain_speed
    for q2 in (0.5, 1.2, math.pi / 2, -1.0, 2.5):
        q = [0.3, q2]
        step = ik_step(arm, q, radial_pull(arm, q))
        assert not step.stalled, q2
        assert step.damped_speed >= 0.5 * step.plain_speed


def test_planar_2r_near_stretched_moves_the_tool_less_than_asked():
    """Near q2 = 0 the damped step is a poor radial motion; far from it the pull is followed."""
    arm, ref, _ = builtin("planar-2r")
    for q2, followed in ((0.005, False), (1.0, True)):
        q = np.array([0.3, q2])
        T_target = radial_pull(arm, q, 1e-3)
        new = ik_step(arm, q, T_target).q
        moved = ref.frames(new)[-1][:3, 3] - ref.frames(q)[-1][:3, 3]
        radial = (T_target[:3, 3] - ref.frames(q)[-1][:3, 3]) / 1e-3
        progress = float(moved @ radial) / 1e-3
        assert (progress > 0.9) == followed, (q2, progress)


def test_solve_toward_reports_the_first_steps_speeds():
    arm, _, _ = builtin("planar-2r")
    q = [0.3, 0.01]
    T_target = radial_pull(arm, q)
    first = ik_step(arm, q, T_target)
    many = solve_toward(arm, q, T_target, iterations=10)
    assert (many.plain_speed, many.damped_speed, many.stalled) == (first.plain_speed, first.damped_speed, first.stalled)


# --------------------------------------------------------------------------------------------
# rotation vectors and pose errors
# --------------------------------------------------------------------------------------------


def rotation_about(axis, angle) -> np.ndarray:
    """Rodrigues' formula written out: R = I + sin θ [u]× + (1 − cos θ) [u]×²."""
    u = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * K @ K


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1))
def test_rotation_vector_of_random_rotations_matches_scipy(seed):
    R = Rotation.random(random_state=seed).as_matrix()
    np.testing.assert_allclose(rotation_vector(R), Rotation.from_matrix(R).as_rotvec(), atol=1e-9)


ANGLES = [0.0, 1e-12, 1e-9, 3e-9, 1e-7, 1e-5, 1e-3, 0.5, 2.0, math.pi - 1e-3, math.pi - 1e-4, math.pi - 1e-5,
          math.pi - 2e-6, math.pi - 1.0001e-6, math.pi - 1e-6, math.pi - 9.999e-7, math.pi - 1e-7]


@pytest.mark.parametrize("angle", ANGLES)
def test_rotation_vector_near_zero_and_near_a_half_turn(angle):
    rng = np.random.default_rng(int(angle * 1e6) % 1000)
    for _ in range(50):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        v = rotation_vector(rotation_about(u, angle))
        # θ u itself (unique for θ < π): exact to round-off, relative to θ near 0
        np.testing.assert_allclose(v, angle * u, rtol=0, atol=1e-9 * max(angle, 1e-3) + 1e-15)
        assert np.linalg.norm(v) <= math.pi + 1e-12


def test_rotation_vector_of_half_turns():
    for u in (np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.array([0, 0, 1.0]), np.array([1.0, -2.0, 0.5]) / math.sqrt(5.25),
              np.array([-1.0, 1.0, 1.0]) / math.sqrt(3)):
        v = rotation_vector(rotation_about(u, math.pi))
        assert np.linalg.norm(v) == pytest.approx(math.pi, abs=1e-9)
        assert abs(float(v @ u)) == pytest.approx(math.pi, abs=1e-9)  # ±π u: both are the same half turn
        np.testing.assert_allclose(Rotation.from_rotvec(v).as_matrix(), rotation_about(u, math.pi), atol=1e-9)


def random_pose(rng) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=int(rng.integers(2**31))).as_matrix()
    T[:3, 3] = rng.uniform(-2, 2, 3)
    return T


def test_pose_error_is_zero_at_equal_poses_and_is_in_the_base_frame():
    rng = np.random.default_rng(3)
    for _ in range(50):
        T, U = random_pose(rng), random_pose(rng)
        np.testing.assert_allclose(pose_error(T, T), np.zeros(6), atol=1e-12)
        e = pose_error(T, U)
        np.testing.assert_allclose(e[:3], U[:3, 3] - T[:3, 3], atol=1e-12)
        np.testing.assert_allclose(e[3:], Rotation.from_matrix(U[:3, :3] @ T[:3, :3].T).as_rotvec(), atol=1e-9)


@pytest.mark.parametrize("robot_id", ["puma560", "stanford", "scara", "articulated-6r-spherical-wrist"])
def test_pose_error_of_a_small_joint_motion_is_the_geometric_jacobian_times_it(robot_id):
    """The convention the IK relies on: pose_error(T(q), T(q + δq)) = J(q) δq to first order."""
    arm, ref, _ = builtin(robot_id)
    rng = np.random.default_rng(11)
    for _ in range(5):
        q = interior_target(arm, ref, rng, sigma_floor=0.0)
        dq = rng.normal(size=arm.n) * 1e-6
        e = pose_error(ref.frames(q)[-1], ref.frames(q + dq)[-1])
        np.testing.assert_allclose(e, ref.tool_jacobian(q) @ dq, atol=1e-10)
