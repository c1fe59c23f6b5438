"""Simulated motion (app.numeric.simulation): energy conservation, the pendulum's period in closed form, PD and
computed torque reaching their target, exact tracking, and the generated path against the direct algorithms.

Energy drift is measured relative to the peak kinetic energy of the run (the energy that changed form; V has an
arbitrary zero).  Measured on the development machine, 2 s at 1 kHz from the robots' home configurations:
planar-2r 1.4e-8, planar-3r 1.5e-8, five-bar 4.6e-12, puma560 8.1e-10; the bounds below are about 10× those
(all within the issue's 1e-6).  The small arms drift more than the PUMA here because they fall faster (a free
double pendulum whirls); the five-bar's decoupled links swing like two simple pendulums.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.model import load_robot
from app.model.spec import robot_from_spec
from app.numeric import simulation
from app.numeric.dynamics import SimulationTimeLimit, inertia_matrix
from app.numeric.metrics import home_configuration
from app.numeric.numeric_robot import NumericRobot
from app.numeric.simulation import (
    computed_torque_gains,
    critically_damped_error,
    direct_terms,
    pd_decay_rate,
    pd_gains,
    sampling,
    settling_time,
    simulate_motion,
)
from app.symbolic.answer_functions import dynamics_terms_function
from app.symbolic.derivation import derive_dynamics

GENERATED = ["planar-2r", "planar-3r", "five-bar-parallelogram", "scara"]


@cache
def arm(name: str) -> NumericRobot:
    return NumericRobot.from_robot(load_robot(name))


@cache
def generated(name: str):
    robot = load_robot(name)
    return dynamics_terms_function(robot, derive_dynamics(robot))


def drift(motion) -> float:
    return float(np.abs(motion.total - motion.total[0]).max() / motion.kinetic.max())


# --------------------------------------------------------------------------- energy


@pytest.mark.parametrize("name, bound", [("planar-2r", 2e-7), ("planar-3r", 2e-7), ("five-bar-parallelogram", 1e-10)])
def test_free_motion_conserves_energy_small_arms(name, bound):
    """τ = 0, no friction: K + V constant up to the RK4 error (generated path; the direct one agrees, below)."""
    robot = arm(name)
    motion = simulate_motion(robot, home_configuration(robot.compiled), duration=2.0, dt=1e-3, sample_rate=100,
                             terms=generated(name), path="generated")
    assert motion.sampling.dt == 1e-3 and motion.sampling.steps == 2000
    assert motion.kinetic.max() > 1.0  # it really fell
    assert drift(motion) <= bound


def test_free_motion_conserves_energy_puma560():
    robot = arm("puma560")
    motion = simulate_motion(robot, home_configuration(robot.compiled), [0.5, -0.3, 0.4, 1.0, -0.8, 2.0],
                             duration=2.0, dt=1e-3, sample_rate=50)
    assert motion.path == "direct" and motion.kinetic.max() > 1.0
    assert drift(motion) <= 1e-8


# --------------------------------------------------------------------------- pendulum


def pendulum(m=1.0, l=1.0, lc=0.5, Ic=1 / 12, g=9.81):
    """One revolute link in a vertical plane (gravity −y), hanging at q1 = −π/2 (a uniform rod by default):
    the NumericRobot and its generated terms."""
    spec = {
        "name": "pendulum",
        "joints": [{"type": "R", "a": "l", "theta": "q1"}],
        "parameters": {"m": m, "l": l, "lc": lc, "Ic": Ic, "g": g},
        "links": [{"mass": "m", "com": ["lc - l", "0", "0"], "inertia": [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "Ic"]]}],
        "gravity": ["0", "-g", "0"],
    }
    robot = robot_from_spec(spec)
    return NumericRobot.from_robot(robot), dynamics_terms_function(robot, derive_dynamics(robot))


def agm(a: float, b: float) -> float:
    while abs(a - b) > 1e-15 * a:
        a, b = 0.5 * (a + b), math.sqrt(a * b)
    return a


def ellipk(k: float) -> float:
    """K(k) = ∫₀^{π/2} dθ / √(1 − k² sin²θ) = π / (2 AGM(1, √(1 − k²))); scipy's when installed (parameter m = k²)."""
    try:
        from scipy.special import ellipk as scipy_ellipk
    except ImportError:  # pragma: no cover
        return math.pi / (2 * agm(1.0, math.sqrt(1 - k * k)))
    return float(scipy_ellipk(k * k))


