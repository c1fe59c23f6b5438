"""Rigid-body dynamics of a DH robot with extra bodies and coupled drives, numerically.

The robot is a tree of elementary motions (:mod:`app.numeric.compile`): the
serial chain, with the extra bodies of closed chains and drive trains
branching off DH frame k.  Every variable motion m has a value v_m(q), with
G_mj = ∂v_m/∂q_j and H_mjk = ∂²v_m/∂q_j∂q_k, so its rates are

    v̇_m = Σ_j G_mj q̇_j,   v̈_m = Σ_j G_mj q̈_j + Σ_jk H_mjk q̇_j q̇_k,

and a generalised force f_m on motion m acts on joint j as τ_j = Σ_m G_mj f_m
(virtual work).  Two independent computations follow:

* Euler–Lagrange (Spong, Hutchinson & Vidyasagar, *Robot Modeling and
  Control*, ch. 7; textbook.md problems 8 and 10): with the Jacobians J_vb,
  J_ωb of each body's centre of mass by the same chain rule as
  :func:`~app.numeric.kinematics.jacobian`,
  D(q) = Σ_b m_b J_vbᵀ J_vb + J_ωbᵀ R_b I_b R_bᵀ J_ωb and
  φ(q) = ∂V/∂q = −Σ_b m_b J_vbᵀ g;
* recursive Newton–Euler in spatial vectors in base coordinates
  (Featherstone, *Rigid Body Dynamics Algorithms*, 2008, ch. 2 and §5.3):
  the twist of motion m is ξ_m = (u, p × u) for a rotation about the axis u
  through p and (0, u) for a translation; node velocities are sums over
  ancestors V_m = Σ_{a ≼ m} ξ_a v̇_a, accelerations
  A_b = −(0, g) + Σ_{a ≼ b} (ξ_a v̈_a + V_a × ξ_a v̇_a) (gravity as a base
  acceleration); each body's wrench about the base origin is
  F_b = I_b A_b + V_b ×* I_b V_b with I_b its spatial inertia about the base
  origin (the same as (n_c + c × f, f) with f = m a_c, n_c = I ω̇ + ω × I ω);
  the wrench carried by motion m is the sum over the bodies it moves, and
  f_m = ξ_mᵀ F.
  Because the tree is summed with ancestry matrices this runs vectorised over
  many (q̇, q̈) pairs at the same q, which :func:`coriolis_matrix` uses.

The Christoffel Coriolis matrix C (Spong ch. 7, textbook.md problem 10:
C_kj = Σ_i c_ijk q̇_i, c_ijk = ½(∂d_kj/∂q_i + ∂d_ki/∂q_j − ∂d_ij/∂q_k)) comes from the velocity
product term h(w) = rnea(q, w, 0) without gravity, which is the quadratic
form Σ_ij c_ijk w_i w_j; by polarisation
C[:, j] = ½ (h(q̇ + e_j) − h(q̇) − h(e_j)), exactly.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np

from app.numeric.kinematics import check_vector, motion_derivatives, motion_second_derivatives, motion_values, run_program
from app.numeric.kinematics import cross as _cross
from app.numeric.program import Compiled


class DynamicsTerms(NamedTuple):
    """D(q), C(q, q̇), φ(q) and τ = D q̈ + C q̇ + φ at one state."""

    D: np.ndarray
    C: np.ndarray
    gravity: np.ndarray
    tau: np.ndarray


class Simulation(NamedTuple):
    """A simulated trajectory: times (steps+1,), joint positions and velocities (steps+1, n)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray


class _TreeState(NamedTuple):
    """The tree of motions and the bodies at one q, shared by the dynamics functions."""

    xi: np.ndarray  # (M, 6) twists of the variable motions, (ω, v_O), base frame
    U: np.ndarray  # (M, 3) axes, base frame
    P: np.ndarray  # (M, 3) points on the axes, base frame
    com_in_base: np.ndarray  # (B, 3) centres of mass
    inertia_in_base: np.ndarray  # (B, 3, 3) inertia tensors about the com, base axes
    spatial_at_origin: np.ndarray  # (B, 6, 6) spatial inertias about the base origin, base axes
    G: np.ndarray  # (M, n)
    H: np.ndarray | None  # (M, n, n)


