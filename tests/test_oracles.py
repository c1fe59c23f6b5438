"""The three oracles in tests/oracles.py agree with each other and with
textbook closed forms. No import of the ``app`` package."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("roboticstoolbox")
pytest.importorskip("pinocchio")

try:  # tests/ as a package or as a plain directory on sys.path
    from tests import oracles as o
except ModuleNotFoundError:  # pragma: no cover
    import oracles as o


# ---------------------------------------------------------------------------
# The random robot set: 2-7 joints, both conventions, R/P mixes, including a
# prismatic first joint in both conventions and random gravity directions.
# ---------------------------------------------------------------------------

_TYPES = [
    "RR", "PR", "RP", "RRR", "PRR", "RPR", "RRP", "PPR", "RRRR", "PRRP",
    "RRRRR", "RPRRP", "RRRRRR", "PRRRRR", "RRPRRR", "RRRRRRR", "PRRRRRR", "RRRPRRP",
    None, None,
]
CASES = [(conv, i, t) for conv in ("standard", "modified") for i, t in enumerate(_TYPES)]


def _case(conv, i, types):
    rng = np.random.default_rng(1000 * (conv == "modified") + i)
    n = len(types) if types else int(rng.integers(2, 8))
    gravity = [0.0, 0.0, -9.81] if i % 3 else list(rng.normal(size=3) * 6.0)
    r = o.random_robot(rng, n, conv, types=types, gravity=gravity)
    q = rng.uniform(-math.pi, math.pi, n)
    qd = rng.uniform(-2, 2, n)
    qdd = rng.uniform(-2, 2, n)
    return r, q, qd, qdd


def _ids(c):
    conv, i, t = c
    return f"{conv[:3]}-{i}-{t or 'rand'}"


def _close(a, b, tol):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    scale = max(1.0, float(np.abs(b).max()))
    err = float(np.abs(a - b).max())
    assert err <= tol * scale, f"max error {err:.3e} (scale {scale:.3g})"


@pytest.fixture(params=CASES, ids=[_ids(c) for c in CASES])
def case(request):
    return _case(*request.param)


def test_random_robot_is_physical(case):
    r, *_ = case
    assert 2 <= r.n <= 7
    for m, I in zip(r.mass, r.inertia):
        assert 0.5 <= m <= 5.0
        I = np.asarray(I)
        np.testing.assert_allclose(I, I.T, atol=1e-15)
        ev = np.linalg.eigvalsh(I)
        assert ev.min() > 0
        assert ev[0] + ev[1] > ev[2]  # triangle inequality
    assert all(-1 <= x <= 1 for x in r.a + r.d)


def test_kinematics_agree(case):
    r, q, *_ = case
    T_pin = o.pin_fk(r, q)
    _close(o.rtb_fk(r, q), T_pin, 1e-12)
    _close(o.first_principles_fk(r, q), T_pin, 1e-12)
    J_pin = o.pin_jacobian(r, q)
    _close(o.rtb_jacob0(r, q), J_pin, 1e-12)
    _close(o.first_principles_jacobian(r, q), J_pin, 1e-12)


def test_dynamics_agree(case):
    r, q, qd, qdd = case
    D = o.pin_crba(r, q)
    np.testing.assert_allclose(D, D.T, atol=1e-14)
    assert np.linalg.eigvalsh(D).min() > 0
    g = o.pin_gravity(r, q)
    tau = o.pin_rnea(r, q, qd, qdd)
    _close(o.first_principles_inertia(r, q), D, 1e-12)
    _close(o.first_principles_gravity(r, q), g, 1e-12)
    _close(o.first_principles_rne(r, q, qd, qdd), tau, 1e-7)  # dD/dq by central differences
    _close(D @ qdd + o.pin_coriolis(r, q, qd) @ qd + g, tau, 1e-12)
    # RTB, C path where it is trusted, rne_python (python=True) everywhere
    bad_D = r.convention == "modified" and r.types[0] == "P"
    g_xy = math.hypot(r.gravity[0], r.gravity[1]) > 0
    bad_g = r.types[0] == "P" and (r.convention == "modified" or (r.n > 1 and g_xy))
    if bad_D:
        with pytest.raises(o.OracleUnsupported):
            o.rtb_inertia(r, q)
    else:
        _close(o.rtb_inertia(r, q), D, 1e-12)
    if bad_g:
        with pytest.raises(o.OracleUnsupported):
            o.rtb_gravload(r, q)
        with pytest.raises(o.OracleUnsupported):
            o.rtb_rne(r, q, qd, qdd)
    else:
        _close(o.rtb_gravload(r, q), g, 1e-12)
        _close(o.rtb_rne(r, q, qd, qdd), tau, 1e-12)
    if bad_D or bad_g:
        _close(o.rtb_inertia(r, q, python=True), D, 1e-12)
        _close(o.rtb_gravload(r, q, python=True), g, 1e-12)
        _close(o.rtb_rne(r, q, qd, qdd, python=True), tau, 1e-12)


def test_pinocchio_coriolis_properties(case):
    r, q, qd, _ = case
    C = o.pin_coriolis(r, q, qd)
    # C qd = rnea(q, qd, 0) - g(q)
    _close(C @ qd, o.pin_rnea(r, q, qd, np.zeros(r.n)) - o.pin_gravity(r, q), 1e-12)
    # Ddot - 2C is skew-symmetric (Ddot by central differences along qd)
    h = 1e-6
    Ddot = (o.pin_crba(r, q + h * qd) - o.pin_crba(r, q - h * qd)) / (2 * h)
    N = Ddot - 2 * C
    _close(N + N.T, np.zeros_like(N), 1e-7)
    # ... and it *is* the Christoffel-symbol C (not merely another factorisation)
    _close(C, o.first_principles_coriolis(r, q, qd), 1e-7)


def test_christoffel_symmetry():
    for c in CASES:
        r, q, *_ = _case(*c)
        if r.n <= 4:
            ch = o.first_principles_christoffel(r, q)
            np.testing.assert_allclose(ch, np.swapaxes(ch, 0, 1), atol=1e-12)  # c_ijk = c_jik


# ---------------------------------------------------------------------------
# Gravity sign conventions
# ---------------------------------------------------------------------------


def _lone_slider(convention, gravity):
    """One prismatic joint along base z carrying a point mass of 2 kg."""
    return o.NumericDHRobot(
        convention, ["P"], [0.0], [0.0], [0.0], [0.0], [2.0],
        [[0.0, 0.0, 0.0]], [np.zeros((3, 3)).tolist()], gravity,
    )


@pytest.mark.parametrize("convention", ["standard", "modified"])
@pytest.mark.parametrize("sign", [-1.0, 1.0])
def test_gravity_sign_lone_slider(convention, sign):
    # gravity = [0, 0, -9.81] (down is -z): holding torque is +m g
    r = _lone_slider(convention, [0.0, 0.0, sign * 9.81])
    q = np.array([0.3])
    expected = np.array([-sign * 2.0 * 9.81])
    np.testing.assert_allclose(o.pin_gravity(r, q), expected, atol=1e-12)
    np.testing.assert_allclose(o.first_principles_gravity(r, q), expected, atol=1e-12)
    np.testing.assert_allclose(o.first_principles_inertia(r, q), [[2.0]], atol=1e-12)
    np.testing.assert_allclose(o.pin_crba(r, q), [[2.0]], atol=1e-12)
    np.testing.assert_allclose(o.pin_rnea(r, q, [0.0], [1.5]), expected + 3.0, atol=1e-12)
    if convention == "standard":
        np.testing.assert_allclose(o.rtb_gravload(r, q), expected, atol=1e-12)
        np.testing.assert_allclose(o.rtb_inertia(r, q), [[2.0]], atol=1e-12)
        np.testing.assert_allclose(o.rtb_rne(r, q, [0.0], [1.5]), expected + 3.0, atol=1e-12)
    else:
        with pytest.raises(o.OracleUnsupported):
            o.rtb_gravload(r, q)


def test_rtb_gravity_is_the_physical_vector():
    """RTB's DHRobot.gravity and gravity= take the physical vector (no negation)."""
    r = _lone_slider("standard", [0.0, 0.0, -9.81])
    robot = o.rtb_robot(r)
    np.testing.assert_allclose(robot.gravity, [0.0, 0.0, -9.81])
    np.testing.assert_allclose(robot.gravload([0.3]), [2 * 9.81])
    np.testing.assert_allclose(robot.gravload([0.3], gravity=[0, 0, 9.81]), [-2 * 9.81])
    np.testing.assert_allclose(robot.rne([0.3], [0.0], [0.0], gravity=[0, 0, 9.81]), [-2 * 9.81])
    robot.gravity = [0.0, 0.0, 9.81]
    np.testing.assert_allclose(robot.gravload([0.3]), [-2 * 9.81])


