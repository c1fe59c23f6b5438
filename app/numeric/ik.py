"""Inverse kinematics by damped least squares, and why it stalls near a singularity (Spong §4.10–4.12).

Near a singular configuration the plain inverse q̇ = J⁻¹ ξ (or the
pseudo-inverse J⁺ ξ) demands joint speeds that grow like 1/σ_min.  The
damped least-squares inverse (Nakamura; Wampler)

    q̇ = Jᵀ (J Jᵀ + λ² I)⁻¹ ξ

bounds them by 1/(2λ) and pays with tracking error instead: the tool
moves less than asked in the directions the arm is about to lose.  The
functions below compute one step of it on the task rows of J,
and report both joint-speed demands so that the page can show the student
the price of the plain inverse.

The Jacobian is made dimensionless first (linear rows divided by the arm's
characteristic length L, prismatic columns multiplied by L, as in
:mod:`app.numeric.metrics`), so one damping λ suits every robot size.

>>> from app.model import load_robot
>>> from app.numeric.numeric_robot import NumericRobot
>>> arm = NumericRobot.from_robot(load_robot("planar-2r"))
>>> target = arm.end_pose([0.3, 1.2])
>>> q = solve_toward(arm, [0.0, 0.5], target, iterations=50).q
>>> bool(np.allclose(arm.end_pose(q)[:2, 3], target[:2, 3], atol=1e-9))
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from app.numeric.metrics import scaled_jacobian

if TYPE_CHECKING:
    from app.numeric.numeric_robot import NumericRobot

DAMPING = 0.05  # λ of the dimensionless Jacobian: joint speeds stay below 1/(2λ) = 10 per unit of task speed
MAX_STEP = 0.25  # rad (or L for prismatic joints) per step: large gizmo jumps are followed in several steps
STALL_RATIO = 0.5  # damped speed below half the plain one: the damping, not the arm, limits the motion


@dataclass(frozen=True)
class IKStep:
    """One damped least-squares step and what the plain inverse would have needed."""

    q: np.ndarray  # the new configuration, within the joint limits
    plain_speed: float  # ‖J⁺ ê‖: joint speed per unit task speed along the requested direction ê (dimensionless)
    damped_speed: float  # ‖J_λ⁺ ê‖ for the damped inverse
    residual: float  # remaining task-space error after the step (dimensionless)
    stalled: bool  # damped_speed < STALL_RATIO · plain_speed: some σ of the requested direction is below λ


def pose_error(T_current: np.ndarray, T_target: np.ndarray) -> np.ndarray:
    """The 6-vector [Δp; Δφ] from the current to the target pose, in the base frame.

    Δp = p_target − p; Δφ = the rotation vector (axis times angle) of
    R_target R_currentᵀ, so that a small Δφ is the angular displacement the
    angular rows of J produce (Spong §4.2).

    >>> T = np.eye(4); R = np.eye(4); R[:2, :2] = [[0.0, -1.0], [1.0, 0.0]]
    >>> pose_error(T, R).round(6).tolist()   # a quarter turn about z
    [0.0, 0.0, 0.0, 0.0, 0.0, 1.570796]
    """
    dp = T_target[:3, 3] - T_current[:3, 3]
    R = T_target[:3, :3] @ T_current[:3, :3].T
    return np.concatenate([dp, rotation_vector(R)])


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """The axis-angle vector θ·u of a rotation matrix (θ in [0, π]).

    >>> rotation_vector(np.diag([1.0, -1.0, -1.0])).round(6).tolist()   # half turn about x
    [3.141593, 0.0, 0.0]
    """
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])  # 2 sin θ · u
    cos_angle = (np.trace(R) - 1.0) / 2.0
    sin_angle = 0.5 * float(np.linalg.norm(axis))
    angle = math.atan2(sin_angle, cos_angle)  # acos(cos θ) loses half the digits near π (1e-4 rad at π − 1e-6)
    if angle < 1e-9:
        return 0.5 * axis  # first order: R ≈ I + [φ]×
    if math.pi - angle < 1e-6:  # near a half turn the skew part vanishes: the axis from (R + Rᵀ)/2 − cos θ I = (1 − cos θ) u uᵀ
        S = 0.5 * (R + R.T) - cos_angle * np.eye(3)
        column = int(np.argmax(np.diag(S)))
        u = S[:, column] / math.sqrt(S[column, column] * (1.0 - cos_angle))
        return angle * (u if float(u @ axis) >= 0.0 else -u)  # the sign of the skew part: θ u, not θ (−u), below π
    return angle * axis / (2.0 * sin_angle)


def damped_inverse(J: np.ndarray, damping: float) -> np.ndarray:
    """J_λ⁺ = Jᵀ (J Jᵀ + λ² I)⁻¹; with λ = 0 the Moore–Penrose pseudo-inverse J⁺.

    >>> damped_inverse(np.diag([2.0, 1e-8]), 0.0).diagonal().tolist()      # the plain inverse explodes
    [0.5, 100000000.0]
    >>> damped_inverse(np.diag([2.0, 1e-8]), 0.05).diagonal().round(6).tolist()   # the damped one does not
    [0.499688, 4e-06]
    """
    if damping == 0.0:
        return np.linalg.pinv(J, rcond=1e-15)
    m = J.shape[0]
    return J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(m), np.eye(m))


def ik_step(arm: NumericRobot, q: Any, T_target: np.ndarray, damping: float = DAMPING, max_step: float = MAX_STEP) -> IKStep:
    """One damped least-squares step from q toward T_target on the robot's task rows.

    The task rows are those of the singularity metrics (x, y for a planar 2R,
    all six for a 6-axis arm): a 2-joint arm follows the tool's position and
    ignores an orientation it could not reach anyway.  ``stalled`` says that
    along the requested direction the damped inverse gives less than half the
    joint speed of the plain one, which for the damped gain σ/(σ² + λ²)
    against 1/σ means a singular value below λ: the arm is near a
    singularity and the motion stalls there by design.
    """
    q = np.asarray(q, dtype=float)
    rows = list(arm.task_rows)
    frames, J = arm.frames_and_jacobian(q)
    length = arm.characteristic_length(q)
    prismatic = [kind == "P" for kind in arm.joint_types]
    J_n = scaled_jacobian(J[rows], rows, prismatic, length)
    error = pose_error(frames[-1], T_target)[rows]
    error[[i for i, row in enumerate(rows) if row < 3]] /= length
    size = float(np.linalg.norm(error))
    direction = error / size if size > 0 else error
    plain_speed = float(np.linalg.norm(damped_inverse(J_n, 0.0) @ direction))
    damped = damped_inverse(J_n, damping)
    damped_speed = float(np.linalg.norm(damped @ direction))
    dq_n = damped @ error
    largest = float(np.max(np.abs(dq_n))) if dq_n.size else 0.0
    if largest > max_step:
        dq_n *= max_step / largest
    achieved = J_n @ dq_n
    dq = dq_n * np.where(prismatic, length, 1.0)
    lower, upper = np.array(arm.limits).T
    new_q = np.clip(q + dq, lower, upper)
    stalled = size > 1e-12 and damped_speed < STALL_RATIO * plain_speed
    return IKStep(new_q, plain_speed, damped_speed, float(np.linalg.norm(error - achieved)), bool(stalled))


def solve_toward(arm: NumericRobot, q: Any, T_target: np.ndarray, iterations: int = 8, tolerance: float = 1e-10, damping: float = DAMPING) -> IKStep:
    """Up to ``iterations`` damped steps toward T_target; returns the last (its ``q`` is the result).

    The speeds and the stall flag are those of the first step: what the
    student's drag asked of the arm at the configuration it started from.
    """
    first = step = ik_step(arm, q, T_target, damping)
    for _ in range(iterations - 1):
        if step.residual < tolerance:
            break
        step = ik_step(arm, step.q, T_target, damping)
    return IKStep(step.q, first.plain_speed, first.damped_speed, step.residual, first.stalled)

