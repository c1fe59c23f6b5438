"""D, C, φ, Newton–Euler τ, forward dynamics and simulation of app.numeric, against independent references."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.model import load_robot
from app.numeric import NumericRobot

try:
    from numeric_support import BUILTIN, NONLINEAR, Reference, close, oracles, random_q, robot_from_numeric
except ModuleNotFoundError:  # pragma: no cover - tests/numeric not on sys.path (e.g. --import-mode=importlib)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from numeric_support import BUILTIN, NONLINEAR, Reference, close, oracles, random_q, robot_from_numeric

SETTINGS = settings(max_examples=8, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
DYNAMIC = BUILTIN  # every built-in robot has links

_cache: dict[str, tuple[NumericRobot, Reference]] = {}


def compiled(robot_id: str) -> tuple[NumericRobot, Reference]:
    if robot_id not in _cache:
        spec = NONLINEAR if robot_id == "nonlinear" else robot_id
        robot = load_robot(spec)
        _cache[robot_id] = (NumericRobot.from_robot(robot), Reference(robot))
    return _cache[robot_id]


ALL = DYNAMIC + ["nonlinear"]


def state(numeric, rng):
    q = random_q(numeric, rng) if numeric.name != "nonlinear cells" else rng.uniform(-1.2, 1.2, numeric.n)
    return q, rng.uniform(-2, 2, numeric.n), rng.uniform(-2, 2, numeric.n)


def christoffel_coriolis(numeric, q, qd, h=1e-5):
    """C_kj = Σ_i c_ijk q̇_i, c_ijk = ½(∂d_kj/∂q_i + ∂d_ki/∂q_j − ∂d_ij/∂q_k), ∂D by central differences."""
    n = numeric.n
    dD = np.zeros((n, n, n))  # dD[m] = ∂D/∂q_m
    for m in range(n):
        e = np.zeros(n)
        e[m] = h
        dD[m] = (numeric.inertia_matrix(q + e) - numeric.inertia_matrix(q - e)) / (2 * h)
    c = np.zeros((n, n, n))
    for i in range(n):
        for j in range(n):
            for k in range(n):
                c[i, j, k] = 0.5 * (dD[i][k, j] + dD[j][k, i] - dD[k][i, j])
    return np.einsum("ijk,i->kj", c, qd)


# --------------------------------------------------------------------------------------------
# random uncoupled robots: Robotics Toolbox and Pinocchio
# --------------------------------------------------------------------------------------------

RANDOM_TYPES = ["RR", "PR", "RP", "RRR", "PRP", "RRRR", "RPRRP", "RRRRRR", "PRRRRR", "RRPRRRR", None, None]
RANDOM_CASES = [(conv, i, t) for conv in ("standard", "modified") for i, t in enumerate(RANDOM_TYPES)]


def random_case(conv, i, types):
    rng = np.random.default_rng(9000 + 100 * (conv == "modified") + i)
    n = len(types) if types else int(rng.integers(2, 8))
    gravity = [0.0, 0.0, -9.81] if i % 3 else list(rng.normal(size=3) * 6.0)
    r = oracles.random_robot(rng, n, conv, types=types, gravity=gravity)
    q, qd, qdd = (rng.uniform(-math.pi, math.pi, n), rng.uniform(-2, 2, n), rng.uniform(-2, 2, n))
    return r, q, qd, qdd


@pytest.mark.parametrize("case", RANDOM_CASES, ids=lambda c: f"{c[0]}-{c[1]}-{c[2] or 'mix'}")
def test_random_robot_dynamics_vs_oracles(case):
    r, q, qd, qdd = random_case(*case)
    numeric = NumericRobot.from_robot(robot_from_numeric(r))
    terms = numeric.dynamics(q, qd, qdd)
    # Pinocchio for everything
    close(terms.D, oracles.pin_crba(r, q), 1e-12)
    close(terms.gravity, oracles.pin_gravity(r, q), 1e-12)
    close(terms.tau, oracles.pin_rnea(r, q, qd, qdd), 1e-12)
    close(terms.C, oracles.pin_coriolis(r, q, qd), 1e-12)  # Pinocchio's C is the Christoffel C
    close(numeric.rnea(q, qd, qdd), terms.tau, 1e-13)
    # Robotics Toolbox where it is right (not modified DH with a prismatic first joint, ...)
    try:
        close(terms.D, oracles.rtb_inertia(r, q), 1e-12)
    except oracles.OracleUnsupported:
        close(terms.D, oracles.rtb_inertia(r, q, python=True), 1e-12)
    try:
        close(terms.tau, oracles.rtb_rne(r, q, qd, qdd), 1e-12)
        close(terms.gravity, oracles.rtb_gravload(r, q), 1e-12)
    except oracles.OracleUnsupported:
        close(terms.tau, oracles.rtb_rne(r, q, qd, qdd, python=True), 1e-12)


def test_modified_prismatic_first_joint_lone_mass():
    # the case where RTB 1.5 gives D = 0: a lone mass on prismatic joint 1, modified DH
    spec = {
        "convention": "modified",
        "joints": [{"type": "P", "a": "0", "alpha": "0", "d": "q1", "theta": "0"}],
        "links": [{"mass": "2", "com": ["0", "0", "0"], "inertia": [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "0"]]}],
        "gravity": ["0", "0", "-9.81"],
    }
    numeric = NumericRobot.from_robot(load_robot(spec))
    close(numeric.inertia_matrix([0.3]), [[2.0]], 1e-15)
    close(numeric.gravity_vector([0.3]), [19.62], 1e-14)
    close(numeric.rnea([0.3], [1.0], [0.5]), [2.0 * 0.5 + 19.62], 1e-14)


# --------------------------------------------------------------------------------------------
# every built-in robot (closed chains and coupled drives included) and one with non-affine cells
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("robot_id", ALL)
def test_inertia_and_gravity_vs_first_principles(robot_id):
    numeric, ref = compiled(robot_id)
    rng = np.random.default_rng(21)
    for _ in range(3):
        q, _, _ = state(numeric, rng)
        close(numeric.inertia_matrix(q), ref.inertia(q), 1e-8)
        close(numeric.gravity_vector(q), ref.gravity_vector(q), 1e-8)
        assert numeric.potential_energy(q) == pytest.approx(ref.potential(q), abs=1e-12)


@pytest.mark.parametrize("robot_id", ALL)
@SETTINGS
@given(seed=st.integers(0, 2**32 - 1))
def test_structural_properties(robot_id, seed):
    numeric, _ = compiled(robot_id)
    q, qd, qdd = state(numeric, np.random.default_rng(seed))
    terms = numeric.dynamics(q, qd, qdd)
    D, C, phi, tau = terms
    # D symmetric positive definite
    close(D, D.T, 1e-14)
    assert np.linalg.eigvalsh(D).min() > 0
    # τ = D q̈ + C q̇ + φ equals Newton–Euler
    close(D @ qdd + C @ qd + phi, tau, 1e-11)
    close(numeric.rnea(q, qd, qdd), tau, 1e-12)
    close(numeric.rnea(q, qd, qdd, gravity=False), tau - phi, 1e-12)
    close(numeric.rnea(q, np.zeros(numeric.n), np.zeros(numeric.n)), phi, 1e-12)
    # C from polarisation = the Christoffel formula with ∂D/∂q by finite differences
    close(C, christoffel_coriolis(numeric, q, qd), 1e-7)
    close(numeric.coriolis_matrix(q, qd), C, 1e-13)
    # Ḋ − 2C skew-symmetric, Ḋ by central differences along q̇
    h = 1e-6
    Ddot = (numeric.inertia_matrix(q + h * qd) - numeric.inertia_matrix(q - h * qd)) / (2 * h)
    N = Ddot - 2 * C
    close(N + N.T, np.zeros_like(N), 1e-7, scale=max(1.0, float(np.abs(Ddot).max())))
    # forward dynamics inverts Newton–Euler
    close(numeric.forward_dynamics(q, qd, tau), qdd, 1e-8)


@pytest.mark.parametrize("robot_id", ["planar-2r-remote", "five-bar-parallelogram", "nonlinear"])
def test_rnea_vs_lagrange_finite_differences(robot_id):
    """τ_k = d/dt ∂L/∂q̇_k − ∂L/∂q_k with L = ½ q̇ᵀ D q̇ − V, all derivatives by central differences."""
    numeric, ref = compiled(robot_id)
    rng = np.random.default_rng(4)
    h = 1e-5
    for _ in range(3):
        q, qd, qdd = state(numeric, rng)
        n = numeric.n
        D = ref.inertia(q)
        Ddot = (ref.inertia(q + h * qd) - ref.inertia(q - h * qd)) / (2 * h)
        dK = np.zeros(n)
        for k in range(n):
            e = np.zeros(n)
            e[k] = h
            dK[k] = 0.5 * qd @ ((ref.inertia(q + e) - ref.inertia(q - e)) / (2 * h)) @ qd
        tau = D @ qdd + Ddot @ qd - dK + ref.gravity_vector(q)
        close(numeric.rnea(q, qd, qdd), tau, 1e-5)


# --------------------------------------------------------------------------------------------
# textbook closed forms (textbook.md problems 7 and 8)
# --------------------------------------------------------------------------------------------

P2R = dict(l1=1.0, l2=0.8, m1=1.0, m2=1.0, lc1=0.5, lc2=0.4, I1=0.1, I2=0.05, g=9.81)


@settings(max_examples=20, deadline=None, database=None)
@given(q1=st.floats(-3, 3), q2=st.floats(-3, 3), qd1=st.floats(-3, 3), qd2=st.floats(-3, 3))
def test_planar_2r_closed_form(q1, q2, qd1, qd2):
    numeric, _ = compiled("planar-2r")
    p = P2R
    c2, s2 = math.cos(q2), math.sin(q2)
    d11 = p["m1"] * p["lc1"] ** 2 + p["m2"] * (p["l1"] ** 2 + p["lc2"] ** 2 + 2 * p["l1"] * p["lc2"] * c2) + p["I1"] + p["I2"]
    d12 = p["m2"] * (p["lc2"] ** 2 + p["l1"] * p["lc2"] * c2) + p["I2"]
    d22 = p["m2"] * p["lc2"] ** 2 + p["I2"]
    h = -p["m2"] * p["l1"] * p["lc2"] * s2
    C = [[h * qd2, h * (qd1 + qd2)], [-h * qd1, 0.0]]
    g = p["g"]
    phi = [
        (p["m1"] * p["lc1"] + p["m2"] * p["l1"]) * g * math.cos(q1) + p["m2"] * p["lc2"] * g * math.cos(q1 + q2),
        p["m2"] * p["lc2"] * g * math.cos(q1 + q2),
    ]
    terms = numeric.dynamics([q1, q2], [qd1, qd2])
    close(terms.D, [[d11, d12], [d12, d22]], 1e-13)
    close(terms.C, C, 1e-12)
    close(terms.gravity, phi, 1e-12)
    V = p["m1"] * g * p["lc1"] * math.sin(q1) + p["m2"] * g * (p["l1"] * math.sin(q1) + p["lc2"] * math.sin(q1 + q2))
    assert numeric.potential_energy([q1, q2]) == pytest.approx(V, abs=1e-12)


@settings(max_examples=20, deadline=None, database=None)
@given(q1=st.floats(-3, 3), q2=st.floats(-3, 3))
def test_planar_2r_remote_closed_form(q1, q2):
    numeric, _ = compiled("planar-2r-remote")
    p = P2R
    d11 = p["m1"] * p["lc1"] ** 2 + p["m2"] * p["l1"] ** 2 + p["I1"]
    d12 = p["m2"] * p["l1"] * p["lc2"] * math.cos(q2 - q1)
    d22 = p["m2"] * p["lc2"] ** 2 + p["I2"]
    close(numeric.inertia_matrix([q1, q2]), [[d11, d12], [d12, d22]], 1e-13)
    phi = [(p["m1"] * p["lc1"] + p["m2"] * p["l1"]) * p["g"] * math.cos(q1), p["m2"] * p["lc2"] * p["g"] * math.cos(q2)]
    close(numeric.gravity_vector([q1, q2]), phi, 1e-12)


FIVE_BAR = dict(l1=0.6, l2=0.3, l3=0.6, l4=0.3, lc1=0.3, lc2=0.15, lc3=0.3, lc4=0.1,
                m1=2.0, m2=1.0, m3=2.0, m4=1.5, I1=0.06, I2=0.0075, I3=0.06, I4=0.02)


def five_bar_inertia(p, q1, q2):
    d11 = p["m1"] * p["lc1"] ** 2 + p["m3"] * p["lc3"] ** 2 + p["m4"] * p["l1"] ** 2 + p["I1"] + p["I3"]
    d12 = (p["m3"] * p["l2"] * p["lc3"] - p["m4"] * p["l1"] * p["lc4"]) * math.cos(q2 - q1)
    d22 = p["m2"] * p["lc2"] ** 2 + p["m3"] * p["l2"] ** 2 + p["m4"] * p["lc4"] ** 2 + p["I2"] + p["I4"]
    return np.array([[d11, d12], [d12, d22]])


@settings(max_examples=20, deadline=None, database=None)
@given(q1=st.floats(-3, 3), q2=st.floats(-3, 3))
def test_five_bar_closed_form(q1, q2):
    numeric, _ = compiled("five-bar-parallelogram")
    close(numeric.inertia_matrix([q1, q2]), five_bar_inertia(FIVE_BAR, q1, q2), 1e-13)


def test_five_bar_decouples_when_balanced():
    robot = load_robot("five-bar-parallelogram")
    p = dict(FIVE_BAR)
    p["lc4"] = p["m3"] * p["lc3"] * p["l2"] / (p["m4"] * p["l1"])  # m3 lc3 l2 = m4 lc4 l1 (0.2)
    numeric = NumericRobot.from_robot(robot, {"lc4": p["lc4"]})
    rng = np.random.default_rng(8)
    D0 = numeric.inertia_matrix([0.0, 0.0])
    assert abs(D0[0, 1]) < 1e-15 and D0[0, 1] == D0[1, 0]
    g = 9.81
    for _ in range(10):
        q = rng.uniform(-3, 3, 2)
        qd = rng.uniform(-3, 3, 2)
        qdd = rng.uniform(-3, 3, 2)
        terms = numeric.dynamics(q, qd, qdd)
        close(terms.D, D0, 1e-14)  # diagonal and constant
        close(terms.D, five_bar_inertia(p, *q), 1e-14)
        close(terms.C, np.zeros((2, 2)), 1e-14)  # all Christoffel symbols vanish
        # τ1 depends only on q1 and q̈1, τ2 only on q2 and q̈2
        phi1 = (p["m1"] * p["lc1"] + p["m3"] * p["lc3"] + p["m4"] * p["l1"]) * g * math.cos(q[0])
        phi2 = (p["m2"] * p["lc2"] + p["m3"] * p["l2"] - p["m4"] * p["lc4"]) * g * math.cos(q[1])
        close(terms.tau, [D0[0, 0] * qdd[0] + phi1, D0[1, 1] * qdd[1] + phi2], 1e-12)


# --------------------------------------------------------------------------------------------
# simulation and energies
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("robot_id", ["planar-2r", "five-bar-parallelogram", "scara"])
def test_free_motion_conserves_energy(robot_id):
    numeric, _ = compiled(robot_id)
    rng = np.random.default_rng(13)
    q0 = random_q(numeric, rng)
    qd0 = rng.uniform(-1, 1, numeric.n)
    sim = numeric.simulate(q0, qd0, None, dt=1e-3, steps=1000)
    assert sim.t.shape == (1001,) and sim.q.shape == (1001, numeric.n) and sim.qd.shape == (1001, numeric.n)
    assert sim.t[-1] == pytest.approx(1.0)
    close(sim.q[0], q0, 0)
    energy = [numeric.kinetic_energy(q, qd) + numeric.potential_energy(q) for q, qd in zip(sim.q[::50], sim.qd[::50])]
    E0 = energy[0]
    scale = max(abs(E0), numeric.kinetic_energy(q0, qd0), 1e-3)
    drift = max(abs(E - E0) for E in energy) / scale
    assert drift < 1e-4, drift
    assert np.abs(sim.q[-1] - q0).max() > 1e-3  # it did move


def test_simulate_with_torque_holds_against_gravity():
    numeric, _ = compiled("planar-2r")
    q0 = [0.4, 0.3]
    sim = numeric.simulate(q0, [0.0, 0.0], lambda t, q, qd: numeric.gravity_vector(q), dt=1e-2, steps=50)
    close(sim.q[-1], q0, 1e-10)
    constant = numeric.simulate(q0, [0.0, 0.0], numeric.gravity_vector(q0).tolist(), dt=1e-2, steps=5)
    close(constant.q[-1], q0, 1e-10)


def test_simulate_rejects_bad_arguments():
    numeric, _ = compiled("planar-2r")
    with pytest.raises(ValueError, match="dt"):
        numeric.simulate([0, 0], [0, 0], dt=0.0)
    with pytest.raises(ValueError, match="steps"):
        numeric.simulate([0, 0], [0, 0], steps=-1)
    with pytest.raises(ValueError, match="tau must have 2"):
        numeric.simulate([0, 0], [0, 0], [1.0], steps=1)


def test_no_links_no_dynamics():
    numeric = NumericRobot.from_robot(load_robot({"joints": [{"type": "R", "a": "1"}]}))
    assert not numeric.has_dynamics
    with pytest.raises(ValueError, match="no links"):
        numeric.inertia_matrix([0.0])


def test_singular_inertia_matrix_in_forward_dynamics():
    spec = {
        "joints": [{"type": "R", "a": "1"}, {"type": "R", "a": "1"}],
        "links": [
            {"mass": "1", "com": ["0", "0", "0"], "inertia": [["0.1", "0", "0"], ["0", "0.1", "0"], ["0", "0", "0.1"]]},
            {"mass": "0", "com": ["0", "0", "0"], "inertia": [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "0"]]},
        ],
    }
    numeric = NumericRobot.from_robot(load_robot(spec))
    with pytest.raises(ValueError, match="singular"):
        numeric.forward_dynamics([0.1, 0.2], [0, 0], [0, 0])