def test_pinocchio_gravity_from_robot():
    r = _lone_slider("standard", [1.0, 2.0, 3.0])
    model, _, _ = o.pin_model(r)
    np.testing.assert_allclose(model.gravity.linear, [1.0, 2.0, 3.0])
    np.testing.assert_allclose(model.gravity.angular, [0.0, 0.0, 0.0])


@pytest.mark.xfail(strict=True, reason="known RTB 1.5 bug: modified DH, prismatic first joint")
def test_rtb_mdh_prismatic_first_joint_bug():
    """Documents the RTB bug the oracle guards against. Strict: an XPASS fails the suite, which means RTB fixed
    it and the OracleUnsupported guard in tests/oracles.py can be relaxed."""
    r = _lone_slider("modified", [0.0, 0.0, -9.81])
    robot = o.rtb_robot(r)
    np.testing.assert_allclose(robot.inertia([0.3]), [[2.0]], atol=1e-9)  # RTB gives [[0]]


@pytest.mark.xfail(strict=True, reason="known RTB 1.5 bug: standard DH, prismatic joint 1, gravity off z")
def test_rtb_dh_prismatic_first_joint_sideways_gravity_bug():
    """Strict: an XPASS fails the suite, which means RTB fixed it and that OracleUnsupported case can go."""
    rng = np.random.default_rng(11)
    r = o.random_robot(rng, 2, "standard", types="PR", gravity=[3.0, -2.0, -9.0])
    q = rng.uniform(-2, 2, 2)
    np.testing.assert_allclose(o.rtb_robot(r).gravload(q, gravity=r.gravity), o.pin_gravity(r, q), atol=1e-9)