def _skew(c: np.ndarray) -> np.ndarray:
    """[c]× for each row of a (B, 3) array: [c]× v = c × v."""
    S = np.zeros(c.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2], S[..., 1, 2] = -c[..., 2], c[..., 1], -c[..., 0]
    S[..., 1, 0], S[..., 2, 0], S[..., 2, 1] = c[..., 2], -c[..., 1], c[..., 0]
    return S


def _require_dynamics(model: Compiled) -> None:
    if not model.has_dynamics:
        raise ValueError("this robot has no links (masses, centres of mass, inertia tensors), so it has no dynamics")


def _tree_state(model: Compiled, q: list[float]) -> _TreeState:
    vals = motion_values(model, q)
    frames, axes, bodies = run_program(model.program, vals)
    M = len(axes)
    G = motion_derivatives(model, q)
    H = motion_second_derivatives(model, q)
    rot = model.variable_rotation
    if M:
        A = np.array(axes, dtype=float)
        U, P = A[:, :3], A[:, 3:]
        xi = np.concatenate((U * rot[:, None], np.where(rot[:, None], _cross(P, U), U)), axis=1)
    else:
        U = P = np.zeros((0, 3))
        xi = np.zeros((0, 6))
    records = np.array(frames + bodies, dtype=float).reshape(-1, 4, 4)[model.body_record_rows]
    R, o = records[:, :3, :3], records[:, :3, 3]
    com = o + (R @ model.com_in_body[:, :, None])[:, :, 0]
    inertia = R @ model.inertia_in_body @ np.swapaxes(R, 1, 2)
    # spatial inertia about the base origin (Featherstone ch. 2): [[I_c + m [c]×[c]×ᵀ, m [c]×], [m [c]×ᵀ, m 1]]
    m = model.body_masses[:, None, None]
    cx = _skew(com)
    spatial = np.empty((len(model.body_masses), 6, 6))
    spatial[:, :3, :3] = inertia - m * (cx @ cx)
    spatial[:, :3, 3:] = m * cx
    spatial[:, 3:, :3] = -m * cx
    spatial[:, 3:, 3:] = m * np.eye(3)
    return _TreeState(xi, U, P, com, inertia, spatial, G, H)


def _body_jacobians(model: Compiled, st: _TreeState) -> tuple[np.ndarray, np.ndarray]:
    """J_vb (B, 3, n) of each body's centre of mass and J_ωb (B, 3, n), by the chain rule over its motions."""
    rot = model.variable_rotation
    U, P = st.U, st.P
    lin = np.where(rot[None, :, None], _cross(U[None, :, :], st.com_in_base[:, None, :] - P[None, :, :]), U[None, :, :])
    Jv = np.einsum("bm,bmx,mj->bxj", model.body_motions, lin, st.G)
    Jw = np.einsum("bm,mx,mj->bxj", model.body_motions, U * rot[:, None], st.G)
    return Jv, Jw