def test_our_agm_agrees_with_scipy():
    pytest.importorskip("scipy")
    for k in (0.0, 0.3, 0.9, 0.999):
        assert math.pi / (2 * agm(1.0, math.sqrt(1 - k * k))) == pytest.approx(ellipk(k), rel=1e-13)


def measured_period(motion) -> float:
    """From the sign changes of q̇ (turning points at T/2, T, 3T/2, …), linearly interpolated between samples."""
    t, w = motion.t, motion.qd[:, 0]
    k = np.nonzero((w[:-1] < 0) != (w[1:] < 0))[0]
    k = k[t[k] > 1e-9]
    crossings = t[k] - w[k] * (t[k + 1] - t[k]) / (w[k + 1] - w[k])
    return 2 * crossings[-1] / len(crossings)


@pytest.mark.parametrize("amplitude", [0.005, 2.5])
def test_pendulum_period(amplitude):
    """Small angle: T = 2π √(I / (m g lc)) with I = Ic + m lc² about the pivot; any angle: T = 4 √(I / (m g lc)) K(sin θ0/2)."""
    m, lc, Ic, g = 1.0, 0.5, 1 / 12, 9.81
    robot, terms = pendulum(m=m, lc=lc, Ic=Ic, g=g)
    I = Ic + m * lc * lc
    small = 2 * math.pi * math.sqrt(I / (m * g * lc))
    exact = 4 * math.sqrt(I / (m * g * lc)) * ellipk(math.sin(amplitude / 2))
    motion = simulate_motion(robot, [-math.pi / 2 + amplitude], duration=1.1 * exact, dt=1e-3, sample_rate=250, terms=terms)
    period = measured_period(motion)
    assert period == pytest.approx(exact, rel=1e-7)  # measured: 2e-12 (small), 3e-9 (large)
    if amplitude < 0.01:
        assert period == pytest.approx(small, rel=1e-5)
        assert period == pytest.approx(small * (1 + amplitude ** 2 / 16), rel=1e-9)  # the first correction of K
    else:
        assert period > 1.5 * small


# --------------------------------------------------------------------------- controllers


def test_settling_time_of_the_critically_damped_error():
    for omega, e0, ed0 in [(5.0, 1.0, 0.0), (10.0, -0.3, 2.0), (2.0, 0.2, -1.0)]:
        ts = settling_time(omega, e0, ed0)
        assert abs(critically_damped_error(omega, e0, ed0, ts)) == pytest.approx(1e-3, rel=1e-9)
        later = np.linspace(ts, ts + 10 / omega, 200)[1:]
        assert all(abs(critically_damped_error(omega, e0, ed0, t)) < 1e-3 for t in later)
    assert settling_time(3.0, 1e-4) == 0.0


@pytest.mark.parametrize("name, q0, target", [
    ("planar-2r", [0.3, 0.2], [0.7, -0.1]),
    ("planar-3r", [0.1, 0.5, -0.4], [-0.3, 0.2, 0.6]),
    ("scara", [0.2, -0.4, 0.05, 0.3], [-0.1, 0.5, 0.15, -0.6]),
])
def test_computed_torque_follows_the_closed_form_and_settles(name, q0, target):
    """Every joint obeys ë + 2ω ė + ω² e = 0: e_j(t) is the closed form, and |e| < 1e-3 after the derived t_s."""
    omega = 5.0
    robot = arm(name)
    e0 = np.array(target) - q0
    ts = max(settling_time(omega, e) for e in e0)
    motion = simulate_motion(robot, q0, mode="computed_torque", target=target, duration=ts + 0.5, dt=2e-3,
                             sample_rate=50, omega_n=omega, terms=generated(name), path="generated")
    closed = np.array([[critically_damped_error(omega, e, 0.0, t) for e in e0] for t in motion.t])
    assert np.abs((np.array(target) - motion.q) - closed).max() < 1e-8  # measured 1e-10
    error = np.abs(motion.q - target).max(axis=1)
    assert error[motion.t > ts].max() < 1e-3
    assert error[motion.t < ts - 0.1].min() > 1e-3  # and not long before: t_s is the settling time
    np.testing.assert_allclose(motion.gains.kp, omega ** 2)
    np.testing.assert_allclose(motion.gains.kd, 2 * omega)