def test_rtb_coriolis_is_christoffel_too():
    rng = np.random.default_rng(12)
    for conv in ("standard", "modified"):
        r = o.random_robot(rng, 3, conv, types="RPR")
        q, qd = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3)
        _close(np.asarray(o.rtb_robot(r).coriolis(q, qd)), o.pin_coriolis(r, q, qd), 1e-12)


# ---------------------------------------------------------------------------
# Planar 2R closed form (Spong, Hutchinson & Vidyasagar, sec. 7.4)
# ---------------------------------------------------------------------------

P2R = dict(l1=1.1, l2=0.8, lc1=0.45, lc2=0.35, m1=3.0, m2=2.0, I1=0.21, I2=0.09, g=9.81)


@pytest.mark.parametrize("convention", ["standard", "modified"])
@pytest.mark.parametrize("qv", [(0.0, 0.0), (0.4, -1.1), (2.5, 1.9), (-1.2, 3.0)])
def test_planar_2r_closed_form(convention, qv):
    p = P2R
    r = o.planar_2r(**p, convention=convention)
    q = np.array(qv)
    qd = np.array([0.7, -1.3])
    q1, q2 = q
    c1, c2, s2, c12 = math.cos(q1), math.cos(q2), math.sin(q2), math.cos(q1 + q2)
    m1, m2, l1, lc1, lc2, I1, I2, g = (p[k] for k in ("m1", "m2", "l1", "lc1", "lc2", "I1", "I2", "g"))
    d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I1 + I2
    d12 = m2 * (lc2**2 + l1 * lc2 * c2) + I2
    d22 = m2 * lc2**2 + I2
    D = np.array([[d11, d12], [d12, d22]])
    G = np.array([(m1 * lc1 + m2 * l1) * g * c1 + m2 * lc2 * g * c12, m2 * lc2 * g * c12])
    h = -m2 * l1 * lc2 * s2
    C = np.array([[h * qd[1], h * (qd[0] + qd[1])], [-h * qd[0], 0.0]])
    l2 = p["l2"]
    tip = np.array([l1 * c1 + l2 * c12, l1 * math.sin(q1) + l2 * math.sin(q1 + q2), 0.0])

    if convention == "modified":  # the last modified-DH frame sits at joint 2
        tip = np.array([l1 * c1, l1 * math.sin(q1), 0.0])
    for fk in (o.rtb_fk, o.pin_fk, o.first_principles_fk):
        T = fk(r, q)
        np.testing.assert_allclose(T[:3, 3], tip, atol=1e-12)
        np.testing.assert_allclose(T[2, 2], 1.0, atol=1e-12)
    for inertia in (o.rtb_inertia, o.pin_crba, o.first_principles_inertia):
        np.testing.assert_allclose(inertia(r, q), D, atol=1e-12)
    for grav in (o.rtb_gravload, o.pin_gravity, o.first_principles_gravity):
        np.testing.assert_allclose(grav(r, q), G, atol=1e-12)
    np.testing.assert_allclose(o.pin_coriolis(r, q, qd), C, atol=1e-12)
    np.testing.assert_allclose(o.first_principles_coriolis(r, q, qd), C, atol=1e-8)
    qdd = np.array([0.3, 0.9])
    tau = D @ qdd + C @ qd + G
    np.testing.assert_allclose(o.rtb_rne(r, q, qd, qdd), tau, atol=1e-12)
    np.testing.assert_allclose(o.pin_rnea(r, q, qd, qdd), tau, atol=1e-12)
    np.testing.assert_allclose(o.first_principles_rne(r, q, qd, qdd), tau, atol=1e-8)