# -- Lagrange -----------------------------------------------------------------------------------
def _inertia_from(model: Compiled, st: _TreeState, jacobians: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    Jv, Jw = jacobians
    mJv = Jv * model.body_masses[:, None, None]
    D = np.einsum("bxi,bxj->ij", mJv, Jv) + np.einsum("bxi,bxj->ij", Jw, st.inertia_in_base @ Jw)
    return (D + D.T) / 2


def _gravity_from(model: Compiled, jacobians: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    Jv, _ = jacobians
    return -np.einsum("b,bxj,x->j", model.body_masses, Jv, model.gravity)


def inertia_matrix(model: Compiled, q: Any) -> np.ndarray:
    """D(q) = Σ_b m_b J_vbᵀ J_vb + J_ωbᵀ R_b I_b R_bᵀ J_ωb over links and extra bodies (Spong ch. 7).

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> inertia_matrix(compile_robot(load_robot("planar-2r")), [0.0, 0.0]).round(6)   # d11 = m1 lc1² + m2 (l1² + lc2² + 2 l1 lc2) + I1 + I2, …
    array([[2.36, 0.61],
           [0.61, 0.21]])
    """
    _require_dynamics(model)
    st = _tree_state(model, check_vector(q, model.n, "q"))
    return _inertia_from(model, st, _body_jacobians(model, st))


def gravity_vector(model: Compiled, q: Any) -> np.ndarray:
    """φ(q) = ∂V/∂q = −Σ_b m_b J_vbᵀ g, V = −Σ_b m_b gᵀ r_cb (Spong ch. 7; g is the gravity vector).

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> gravity_vector(compile_robot(load_robot("planar-2r")), [0.0, 0.0]).round(4)   # (m1 lc1 + m2 l1 + m2 lc2) g, m2 lc2 g
    array([18.639,  3.924])
    """
    _require_dynamics(model)
    st = _tree_state(model, check_vector(q, model.n, "q"))
    return _gravity_from(model, _body_jacobians(model, st))


# -- Newton–Euler -------------------------------------------------------------------------------
def _rnea_batch(model: Compiled, st: _TreeState, QD: np.ndarray, QDD: np.ndarray, gscale: np.ndarray) -> np.ndarray:
    """τ for K rows of (q̇, q̈, gravity factor) at one q: (K, n)."""
    xi, G = st.xi, st.G
    S = model.body_motions
    vd = QD @ G.T  # (K, M) motion rates
    vdd = QDD @ G.T
    if st.H is not None:
        vdd = vdd + np.einsum("mjk,Kj,Kk->Km", st.H, QD, QD)
    xv = xi[None, :, :] * vd[:, :, None]  # (K, M, 6) ξ_m v̇_m
    V = model.motion_ancestry @ xv  # (K, M, 6) velocity of the frame after each motion
    # κ_m = V_m × ξ_m v̇_m (spatial motion cross product (ω, v) × (ω', v') = (ω × ω', ω × v' + v × ω'))
    w, v = V[..., :3], V[..., 3:]
    cr = _cross(np.stack((w, w, v), axis=-2), np.stack((xv[..., :3], xv[..., 3:], xv[..., :3]), axis=-2))
    zeta = xi[None, :, :] * vdd[:, :, None]
    zeta[..., :3] += cr[..., 0, :]
    zeta[..., 3:] += cr[..., 1, :] + cr[..., 2, :]
    Vb = S @ xv  # (K, B, 6) body velocities
    Ab = S @ zeta  # body accelerations, then gravity as a base acceleration −(0, g)
    Ab[..., 3:] -= gscale[:, None, None] * model.gravity
    I = st.spatial_at_origin[None]
    h = (I @ Vb[..., None])[..., 0]  # momenta
    F = (I @ Ab[..., None])[..., 0]  # F_b = I_b A_b + V_b ×* I_b V_b
    wb, vb = Vb[..., :3], Vb[..., 3:]
    cr = _cross(np.stack((wb, vb, wb), axis=-2), np.stack((h[..., :3], h[..., 3:], h[..., 3:]), axis=-2))
    F[..., :3] += cr[..., 0, :] + cr[..., 1, :]
    F[..., 3:] += cr[..., 2, :]
    Fm = S.T @ F  # (K, M, 6) wrench carried by each motion
    fm = np.einsum("Kmx,mx->Km", Fm, xi)
    return fm @ G


def _polarisation_rates(qd: list[float]) -> np.ndarray:
    """The 2n + 1 rows q̇ + e_j, e_j, q̇ whose velocity terms give C by polarisation (module docstring)."""
    eye = np.eye(len(qd))
    w = np.array(qd)
    return np.vstack((w[None, :] + eye, eye, w[None, :]))


def _coriolis_by_polarisation(h: np.ndarray, n: int) -> np.ndarray:
    """C[:, j] = ½ (h(q̇ + e_j) − h(e_j) − h(q̇)) from the velocity terms h of :func:`_polarisation_rates`."""
    return 0.5 * (h[:n] - h[n:2 * n] - h[2 * n][None, :]).T


def rnea(model: Compiled, q: Any, qd: Any, qdd: Any, gravity: bool = True) -> np.ndarray:
    """τ = D(q) q̈ + C(q, q̇) q̇ + φ(q) by recursive Newton–Euler over the tree of motions (Featherstone §5.3).

    ``gravity=False`` leaves out φ.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> rnea(compile_robot(load_robot("planar-2r")), [0.0, 0.0], [0.0, 0.0], [1.0, 0.0]).round(4)   # first column of D plus φ
    array([20.999,  4.534])
    """
    _require_dynamics(model)
    n = model.n
    qv = check_vector(q, n, "q")
    QD = np.array([check_vector(qd, n, "qd")])
    QDD = np.array([check_vector(qdd, n, "qdd")])
    return _rnea_batch(model, _tree_state(model, qv), QD, QDD, np.array([1.0 if gravity else 0.0]))[0]


def coriolis_matrix(model: Compiled, q: Any, qd: Any) -> np.ndarray:
    """C(q, q̇) with C_kj = Σ_i c_ijk q̇_i, the Christoffel form (Spong ch. 7), for which Ḋ − 2C is skew.

    Computed by polarisation of the Newton–Euler velocity term (module docstring).

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> coriolis_matrix(compile_robot(load_robot("planar-2r")), [0.0, math.pi / 2], [1.0, 0.0]).round(6) + 0.0   # h = −m2 l1 lc2 s2 = −0.4: [[h q̇2, h(q̇1 + q̇2)], [−h q̇1, 0]]
    array([[ 0. , -0.4],
           [ 0.4,  0. ]])
    """
    _require_dynamics(model)
    st = _tree_state(model, check_vector(q, model.n, "q"))
    QD = _polarisation_rates(check_vector(qd, model.n, "qd"))
    h = _rnea_batch(model, st, QD, np.zeros_like(QD), np.zeros(2 * model.n + 1))
    return _coriolis_by_polarisation(h, model.n)


def christoffel_symbols(model: Compiled, q: Any) -> np.ndarray:
    """c[i, j, k] = c_(i+1)(j+1)(k+1) = ½(∂d_kj/∂q_i + ∂d_ki/∂q_j − ∂d_ij/∂q_k) at q (Spong ch. 7, textbook.md problem 10).

    The velocity term h_k(w) = Σ_ij c_ijk w_i w_j of Newton–Euler (no gravity, no q̈) is a quadratic form
    with symmetric coefficients, so c_ijk = ½(h_k(e_i + e_j) − h_k(e_i) − h_k(e_j)) (c_iik = h_k(e_i)), exactly,
    from one batched pass over the rows e_i + e_j and e_i.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> c = christoffel_symbols(compile_robot(load_robot("planar-2r")), [0.0, math.pi / 2])   # h = −m2 l1 lc2 s2 = −0.4
    >>> [round(float(c[i, j, k]), 9) + 0.0 for i, j, k in ((0, 1, 0), (1, 0, 0), (1, 1, 0), (0, 0, 1), (0, 0, 0), (1, 1, 1))]   # c121 = c211 = c221 = h, c112 = −h
    [-0.4, -0.4, -0.4, 0.4, 0.0, 0.0]
    """
    _require_dynamics(model)
    n = model.n
    st = _tree_state(model, check_vector(q, n, "q"))
    eye = np.eye(n)
    pairs = (eye[:, None, :] + eye[None, :, :]).reshape(n * n, n)  # row i*n + j: e_i + e_j
    rows = np.vstack((pairs, eye))
    h = _rnea_batch(model, st, rows, np.zeros_like(rows), np.zeros(len(rows)))
    single = h[n * n :]  # (n, n): h(e_i)
    return 0.5 * (h[: n * n].reshape(n, n, n) - single[:, None, :] - single[None, :, :])


def dynamics(model: Compiled, q: Any, qd: Any = None, qdd: Any = None) -> DynamicsTerms:
    """D, C, φ and τ = D q̈ + C q̇ + φ (from Newton–Euler) at one state, sharing the kinematics; q̇, q̈ default to 0.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> terms = dynamics(compile_robot(load_robot("planar-2r")), [0.1, 0.2], [0.3, 0.4], [0.5, 0.6])
    >>> [a.shape for a in terms]
    [(2, 2), (2, 2), (2,), (2,)]
    """
    _require_dynamics(model)
    n = model.n
    qv = check_vector(q, n, "q")
    qdv = check_vector(qd, n, "qd") if qd is not None else [0.0] * n
    qddv = check_vector(qdd, n, "qdd") if qdd is not None else [0.0] * n
    st = _tree_state(model, qv)
    QD = np.vstack((_polarisation_rates(qdv), np.array(qdv)[None, :]))  # …, and (q̇, q̈) with gravity for τ
    QDD = np.zeros_like(QD)
    QDD[-1] = qddv
    gscale = np.zeros(2 * n + 2)
    gscale[-1] = 1.0
    h = _rnea_batch(model, st, QD, QDD, gscale)
    jacobians = _body_jacobians(model, st)
    return DynamicsTerms(_inertia_from(model, st, jacobians), _coriolis_by_polarisation(h, n), _gravity_from(model, jacobians), h[-1])


def _forward(model: Compiled, st: _TreeState, qd: Sequence[float], tau: Sequence[float]) -> np.ndarray:
    n = model.n
    bias = _rnea_batch(model, st, np.array([qd], dtype=float), np.zeros((1, n)), np.ones(1))[0]
    D = _inertia_from(model, st, _body_jacobians(model, st))
    try:
        qdd = np.linalg.solve(D, np.asarray(tau, dtype=float) - bias)
    except np.linalg.LinAlgError:
        raise ValueError("the inertia matrix D(q) is singular here (a joint moves no mass), so q̈ is not determined") from None
    if not np.all(np.isfinite(qdd)):
        raise ValueError("the joint accelerations are not finite (D(q) is singular or nearly so)")
    return qdd


def forward_dynamics(model: Compiled, q: Any, qd: Any, tau: Any) -> np.ndarray:
    """q̈ = D(q)⁻¹ (τ − C(q, q̇) q̇ − φ(q)) (Spong ch. 7), with C q̇ + φ from one Newton–Euler pass.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> model = compile_robot(load_robot("planar-2r"))
    >>> q, qd = [0.1, 0.2], [0.3, -0.4]
    >>> forward_dynamics(model, q, qd, rnea(model, q, qd, [1.0, 2.0])).round(9)
    array([1., 2.])
    """
    _require_dynamics(model)
    n = model.n
    qv = check_vector(q, n, "q")
    qdv = check_vector(qd, n, "qd")
    tauv = check_vector(tau, n, "tau")
    return _forward(model, _tree_state(model, qv), qdv, tauv)


def bias_terms(model: Compiled, q: Any, qd: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(D(q), C(q, q̇) q̇, φ(q)) from one kinematics pass: what forward dynamics and a model-based controller need.

    C q̇ and φ come from one Newton–Euler pass over two rows (q̇ without gravity, rest with gravity).

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> D, h, phi = bias_terms(compile_robot(load_robot("planar-2r")), [0.0, math.pi / 2], [1.0, 0.0])
    >>> h.round(6) + 0.0, phi.round(4)   # C q̇ = (0, −h q̇1²) with h = −0.4; φ = (m1 lc1 + m2 l1) g, 0
    (array([0. , 0.4]), array([14.715,  0.   ]))
    """
    _require_dynamics(model)
    n = model.n
    st = _tree_state(model, check_vector(q, n, "q"))
    QD = np.zeros((2, n))
    QD[0] = check_vector(qd, n, "qd")
    terms = _rnea_batch(model, st, QD, np.zeros((2, n)), np.array([0.0, 1.0]))
    return _inertia_from(model, st, _body_jacobians(model, st)), terms[0], terms[1]


def kinetic_energy(model: Compiled, q: Any, qd: Any) -> float:
    """K = ½ q̇ᵀ D(q) q̇ (Spong ch. 7).

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> round(kinetic_energy(compile_robot(load_robot("planar-2r")), [0.0, 0.0], [0.0, 1.0]), 6)   # ½ d22
    0.105
    """
    _require_dynamics(model)
    w = np.array(check_vector(qd, model.n, "qd"))
    return float(0.5 * w @ inertia_matrix(model, q) @ w)


def potential_energy(model: Compiled, q: Any) -> float:
    """V = −Σ_b m_b gᵀ r_cb, the potential energy in the gravity field g (Spong ch. 7), zero at the base origin.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> round(potential_energy(compile_robot(load_robot("planar-2r")), [math.pi / 2, 0.0]), 6)   # (m1 lc1 + m2 (l1 + lc2)) g
    18.639
    """
    _require_dynamics(model)
    st = _tree_state(model, check_vector(q, model.n, "q"))
    return float(-np.einsum("b,bx,x->", model.body_masses, st.com_in_base, model.gravity))


class SimulationTimeLimit(TimeoutError):
    """The integration ran past its deadline (:func:`integrate_rk4`)."""


def _check_step(dt: float, steps: int) -> None:
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not math.isfinite(dt) or dt <= 0:
        raise ValueError(f"dt must be a positive number of seconds, not {dt!r}")
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0 or steps > 10_000_000:
        raise ValueError(f"steps must be a whole number from 0 to 10,000,000, not {steps!r}")


def integrate_rk4(
    acceleration: Callable[[float, np.ndarray, np.ndarray], Any],
    q0: Sequence[float],
    qd0: Sequence[float],
    dt: float,
    steps: int,
    record_every: int = 1,
    deadline: float | None = None,
) -> Simulation:
    """Classical fixed-step Runge–Kutta 4 of q̈ = acceleration(t, q, q̇) from (q0, q̇0): the one integrator of dhlab.

    The state is recorded at t = 0 and after every ``record_every`` steps
    (``steps`` should be a multiple of it; a remainder is integrated but not
    recorded).  ``deadline`` is a :func:`time.monotonic` instant: past it the
    integration stops with :class:`SimulationTimeLimit` (checked every 32 steps).

    >>> sim = integrate_rk4(lambda t, q, qd: -q, [1.0], [0.0], 0.01, 100, record_every=50)   # q̈ = −q: cos t
    >>> sim.t.tolist(), round(float(sim.q[-1, 0]), 8) == round(math.cos(1.0), 8)
    ([0.0, 0.5, 1.0], True)
    """
    _check_step(dt, steps)
    if isinstance(record_every, bool) or not isinstance(record_every, int) or record_every < 1:
        raise ValueError(f"record_every must be a whole number ≥ 1, not {record_every!r}")
    q = np.array(q0, dtype=float)
    qd = np.array(qd0, dtype=float)
    records = steps // record_every + 1
    ts = np.zeros(records)
    Q = np.zeros((records, q.size))
    QD = np.zeros((records, q.size))
    Q[0], QD[0] = q, qd
    half, sixth = 0.5 * dt, dt / 6
    t = 0.0
    for k in range(1, steps + 1):
        a1 = acceleration(t, q, qd)
        q2, qd2 = q + half * qd, qd + half * a1
        a2 = acceleration(t + half, q2, qd2)
        q3, qd3 = q + half * qd2, qd + half * a2
        a3 = acceleration(t + half, q3, qd3)
        q4, qd4 = q + dt * qd3, qd + dt * a3
        a4 = acceleration(t + dt, q4, qd4)
        q = q + sixth * (qd + 2 * qd2 + 2 * qd3 + qd4)
        qd = qd + sixth * (a1 + 2 * a2 + 2 * a3 + a4)
        t = k * dt
        if k % record_every == 0:
            r = k // record_every
            ts[r], Q[r], QD[r] = t, q, qd
        if deadline is not None and k % 32 == 0 and time.monotonic() > deadline:
            raise SimulationTimeLimit(f"the integration passed its time limit after {k} of {steps} steps")
    return Simulation(ts, Q, QD)


def simulate(
    model: Compiled,
    q0: Any,
    qd0: Any,
    tau: Callable[[float, np.ndarray, np.ndarray], Any] | Sequence[float] | None = None,
    dt: float = 1e-3,
    steps: int = 1000,
) -> Simulation:
    """Integrate D q̈ + C q̇ + φ = τ from (q0, q̇0) with classical fixed-step Runge–Kutta 4 (:func:`integrate_rk4`).

    ``tau`` is None (no torque: the arm swings freely and conserves
    K + V), a constant vector, or a function ``tau(t, q, qd)``.

    >>> from app.model import load_robot
    >>> from app.numeric.compile import compile_robot
    >>> sim = simulate(compile_robot(load_robot("planar-2r")), [0.0, 0.0], [0.0, 0.0], dt=0.01, steps=10)
    >>> sim.t.shape, sim.q.shape, bool(sim.q[-1, 0] < 0)   # the arm starts to fall
    ((11,), (11, 2), True)
    """
    _require_dynamics(model)
    n = model.n
    _check_step(dt, steps)
    q = check_vector(q0, n, "q0")
    qd = check_vector(qd0, n, "qd0")
    if tau is None:
        zero = [0.0] * n

        def torque(t, q, qd):
            return zero
    elif callable(tau):

        def torque(t, q, qd):
            return check_vector(tau(t, q, qd), n, "tau")
    else:
        constant = check_vector(tau, n, "tau")

        def torque(t, q, qd):
            return constant

    def f(t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return _forward(model, _tree_state(model, q.tolist()), qd.tolist(), torque(t, q, qd))

    return integrate_rk4(f, q, qd, dt, steps)
