"""Property tests of the symbolic Euler–Lagrange dynamics on random DH robots (1–4 joints).

Each random robot (full inertia tensors, both conventions, R and P joints,
gravity along and off base z) is derived once by the core (D, c_ijk, C, V, φ,
τ); the results, lambdified, are compared with Pinocchio (crba, rnea,
computeCoriolisMatrix, generalized gravity), the first-principles reference
and Robotics Toolbox where oracles.md says it is right. Twists and offsets are
multiples of π/2 (see test_core_regressions.py for arbitrary angles), except
the ``symbols`` cases, which carry arbitrary angles as symbols.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np
import pytest
import sympy
from hypothesis import given
from hypothesis import strategies as st

from app.model import robot_from_spec
from app.symbolic.dynamics import (
    acceleration_symbols,
    christoffel_symbols,
    coriolis_matrix,
    gravity_vector,
    inertia_matrix,
    joint_torques,
    potential_energy,
    velocity_symbols,
)

from .support import SETTINGS, numeric, o, parameter_values, snap_angles, spec_from_numeric

OFF_Z = (1.5, -2.0, -9.0)
# (seed, n, convention, types, gravity or None, angles)
CASES = [
    (101, 1, "standard", "P", None, "exact"), (102, 1, "modified", "R", None, "exact"),
    (103, 2, "standard", "RR", OFF_Z, "exact"), (104, 2, "modified", "PR", None, "exact"),
    (105, 2, "modified", "RP", OFF_Z, "exact"), (106, 3, "standard", "RPR", None, "exact"),
    (107, 3, "modified", "RRR", OFF_Z, "exact"), (108, 3, "standard", "PRR", OFF_Z, "exact"),
    (109, 4, "standard", "RRRR", None, "exact"), (110, 4, "modified", "RRPR", None, "exact"),
    (111, 2, "standard", "RR", None, "symbols"),
]
IDS = [f"{n}{conv[0]}-{types}-{'gxyz' if g else 'gz'}-{angles}-s{seed}" for seed, n, conv, types, g, angles in CASES]


@dataclass
class Dyn:
    r: o.NumericDHRobot
    robot: object
    n: int
    D: object  # q -> n×n
    Ddot: object  # (q, qd) -> n×n
    C: object  # (q, qd) -> n×n
    V: object  # q -> scalar
    phi: object  # q -> n
    dVdq: object  # q -> n, differentiated here from the core's V
    tau: object  # (q, qd, qdd) -> n
    christoffel: dict
    christoffel_fn: object  # q -> n×n×n, c[i,j,k]
    christoffel_ref: object  # q -> n×n×n from sympy.diff of the core's D


@cache
def dyn(key) -> Dyn:
    seed, n, convention, types, gravity, angles = key
    r = o.random_robot(np.random.default_rng(seed), n, convention, types, gravity=gravity)
    if angles == "exact":
        r = snap_angles(r)
    robot = robot_from_spec(spec_from_numeric(r, angles=angles))
    q = robot.joint_variables
    qd, qdd = velocity_symbols(q), acceleration_symbols(q)
    D = sympy.Matrix(inertia_matrix(robot))
    c = christoffel_symbols(D, q)
    C = coriolis_matrix(c, qd)
    V = potential_energy(robot)
    phi = gravity_vector(V, q)
    tau = joint_torques(D, C, phi, qd, qdd)
    values = parameter_values(robot)
    Ddot = sum((D.diff(qk) * qdk for qk, qdk in zip(q, qd)), sympy.zeros(n, n))
    c_ref = [[[sympy.Rational(1, 2) * (D[k, j].diff(q[i]) + D[k, i].diff(q[j]) - D[i, j].diff(q[k])) for k in range(n)]
              for j in range(n)] for i in range(n)]
    c_code = [[[c[(i + 1, j + 1, k + 1)] for k in range(n)] for j in range(n)] for i in range(n)]
    qq = [*q, *qd, *qdd]
    return Dyn(
        r, robot, n,
        D=numeric(D, q, values), Ddot=numeric(Ddot, [*q, *qd], values), C=numeric(C, [*q, *qd], values),
        V=numeric([V], q, values), phi=numeric(phi, q, values), dVdq=numeric([V.diff(x) for x in q], q, values),
        tau=numeric(tau, qq, values), christoffel=c,
        christoffel_fn=numeric(c_code, q, values), christoffel_ref=numeric(c_ref, q, values),
    )


def state(n: int):
    v = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False)
    vec = st.lists(v, min_size=n, max_size=n).map(np.array)
    return st.tuples(vec, vec, vec)


def close(a, b, tol=1e-8):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.allclose(a, b, rtol=tol, atol=tol * max(1.0, float(np.abs(b).max(initial=0.0))))


parametrize = pytest.mark.parametrize("key", CASES, ids=IDS)


@parametrize
@SETTINGS
@given(data=st.data())
def test_inertia_matrix_symmetric_positive_definite(key, data):
    d = dyn(key)
    q, _, _ = data.draw(state(d.n))
    D = d.D(*q)
    assert np.array_equal(D, D.T)
    assert np.linalg.eigvalsh(D).min() > 0


@parametrize
@SETTINGS
@given(data=st.data())
def test_inertia_matrix_matches_oracles(key, data):
    d = dyn(key)
    q, _, _ = data.draw(state(d.n))
    D = d.D(*q)
    assert close(D, o.pin_crba(d.r, q)), "Pinocchio crba"
    assert close(D, o.first_principles_inertia(d.r, q)), "first principles"
    try:
        assert close(D, o.rtb_inertia(d.r, q)), "RTB inertia"
    except o.OracleUnsupported:
        assert close(D, o.rtb_inertia(d.r, q, python=True)), "RTB rne_python"


@parametrize
@SETTINGS
@given(data=st.data())
def test_Ddot_minus_2C_is_skew_symmetric(key, data):
    d = dyn(key)
    q, qd, _ = data.draw(state(d.n))
    N = d.Ddot(*q, *qd) - 2 * d.C(*q, *qd)
    assert np.allclose(N, -N.T, atol=1e-9 * max(1.0, np.abs(N).max()))


@parametrize
@SETTINGS
@given(data=st.data())
def test_coriolis_matrix_is_the_christoffel_one(key, data):
    """Pinocchio's computeCoriolisMatrix *is* C_kj = Σ_i c_ijk q̇_i (oracles.md)."""
    d = dyn(key)
    q, qd, _ = data.draw(state(d.n))
    C = d.C(*q, *qd)
    assert close(C, o.pin_coriolis(d.r, q, qd), 1e-7), "Pinocchio Coriolis matrix"
    assert close(C, o.first_principles_coriolis(d.r, q, qd), 1e-5), "first principles (central differences)"


