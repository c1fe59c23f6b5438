"""Simulated motion of a robot arm: free fall, PD with gravity compensation, computed torque.

Forward dynamics D(q) q̈ + C(q, q̇) q̇ + φ(q) = τ (Spong, Hutchinson &
Vidyasagar, ch. 7; textbook.md problem 10) integrated from (q0, q̇0) with the
classical fixed-step Runge–Kutta 4 of :func:`app.numeric.dynamics.integrate_rk4`,
for a duration, sampled at a display rate for the 3D animation and the plots.

Modes (Spong ch. 8), with e = q* − q, ė = q̇* − q̇:

* ``free``: τ = 0, the arm falls and swings under gravity; with no friction
  the total energy K + V is conserved (the tests measure the RK4 drift);
* ``pd``: τ = K_p e + K_d ė + φ(q), PD with gravity compensation
  (Takegaki & Arimoto: regulation to q* from anywhere).  Gains per joint from
  the diagonal of D at the target, as if each joint were a decoupled mass
  d_jj: K_p,j = d_jj ω_n², K_d,j = 2 d_jj ω_n (critically damped in that
  approximation; the coupling through the off-diagonal d_ij changes the
  actual rates, see :func:`pd_decay_rate`);
* ``computed_torque``: τ = D(q)(q̈* + K_d ė + K_p e) + C(q, q̇) q̇ + φ(q)
  with K_p = ω_n², K_d = 2 ω_n, so that every joint obeys ë + 2 ω_n ė + ω_n² e = 0
  exactly (critically damped; :func:`settling_time` says when |e| < 1e-3).

The default ω_n is 5 rad/s (about 2 s to settle within 1e-3 rad from 1 rad).
The target of the REST API is a fixed q* (q̇* = q̈* = 0); :func:`simulate_motion`
also takes a reference trajectory t ↦ (q*, q̇*, q̈*) for tracking.

Choices: no friction, no torque limits.  **Joint limits are not enforced**
(no hard stops, in any mode: clamping would break the energy balance the
simulation teaches); a joint that leaves its limits at a sample is reported in
``warnings``, with the first time.

Sampling: the samples are evenly spaced over exactly [0, duration], at the
requested rate or slightly above (m = ⌈duration · rate⌉ intervals); the step is
shortened to the largest dt' ≤ dt that divides a sample interval evenly (60 Hz
with dt = 1 ms: dt' = 1/1020 s).  At every sample: t, q, q̇, τ, the kinetic
energy K = ½ q̇ᵀ D q̇, the potential energy V (zero at the base origin) and
K + V.

The terms D, C q̇ and φ come from a ``terms(q, qd)`` function: by default the
direct algorithms (:func:`app.numeric.dynamics.bias_terms`, the reference), or
the generated code of :mod:`app.symbolic.answer_functions` (about 10× faster;
the API uses it once compiled).  V always comes from the direct algorithms.

>>> from app.model import load_robot
>>> from app.numeric.numeric_robot import NumericRobot
>>> arm = NumericRobot.from_robot(load_robot("planar-2r"))
>>> run = simulate_motion(arm, [0.3, 0.2], mode="computed_torque", target=[0.5, -0.2], duration=2.0, dt=0.005, sample_rate=20)
>>> run.t.shape, run.q.shape, float(abs(run.q[-1] - [0.5, -0.2]).max()) < 1e-3
((41,), (41, 2), True)
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg.lapack import dgesv

from app.numeric import dynamics as dyn
from app.numeric.kinematics import check_vector
from app.numeric.numeric_robot import NumericRobot


def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with A x = b by LAPACK's dgesv through scipy's public wrapper: a third of np.linalg.solve's per-call
    cost for a 6 × 6 (it skips the generalised-ufunc checks), which the integrator pays four times a step."""
    _, _, x, info = dgesv(A, b)
    if info != 0:
        raise np.linalg.LinAlgError(f"the inertia matrix is singular (LAPACK dgesv info {info})")
    return x