@pytest.mark.parametrize("name, q0, target, omega, dt, terms", [
    ("planar-2r", [0.3, 0.2], [0.7, -0.1], 5.0, 2e-3, "generated"),
    ("puma560", [0.1, -0.5, 1.2, 0.3, 0.4, 0.2], [0.3, -0.3, 1.0, 0.5, 0.2, 0.4], 10.0, 2e-3, "direct"),
])
def test_pd_with_gravity_compensation_reaches_the_target(name, q0, target, omega, dt, terms):
    """Gains from D(q*)'s diagonal; the settling time from the slowest mode of the loop linearised at q*, as for a
    critically damped error at that rate, with 25 % for the nonlinear, coupled start (measured: 2R 2.42 s against
    3.17 s derived, PUMA 1.06 s against 1.05 s)."""
    robot = arm(name)
    D_target = inertia_matrix(robot.compiled, target)
    gains = pd_gains(D_target, omega)
    rate = pd_decay_rate(D_target, gains)
    assert 0 < rate <= omega + 1e-9
    ts = 1.25 * settling_time(rate, float(np.abs(np.array(target) - q0).max()))
    motion = simulate_motion(robot, q0, mode="pd", target=target, duration=ts + 0.2, dt=dt, sample_rate=50, omega_n=omega,
                             terms=generated(name) if terms == "generated" else None, path=terms)
    np.testing.assert_allclose(motion.gains.kp, gains.kp)
    error = np.abs(motion.q - target).max(axis=1)
    assert error[motion.t >= ts].max() < 1e-3
    assert motion.tau[0] == pytest.approx(gains.kp * (np.array(target) - q0) + robot.gravity_vector(q0))


@pytest.mark.parametrize("name", ["planar-2r", "planar-3r"])
def test_computed_torque_tracks_a_trajectory_exactly(name):
    """From a matching initial state the error stays at the integration error (~1e-12), for 2 s of sines."""
    robot = arm(name)
    n = robot.n
    amplitude, frequency, phase = 0.6 * np.ones(n), np.linspace(1.0, 2.0, n), np.linspace(0.0, 1.0, n)

    def reference(t):
        angle = frequency * t + phase
        return amplitude * np.sin(angle), amplitude * frequency * np.cos(angle), -amplitude * frequency ** 2 * np.sin(angle)

    q0, qd0, _ = reference(0.0)
    motion = simulate_motion(robot, q0.tolist(), qd0.tolist(), "computed_torque", duration=2.0, dt=1e-3, sample_rate=50,
                             terms=generated(name), path="generated", reference=reference)
    wanted = np.array([reference(t)[0] for t in motion.t])
    assert np.abs(motion.q - wanted).max() < 1e-9
    assert np.abs(motion.tau).max() > 1.0  # it took real torques


# --------------------------------------------------------------------------- generated against direct


@settings(max_examples=25, deadline=None, derandomize=True)
@given(data=st.data())
def test_generated_terms_equal_the_direct_algorithms(data):
    name = data.draw(st.sampled_from(GENERATED))
    robot = arm(name)
    q = [data.draw(st.floats(lo, hi)) for lo, hi in robot.limits]
    qd = data.draw(st.lists(st.floats(-3, 3), min_size=robot.n, max_size=robot.n))
    for fast, reference in zip(generated(name)(q, qd), direct_terms(robot)(q, qd)):
        np.testing.assert_allclose(fast, reference, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("name", GENERATED)
def test_generated_and_direct_simulations_agree(name):
    robot = arm(name)
    q0 = home_configuration(robot.compiled)
    kwargs = dict(mode="pd", target=[0.0] * robot.n if name != "scara" else [0.1, 0.2, 0.1, 0.0], duration=0.3,
                  dt=1e-3, sample_rate=20)
    if name == "five-bar-parallelogram":
        kwargs = dict(duration=0.3, dt=1e-3, sample_rate=20)
    fast = simulate_motion(robot, q0, **kwargs, terms=generated(name), path="generated")
    slow = simulate_motion(robot, q0, **kwargs)
    assert (fast.path, slow.path) == ("generated", "direct")
    for a, b in [(fast.q, slow.q), (fast.qd, slow.qd), (fast.tau, slow.tau), (fast.total, slow.total)]:
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)


# --------------------------------------------------------------------------- sampling, limits, errors