@parametrize
def test_christoffel_symbols_follow_the_formula(key):
    """c_ijk from the core = ½(∂d_kj/∂q_i + ∂d_ki/∂q_j − ∂d_ij/∂q_k) recomputed here by sympy.diff; c_ijk = c_jik."""
    d = dyn(key)
    assert len(d.christoffel) == d.n**3
    assert set(d.christoffel) == {(i, j, k) for i in range(1, d.n + 1) for j in range(1, d.n + 1) for k in range(1, d.n + 1)}
    rng = np.random.default_rng(key[0])
    for _ in range(3):
        q = rng.uniform(-math.pi, math.pi, d.n)
        c = d.christoffel_fn(*q)
        assert close(c, d.christoffel_ref(*q))
        assert close(c, np.swapaxes(c, 0, 1))


@parametrize
@SETTINGS
@given(data=st.data())
def test_gravity_and_potential(key, data):
    d = dyn(key)
    q, _, _ = data.draw(state(d.n))
    phi = d.phi(*q)
    assert close(phi, d.dVdq(*q)), "φ = ∂V/∂q"
    assert close(phi, o.pin_gravity(d.r, q)), "Pinocchio generalized gravity"
    assert close(phi, o.first_principles_gravity(d.r, q)), "first principles"
    frames = o.first_principles_link_frames(d.r, q)
    g = np.asarray(d.r.gravity)
    V = -sum(d.r.mass[i] * g @ (T[:3, :3] @ np.asarray(d.r.com[i]) + T[:3, 3]) for i, T in enumerate(frames))
    assert math.isclose(float(d.V(*q)[0]), V, rel_tol=1e-9, abs_tol=1e-9), "V = −Σ m gᵀ r_c"


@parametrize
@SETTINGS
@given(data=st.data())
def test_torques_match_inverse_dynamics(key, data):
    d = dyn(key)
    q, qd, qdd = data.draw(state(d.n))
    tau = d.tau(*q, *qd, *qdd)
    assert close(tau, d.D(*q) @ qdd + d.C(*q, *qd) @ qd + d.phi(*q)), "τ = D q̈ + C q̇ + φ"
    assert close(tau, o.pin_rnea(d.r, q, qd, qdd)), "Pinocchio rnea"
    assert close(tau, o.first_principles_rne(d.r, q, qd, qdd), 1e-5), "first principles"
    try:
        assert close(tau, o.rtb_rne(d.r, q, qd, qdd)), "RTB rne"
    except o.OracleUnsupported:  # the C frne bug cases of oracles.md: its pure-Python path is right
        assert close(tau, o.rtb_rne(d.r, q, qd, qdd, python=True)), "RTB rne_python"