MODES = ("free", "pd", "computed_torque")
DEFAULT_OMEGA_N = 5.0  # rad/s
SETTLING_TOLERANCE = 1e-3  # rad (or m): "reached" means every |e_j| below this

Terms = Callable[[list, list], tuple[np.ndarray, np.ndarray, np.ndarray]]
Reference = Callable[[float], tuple[Sequence[float], Sequence[float], Sequence[float]]]


@dataclass(frozen=True)
class Gains:
    """Diagonal gains K_p, K_d (per joint) and the natural frequency they were chosen for."""

    kp: np.ndarray
    kd: np.ndarray
    omega_n: float


@dataclass(frozen=True)
class Sampling:
    """The step actually used and how the samples fall on it: ``intervals`` × ``stride`` steps of ``dt``."""

    dt: float
    stride: int
    intervals: int
    rate: float

    @property
    def steps(self) -> int:
        return self.intervals * self.stride


@dataclass
class Trajectory:
    """A simulated trajectory at its samples: arrays over the samples (axis 0) and how it was computed (not
    app.model.robot.Motion, one elementary DH motion)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    kinetic: np.ndarray
    potential: np.ndarray
    mode: str
    path: str
    sampling: Sampling
    gains: Gains | None
    compute_seconds: float  # wall time of the whole call
    cpu_seconds: float  # CPU time of this process over the call (what the wall time is on an idle machine)
    warnings: list[str] = field(default_factory=list)

    @property
    def total(self) -> np.ndarray:
        return self.kinetic + self.potential


def direct_terms(robot: NumericRobot) -> Terms:
    """``terms(q, qd) -> (D, C q̇, φ)`` by the direct algorithms (:func:`app.numeric.dynamics.bias_terms`)."""
    model = robot.compiled

    def terms(q, qd):
        return dyn.bias_terms(model, q, qd)

    return terms


def sampling(duration: float, dt: float, sample_rate: float) -> Sampling:
    """Samples evenly over [0, duration] at ≥ ``sample_rate``; the largest step ≤ dt that divides an interval.

    >>> s = sampling(5.0, 1e-3, 60.0)
    >>> s.intervals, s.stride, s.steps, round(1 / s.dt, 6), s.rate
    (300, 17, 5100, 1020.0, 60.0)
    >>> sampling(5.0, 1e-3, 50.0).dt
    0.001
    """
    for name, value in (("duration", duration), ("dt", dt), ("sample_rate", sample_rate)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
            raise ValueError(f"{name} must be a positive number, not {value!r}")
    intervals = max(1, math.ceil(duration * sample_rate - 1e-9))
    interval = duration / intervals
    stride = max(1, math.ceil(interval / dt - 1e-9))
    return Sampling(interval / stride, stride, intervals, intervals / duration)


def pd_gains(D_target: np.ndarray, omega_n: float = DEFAULT_OMEGA_N) -> Gains:
    """K_p,j = d_jj ω_n², K_d,j = 2 d_jj ω_n from the diagonal of D at the target (module docstring).

    >>> g = pd_gains(np.array([[2.0, 0.5], [0.5, 0.2]]), 10.0)
    >>> g.kp.tolist(), g.kd.tolist()
    ([200.0, 20.0], [40.0, 4.0])
    """
    d = np.diag(np.asarray(D_target, dtype=float)).copy()
    return Gains(omega_n ** 2 * d, 2.0 * omega_n * d, float(omega_n))


def computed_torque_gains(n: int, omega_n: float = DEFAULT_OMEGA_N) -> Gains:
    """K_p = ω_n², K_d = 2 ω_n on every joint: ë + 2 ω_n ė + ω_n² e = 0, critically damped."""
    return Gains(np.full(n, omega_n ** 2), np.full(n, 2.0 * omega_n), float(omega_n))


def critically_damped_error(omega_n: float, e0: float, ed0: float, t: float) -> float:
    """e(t) = (e0 + (ė0 + ω_n e0) t) e^{−ω_n t}, the solution of ë + 2 ω_n ė + ω_n² e = 0."""
    return (e0 + (ed0 + omega_n * e0) * t) * math.exp(-omega_n * t)


def settling_time(omega_n: float, e0: float, ed0: float = 0.0, tolerance: float = SETTLING_TOLERANCE) -> float:
    """The last time at which |e(t)| = tolerance for the critically damped error (0 if it never exceeds it).

    From rest at e0 = 1 rad, ω_n t_s solves (1 + x) e^{−x} = 1e-3: x ≈ 9.233.

    >>> round(settling_time(1.0, 1.0), 3)
    9.233
    """
    if omega_n <= 0:
        raise ValueError("omega_n must be positive")
    a, b = e0, ed0 + omega_n * e0
    # |e| is a line times a decaying exponential: past t_peak = max(0, 1/ω − a/b) it only decreases
    peak = max(0.0, 1.0 / omega_n - a / b) if b != 0 else 0.0
    if abs(critically_damped_error(omega_n, a, ed0, peak)) < tolerance and abs(a) < tolerance:
        return 0.0
    lo, hi = peak, peak + 1.0 / omega_n
    while abs(critically_damped_error(omega_n, a, ed0, hi)) >= tolerance:
        lo, hi = hi, 2 * hi + 1.0 / omega_n
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if abs(critically_damped_error(omega_n, a, ed0, mid)) >= tolerance:
            lo = mid
        else:
            hi = mid
    return hi


def pd_decay_rate(D_target: np.ndarray, gains: Gains) -> float:
    """The slowest exponential rate of the PD loop linearised at the target: min −Re λ of det(λ² D + λ K_d + K_p) = 0.

    Near q* (gravity compensated, q̇ small) the error obeys D ë + K_d ė + K_p e = 0; its 2n eigenvalues
    come from the companion matrix [[0, 1], [−D⁻¹K_p, −D⁻¹K_d]].

    >>> rate = pd_decay_rate(np.eye(2), pd_gains(np.eye(2), 3.0))   # decoupled: critically damped at ω_n
    >>> round(rate, 6)
    3.0
    """
    D = np.asarray(D_target, dtype=float)
    n = D.shape[0]
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -np.linalg.solve(D, np.diag(gains.kp))
    A[n:, n:] = -np.linalg.solve(D, np.diag(gains.kd))
    return float(-np.linalg.eigvals(A).real.max())


def _limit_warnings(robot: NumericRobot, t: np.ndarray, Q: np.ndarray) -> list[str]:
    warnings = []
    for j, (name, (lo, hi)) in enumerate(zip(robot.joint_names, robot.limits)):
        outside = np.nonzero((Q[:, j] < lo - 1e-12) | (Q[:, j] > hi + 1e-12))[0]
        if outside.size:
            k = int(outside[0])
            warnings.append(f"{name} is outside its limits [{lo:.4g}, {hi:.4g}] from t = {t[k]:.3f} s "
                            f"({name} = {Q[k, j]:.4g}); joint limits are not enforced in the simulation")
    return warnings


def simulate_motion(
    robot: NumericRobot,
    q0: Sequence[float],
    qd0: Sequence[float] | None = None,
    mode: str = "free",
    target: Sequence[float] | None = None,
    duration: float = 2.0,
    dt: float = 1e-3,
    sample_rate: float = 60.0,
    omega_n: float = DEFAULT_OMEGA_N,
    terms: Terms | None = None,
    path: str = "direct",
    reference: Reference | None = None,
    deadline: float | None = None,
) -> Trajectory:
    """Simulate ``robot`` from (q0, q̇0) in ``mode`` for ``duration`` seconds (module docstring).

    ``target`` (q*) is needed for ``pd`` and ``computed_torque`` unless a
    ``reference`` t ↦ (q*, q̇*, q̈*) is given.  ``terms`` is a
    ``terms(q, qd) -> (D, C q̇, φ)`` function (default: :func:`direct_terms`),
    ``path`` the name reported for it.  ``deadline`` (a :func:`time.monotonic`
    instant) stops the run with :class:`app.numeric.dynamics.SimulationTimeLimit`.
    Raises ValueError for unusable arguments, a singular D(q) or a motion that
    is not finite.
    """
    started, cpu_started = time.perf_counter(), time.process_time()
    if not robot.has_dynamics:
        raise ValueError("this robot has no links (masses, centres of mass, inertia tensors), so it cannot be simulated")
    if mode not in MODES:
        raise ValueError(f"mode must be one of {', '.join(MODES)}, not {mode!r}")
    n = robot.n
    q0 = check_vector(q0, n, "q")
    qd0 = check_vector(qd0, n, "qd") if qd0 is not None else [0.0] * n
    if isinstance(omega_n, bool) or not isinstance(omega_n, (int, float)) or not math.isfinite(omega_n) or omega_n <= 0:
        raise ValueError(f"omega_n must be a positive number of rad/s, not {omega_n!r}")
    plan = sampling(duration, dt, sample_rate)
    terms = terms or direct_terms(robot)
    zeros = np.zeros(n)
    if mode != "free" and reference is None:
        if target is None:
            raise ValueError(f"mode {mode} needs a target q*")
        goal = np.array(check_vector(target, n, "target"))

        def reference(t, goal=goal):
            return goal, zeros, zeros
    gains = None
    if mode == "pd":
        gains = pd_gains(terms(np.asarray(reference(0.0)[0], float).tolist(), [0.0] * n)[0], omega_n)
    elif mode == "computed_torque":
        gains = computed_torque_gains(n, omega_n)

    def torque(t: float, q: np.ndarray, qd: np.ndarray, D: np.ndarray, h: np.ndarray, phi: np.ndarray) -> np.ndarray:
        if gains is None:
            return zeros
        q_ref, qd_ref, qdd_ref = reference(t)
        feedback = gains.kp * (q_ref - q) + gains.kd * (qd_ref - qd)
        if mode == "pd":
            return feedback + phi
        return D @ (qdd_ref + feedback) + h + phi

    def acceleration(t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        D, h, phi = terms(q.tolist(), qd.tolist())
        return _solve(D, torque(t, q, qd, D, h, phi) - h - phi)

    diverged = "the simulated motion is not finite (it diverged; try a smaller dt or a lower omega_n)"
    try:
        with np.errstate(invalid="raise", divide="raise"):  # a singular D(q), or a motion blowing up
            run = dyn.integrate_rk4(acceleration, q0, qd0, plan.dt, plan.steps, plan.stride, deadline)
    except (FloatingPointError, ZeroDivisionError, OverflowError, np.linalg.LinAlgError):
        raise ValueError(f"{diverged}, or D(q) became singular (a joint that moves no mass)") from None
    if not (np.all(np.isfinite(run.q)) and np.all(np.isfinite(run.qd))):
        raise ValueError(diverged)
    samples = len(run.t)
    tau = np.zeros((samples, n))
    kinetic = np.zeros(samples)
    potential = np.zeros(samples)
    model = robot.compiled
    for k in range(samples):
        q, qd = run.q[k], run.qd[k]
        D, h, phi = terms(q.tolist(), qd.tolist())
        tau[k] = torque(float(run.t[k]), q, qd, D, h, phi)
        kinetic[k] = 0.5 * qd @ D @ qd
        potential[k] = dyn.potential_energy(model, q.tolist())
    return Trajectory(run.t, run.q, run.qd, tau, kinetic, potential, mode, path, plan, gains,
                  time.perf_counter() - started, time.process_time() - cpu_started, _limit_warnings(robot, run.t, run.q))