def test_dh_to_joint_placements_reproduce_fk():
    """The documented conversion: composing placements and joint motions gives the DH FK."""
    rng = np.random.default_rng(7)
    for conv in ("standard", "modified"):
        r = o.random_robot(rng, 5, conv, types="RPRPR")
        q = rng.uniform(-2, 2, 5)
        joints, bodies, ee = o.dh_to_joint_placements(r)
        T = np.eye(4)
        frames = o.first_principles_link_frames(r, q)
        for i in range(r.n):
            M = o._rz(q[i]) if r.types[i] == "R" else o._tz(q[i])
            T = T @ joints[i] @ M
            np.testing.assert_allclose(T @ bodies[i], frames[i], atol=1e-12)
        np.testing.assert_allclose(T @ ee, frames[-1], atol=1e-12)


def test_bad_input_rejected():
    with pytest.raises(ValueError):
        o.NumericDHRobot("craig", ["R"], [0], [0], [0], [0], [1], [[0, 0, 0]], [np.eye(3).tolist()])
    with pytest.raises(ValueError):
        o.NumericDHRobot("standard", ["R", "X"], [0] * 2, [0] * 2, [0] * 2, [0] * 2, [1] * 2,
                         [[0, 0, 0]] * 2, [np.eye(3).tolist()] * 2)
    r = o.random_robot(np.random.default_rng(0), 3, "standard")
    with pytest.raises(ValueError):
        o.pin_fk(r, np.zeros(2))