def test_samples_are_even_over_the_whole_duration():
    plan = sampling(5.0, 1e-3, 60.0)
    assert (plan.intervals, plan.stride, plan.steps, plan.rate) == (300, 17, 5100, 60.0)
    assert plan.dt <= 1e-3 and plan.dt * plan.stride == pytest.approx(1 / 60)
    odd = sampling(0.7, 1e-3, 60.0)  # 42 intervals over exactly 0.7 s: slightly above 60 Hz
    assert odd.intervals == 42 and odd.rate == pytest.approx(60.0) and odd.steps * odd.dt == pytest.approx(0.7)
    motion = simulate_motion(arm("planar-2r"), [0.1, 0.2], duration=0.25, dt=1e-3, sample_rate=60, terms=generated("planar-2r"))
    assert motion.t[-1] == pytest.approx(0.25) and len(motion.t) == 16
    np.testing.assert_allclose(np.diff(motion.t), 0.25 / 15)
    assert motion.q.shape == motion.qd.shape == motion.tau.shape == (16, 2)
    assert not motion.tau.any()  # free: τ = 0


def test_joint_limits_are_not_enforced_but_reported():
    robot = NumericRobot.from_robot(robot_from_spec({
        "name": "pendulum with limits",
        "joints": [{"type": "R", "a": "1", "theta": "q1", "limits": [-2.0, -1.0]}],
        "links": [{"mass": "1", "com": ["-0.5", "0", "0"], "inertia": [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "0.08"]]}],
        "gravity": ["0", "-g", "0"],
    }))
    motion = simulate_motion(robot, [-1.1], duration=1.0, dt=2e-3, sample_rate=50)
    assert motion.q[:, 0].min() < -2.0  # it swung through the lower limit (to about −2.04)
    assert len(motion.warnings) == 1 and "q1 is outside its limits" in motion.warnings[0] and "not enforced" in motion.warnings[0]


def test_bad_arguments_are_value_errors():
    robot = arm("planar-2r")
    for kwargs, message in [
        (dict(mode="hover"), "mode must be one of"),
        (dict(mode="pd"), "needs a target"),
        (dict(mode="pd", target=[0.0]), "target"),
        (dict(duration=0.0), "duration must be a positive"),
        (dict(dt=float("nan")), "dt must be a positive"),
        (dict(omega_n=-1.0), "omega_n"),
    ]:
        with pytest.raises(ValueError, match=message):
            simulate_motion(robot, [0.1, 0.2], **kwargs)
    without_links = NumericRobot.from_robot(robot_from_spec({"name": "no links", "joints": [{"type": "R", "a": "1", "theta": "q1"}]}))
    with pytest.raises(ValueError, match="no links"):
        simulate_motion(without_links, [0.0])


def test_a_joint_that_moves_no_mass_is_a_value_error():
    """D(q) singular (the second link has neither mass nor inertia): refused, not a NaN motion."""
    massless = NumericRobot.from_robot(robot_from_spec({
        "name": "massless second link",
        "joints": [{"type": "R", "a": "1", "theta": "q1"}, {"type": "R", "a": "1", "theta": "q2"}],
        "links": [{"mass": "1", "com": ["-0.5", "0", "0"], "inertia": [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "0.1"]]},
                  {"mass": "0", "com": ["0", "0", "0"], "inertia": [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "0"]]}],
        "gravity": ["0", "-g", "0"],
    }))
    with pytest.raises(ValueError, match="singular"):
        simulate_motion(massless, [0.1, 0.2], duration=0.1)


def test_the_solve_kernel_is_numpys_solve():
    rng = np.random.default_rng(5)
    A = rng.normal(size=(6, 6))
    A = A @ A.T + np.eye(6)
    b = rng.normal(size=6)
    np.testing.assert_allclose(simulation._solve(A, b), np.linalg.solve(A, b), rtol=1e-12)


def test_a_deadline_stops_the_integration():
    import time

    with pytest.raises(SimulationTimeLimit):
        simulate_motion(arm("planar-2r"), [0.1, 0.2], duration=10.0, dt=1e-4, deadline=time.monotonic() + 0.2)


def test_computed_torque_gains_are_critically_damped():
    gains = computed_torque_gains(3, 4.0)
    assert gains.kp.tolist() == [16.0] * 3 and gains.kd.tolist() == [8.0] * 3
    assert pd_decay_rate(np.eye(3), gains) == pytest.approx(4.0)
