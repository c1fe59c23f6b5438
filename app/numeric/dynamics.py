"""Rigid-body dynamics of a DH robot with extra bodies and coupled drives, numerically.

The robot is a tree of elementary motions (:mod:`app.numeric.compile`): the
serial chain, with the extra bodies of closed chains and drive trains
branching off DH frame k.  Every variable motion m has a value v_m(q), with
G_mj = ∂v_m/∂q_j and H_mjk = ∂²v_m/∂q_j∂q_k, so its rates are

    v̇_m = Σ_j G_mj q̇_j,   v̈_m = Σ_j G_mj q̈_j + Σ_jk H_mjk q̇_j q̇_k,

and a generalised force f_m on motion m acts on joint j as τ_j = Σ_m G_mj f_m
(virtual work).  Two independent computations follow:

* Lagrange (Spong §7.2–7.4): with the Jacobian J_vb, J_ωb of each body's
  centre of mass by the same chain rule as :meth:`~app.numeric.kinematics.KinematicsMixin.jacobian`,
  D(q) = Σ_b m_b J_vbᵀ J_vb + J_ωbᵀ R_b I_b R_bᵀ J_ωb and
  φ(q) = ∂V/∂q = −Σ_b m_b J_vbᵀ g;
* recursive Newton–Euler in spatial vectors in base coordinates
  (Featherstone, *Rigid Body Dynamics Algorithms*, 2008, §5.3 and §2.10):
  the twist of motion m is ξ_m = (u, p × u) for a rotation about the axis u
  through p and (0, u) for a translation; node velocities are sums over
  ancestors V_m = Σ_{a ≼ m} ξ_a v̇_a, accelerations
  A_b = −(0, g) + Σ_{a ≼ b} (ξ_a v̈_a + V_a × ξ_a v̇_a) (gravity as a base
  acceleration); each body's wrench about the base origin is
  F_b = (n_c + c × f, f) with f = m a_c, n_c = I ω̇ + ω × I ω; the wrench
  carried by motion m is the sum over the bodies it moves, f_m = ξ_mᵀ F.
  Because the tree is summed with ancestry matrices this runs vectorised over
  many (q̇, q̈) pairs at the same q, which :meth:`DynamicsMixin.coriolis_matrix`
  uses.

The Christoffel Coriolis matrix C (Spong eq. 7.48–7.52: C_kj = Σ_i c_ijk q̇_i,
c_ijk = ½(∂d_kj/∂q_i + ∂d_ki/∂q_j − ∂d_ij/∂q_k)) comes from the velocity
product term h(w) = rnea(q, w, 0) without gravity, which is the quadratic
form Σ_ij c_ijk w_i w_j; by polarisation
C[:, j] = ½ (h(q̇ + e_j) − h(q̇) − h(e_j)), exactly.
"""

from __future__ import annotations

import math
from typing import Any, Callable, NamedTuple, Sequence

import numpy as np

from app.numeric.kinematics import run_program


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


class _State(NamedTuple):
    xi: np.ndarray  # (M, 6) twists of the variable motions, (ω, v_O)
    Jv: np.ndarray  # (B, 3, n) com Jacobians
    Jw: np.ndarray  # (B, 3, n)
    com: np.ndarray  # (B, 3) centres of mass in the base frame
    inertia: np.ndarray  # (B, 3, 3) inertia tensors about the com, base axes
    G: np.ndarray  # (M, n)
    H: np.ndarray | None  # (M, n, n)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


class DynamicsMixin:
    """Dynamics of a :class:`~app.numeric.model.NumericRobot` (see :mod:`app.numeric.dynamics`)."""

    _c: Any
    _S: np.ndarray  # (B, M) 1 where motion m moves body b
    _anc: np.ndarray  # (M, M) 1 where motion m is motion a or one of its ancestors
    _mass: np.ndarray  # (B,)
    _com_local: np.ndarray  # (B, 3)
    _inertia_local: np.ndarray  # (B, 3, 3)
    _body_rows: list[int]  # per body, its row in the stacked frame records

    def _setup_dynamics(self) -> None:
        c = self._c
        M = len(c.variable_exprs)
        B = len(c.inertials)
        self._S = np.zeros((B, M))
        for b, item in enumerate(c.inertials):
            self._S[b, list(item.ancestors)] = 1.0
        self._anc = np.zeros((M, M))
        for m, ancestors in enumerate(c.motion_ancestors):
            self._anc[m, list(ancestors)] = 1.0
        self._mass = np.array([item.mass for item in c.inertials], dtype=float)
        self._com_local = np.array([item.com for item in c.inertials], dtype=float).reshape(B, 3)
        self._inertia_local = np.array([item.inertia for item in c.inertials], dtype=float).reshape(B, 3, 3)
        self._body_rows = [(k - 1) if kind == "frame" else (c.n + k) for kind, k in (item.frame_record for item in c.inertials)]

    def _require_dynamics(self) -> None:
        if not self._c.has_dynamics:
            raise ValueError("this robot has no links (masses, centres of mass, inertia tensors), so it has no dynamics")

    def _state(self, q: list[float]) -> _State:
        c = self._c
        vals = self._values(q)
        frames, axes, bodies = run_program(c.program, vals)
        M = len(axes)
        n = c.n
        G = self._derivatives(q)
        H = self._second_derivatives(q)
        rot = c.variable_rotation
        if M:
            A = np.array(axes, dtype=float)
            U, P = A[:, :3], A[:, 3:]
            xi = np.zeros((M, 6))
            xi[rot, :3] = U[rot]
            xi[rot, 3:] = _cross(P[rot], U[rot])
            xi[~rot, 3:] = U[~rot]
        else:
            U = P = np.zeros((0, 3))
            xi = np.zeros((0, 6))
        records = np.array(frames + bodies, dtype=float).reshape(-1, 3, 4)[self._body_rows]
        R, o = records[:, :, :3], records[:, :, 3]
        com = o + np.einsum("bxy,by->bx", R, self._com_local)
        inertia = R @ self._inertia_local @ np.swapaxes(R, 1, 2)
        # com Jacobians by the chain rule over the motions that move each body
        lin = np.where(rot[None, :, None], _cross(U[None, :, :], com[:, None, :] - P[None, :, :]), U[None, :, :])
        lin = lin * self._S[:, :, None]
        ang = (U * rot[:, None])[None, :, :] * self._S[:, :, None]
        Jv = np.einsum("bmx,mj->bxj", lin, G) if M else np.zeros((len(self._mass), 3, n))
        Jw = np.einsum("bmx,mj->bxj", ang, G) if M else np.zeros((len(self._mass), 3, n))
        return _State(xi, Jv, Jw, com, inertia, G, H)

    # -- Lagrange -----------------------------------------------------------------------------------
    def _inertia_from(self, st: _State) -> np.ndarray:
        D = np.einsum("b,bxi,bxj->ij", self._mass, st.Jv, st.Jv) + np.einsum("bxi,bxy,byj->ij", st.Jw, st.inertia, st.Jw)
        return (D + D.T) / 2

    def _gravity_from(self, st: _State) -> np.ndarray:
        return -np.einsum("b,bxj,x->j", self._mass, st.Jv, self._c.gravity)

    def inertia_matrix(self, q: Any) -> np.ndarray:
        """D(q) = Σ_b m_b J_vbᵀ J_vb + J_ωbᵀ R_b I_b R_bᵀ J_ωb over links and extra bodies (Spong eq. 7.42).

        >>> from app.model import load_robot
        >>> from app.numeric import NumericRobot
        >>> robot = NumericRobot.from_robot(load_robot("planar-2r"))
        >>> robot.inertia_matrix([0.0, 0.0]).round(6)   # d11 = m1 lc1² + m2 (l1² + lc2² + 2 l1 lc2) + I1 + I2, …
        array([[2.36, 0.61],
               [0.61, 0.21]])
        """
        self._require_dynamics()
        return self._inertia_from(self._state(self._q(q)))

    def gravity_vector(self, q: Any) -> np.ndarray:
        """φ(q) = ∂V/∂q = −Σ_b m_b J_vbᵀ g, V = −Σ_b m_b gᵀ r_cb (Spong eq. 7.55, g the gravity vector).

        >>> from app.model import load_robot
        >>> from app.numeric import NumericRobot
        >>> NumericRobot.from_robot(load_robot("planar-2r")).gravity_vector([0.0, 0.0]).round(4)   # (m1 lc1 + m2 l1 + m2 lc2) g, m2 lc2 g
        array([18.639,  3.924])
        """
        self._require_dynamics()
        return self._gravity_from(self._state(self._q(q)))

    # -- Newton–Euler -------------------------------------------------------------------------------
    def _rnea_batch(self, st: _State, QD: np.ndarray, QDD: np.ndarray, gscale: np.ndarray) -> np.ndarray:
        """τ for K rows of (q̇, q̈, gravity factor) at one q: (K, n)."""
        xi, G = st.xi, st.G
        vd = QD @ G.T  # (K, M)
        vdd = QDD @ G.T
        if st.H is not None:
            vdd = vdd + np.einsum("mjk,Kj,Kk->Km", st.H, QD, QD)
        xv = xi[None, :, :] * vd[:, :, None]  # (K, M, 6)
        V = np.einsum("am,Kmx->Kax", self._anc, xv)  # node velocities
        w, v = V[..., :3], V[..., 3:]
        tw, tv = xv[..., :3], xv[..., 3:]
        kappa = np.concatenate((_cross(w, tw), _cross(w, tv) + _cross(v, tw)), axis=-1)  # V_m × ξ_m v̇_m
        zeta = xi[None, :, :] * vdd[:, :, None] + kappa
        Vb = np.einsum("bm,Kmx->Kbx", self._S, xv)
        Ab = np.einsum("bm,Kmx->Kbx", self._S, zeta)
        w, vO = Vb[..., :3], Vb[..., 3:]
        wd = Ab[..., :3]
        aO = Ab[..., 3:] - gscale[:, None, None] * self._c.gravity[None, None, :]
        c = st.com[None, :, :]
        vc = vO + _cross(w, c)
        ac = aO + _cross(wd, c) + _cross(w, vc)
        f = self._mass[None, :, None] * ac
        Iw = np.einsum("bxy,Kby->Kbx", st.inertia, w)
        nc = np.einsum("bxy,Kby->Kbx", st.inertia, wd) + _cross(w, Iw)
        nO = nc + _cross(np.broadcast_to(c, f.shape), f)
        F = np.concatenate((nO, f), axis=-1)  # (K, B, 6) wrenches about the base origin
        Fm = np.einsum("bm,Kbx->Kmx", self._S, F)
        fm = np.einsum("Kmx,mx->Km", Fm, xi)
        return fm @ G

    def rnea(self, q: Any, qd: Any, qdd: Any, gravity: bool = True) -> np.ndarray:
        """τ = D(q) q̈ + C(q, q̇) q̇ + φ(q) by recursive Newton–Euler over the tree of motions (Featherstone §5.3).

        ``gravity=False`` leaves out φ.

        >>> from app.model import load_robot
        >>> from app.numeric import NumericRobot
        >>> robot = NumericRobot.from_robot(load_robot("planar-2r"))
        >>> robot.rnea([0.0, 0.0], [0.0, 0.0], [1.0, 0.0]).round(4)   # first column of D plus φ
        array([20.999,  4.534])
        """
        self._require_dynamics()
        qv = self._q(q)
        QD = np.array([self._q(qd, "qd")])
        QDD = np.array([self._q(qdd, "qdd")])
        return self._rnea_batch(self._state(qv), QD, QDD, np.array([1.0 if gravity else 0.0]))[0]

    def _coriolis_from(self, st: _State, qd: list[float]) -> np.ndarray:
        n = self._c.n
        eye = np.eye(n)
        w = np.array(qd)
        QD = np.vstack((w[None, :] + eye, eye, w[None, :]))
        h = self._rnea_batch(st, QD, np.zeros_like(QD), np.zeros(2 * n + 1))
        return 0.5 * (h[:n] - h[n:2 * n] - h[2 * n][None, :]).T

    def coriolis_matrix(self, q: Any, qd: Any) -> np.ndarray:
        """C(q, q̇) with C_kj = Σ_i c_ijk q̇_i, the Christoffel form (Spong eq. 7.52), for which Ḋ − 2C is skew.

        Computed by polarisation of the Newton–Euler velocity term (module docstring).

        >>> from app.model import load_robot
        >>> from app.numeric import NumericRobot
        >>> robot = NumericRobot.from_robot(load_robot("planar-2r"))
        >>> robot.coriolis_matrix([0.0, math.pi / 2], [1.0, 0.0]).round(6) + 0.0   # h = −m2 l1 lc2 s2 = −0.4: [[h q̇2, h(q̇1 + q̇2)], [−h q̇1, 0]]
        array([[ 0. , -0.4],
               [ 0.4,  0. ]])
        """
        self._require_dynamics()
        return self._coriolis_from(self._state(self._q(q)), self._q(qd, "qd"))

    def dynamics(self, q: Any, qd: Any = None, qdd: Any = None) -> DynamicsTerms:
        """D, C, φ and τ = D q̈ + C q̇ + φ (from Newton–Euler) at one state, sharing the kinematics.

        >>> from app.model import load_robot
        >>> from app.numeric import NumericRobot
        >>> terms = NumericRobot.from_robot(load_robot("planar-2r")).dynamics([0.1, 0.2], [0.3, 0.4], [0.5, 0.6])
        >>> [a.shape for a in terms]
        [(2, 2), (2, 2), (2,), (2,)]
        """
        self._require_dynamics()
        n = self._c.n
        qv = self._q(q)
        qdv = self._q(qd, "qd") if qd is not None else [0.0] * n
        qddv = self._q(qdd, "qdd") if qdd is not None else [0.0] * n
        st = self._state(qv)
        eye = np.eye(n)
        w = np.array(qdv)
        QD = np.vstack((w[None, :] + eye, eye, w[None, :], w[None, :]))
        QDD = np.zeros_like(QD)
        QDD[-1] = qddv
        gscale = np.zeros(2 * n + 2)
        gscale[-1] = 1.0
        h = self._rnea_batch(st, QD, QDD, gscale)
        C = 0.5 * (h[:n] - h[n:2 * n] - h[2 * n][None, :]).T
        return DynamicsTerms(self._inertia_from(st), C, self._gravity_from(st), h[-1])

    def forward_dynamics(self, q: Any, qd: Any, tau: Any) -> np.ndarray:
        """q̈ = D(q)⁻¹ (τ − C(q, q̇) q̇ − φ(q)) (Spong eq. 7.61), with C q̇ + φ from one Newton–Euler pass.

        >>> from app.model import load_robot
        >>> from app.numeric import NumericRobot
        >>> robot = NumericRobot.from_robot(load_robot("planar-2r"))
        >>> q, qd = [0.1, 0.2], [0.3, -0.4]
        >>> tau = robot.rnea(q, qd, [1.0, 2.0])
        >>> robot.forward_dynamics(q, qd, tau).round(9)
        array([1., 2.])
        """
        self._require_dynamics()
        qv = self._q(q)
        qdv = self._q(qd, "qd")
        tauv = self._q(tau, "tau")
        return self._forward(self._state(qv), qdv, tauv)

    def _forward(self, st: _State, qd: Sequence[float], tau: Sequence[float]) -> np.ndarray:
        n = self._c.n
        bias = self._rnea_batch(st, np.array([qd], dtype=float), np.zeros((1, n)), np.ones(1))[0]
        D = self._inertia_from(st)
        try:
            qdd = np.linalg.solve(D, np.asarray(tau, dtype=float) - bias)
        except np.linalg.LinAlgError:
            raise ValueError("the inertia matrix D(q) is singular here (a joint moves no mass), so q̈ is not determined") from None
        if not np.all(np.isfinite(qdd)):
            raise ValueError("the joint accelerations are not finite (D(q) is singular or nearly so)")
        return qdd

    def kinetic_energy(self, q: Any, qd: Any) -> float:
        """K = ½ q̇ᵀ D(q) q̇ (Spong eq. 7.42).

        >>> from app.model import load_robot
        >>> from app.numeric import NumericRobot
        >>> round(NumericRobot.from_robot(load_robot("planar-2r")).kinetic_energy([0.0, 0.0], [0.0, 1.0]), 6)   # ½ d22
        0.105
        """
        self._require_dynamics()
        w = np.array(self._q(qd, "qd"))
        return float(0.5 * w @ self.inertia_matrix(q) @ w)

    def potential_energy(self, q: Any) -> float:
        """V = −Σ_b m_b gᵀ r_cb, the potential energy in the gravity field g (Spong eq. 7.55), zero at the base origin.

        >>> from app.model import load_robot
        >>> from app.numeric import NumericRobot
        >>> round(NumericRobot.from_robot(load_robot("planar-2r")).potential_energy([math.pi / 2, 0.0]), 6)   # (m1 lc1 + m2 (l1 + lc2)) g
        18.639
        """
        self._require_dynamics()
        st = self._state(self._q(q))
        return float(-np.einsum("b,bx,x->", self._mass, st.com, self._c.gravity))

    def simulate(
        self,
        q0: Any,
        qd0: Any,
        tau: Callable[[float, np.ndarray, np.ndarray], Any] | Sequence[float] | None = None,
        dt: float = 1e-3,
        steps: int = 1000,
    ) -> Simulation:
        """Integrate D q̈ + C q̇ + φ = τ from (q0, q̇0) with classical fixed-step Runge–Kutta 4.

        ``tau`` is None (no torque: the arm swings freely and conserves
        K + V), a constant vector, or a function ``tau(t, q, qd)``.

        >>> from app.model import load_robot
        >>> from app.numeric import NumericRobot
        >>> robot = NumericRobot.from_robot(load_robot("planar-2r"))
        >>> sim = robot.simulate([0.0, 0.0], [0.0, 0.0], dt=0.01, steps=10)
        >>> sim.t.shape, sim.q.shape, bool(sim.q[-1, 0] < 0)   # the arm starts to fall
        ((11,), (11, 2), True)
        """
        self._require_dynamics()
        n = self._c.n
        if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not math.isfinite(dt) or dt <= 0:
            raise ValueError(f"dt must be a positive number of seconds, not {dt!r}")
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0 or steps > 10_000_000:
            raise ValueError(f"steps must be a whole number from 0 to 10,000,000, not {steps!r}")
        q = np.array(self._q(q0, "q0"))
        qd = np.array(self._q(qd0, "qd0"))
        if tau is None:
            zero = [0.0] * n

            def torque(t, q, qd):
                return zero
        elif callable(tau):
            def torque(t, q, qd):
                return self._q(tau(t, q, qd), "tau")
        else:
            constant = self._q(tau, "tau")

            def torque(t, q, qd):
                return constant

        def f(t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
            ql = q.tolist()
            return self._forward(self._state(ql), qd.tolist(), torque(t, q, qd))

        ts = np.zeros(steps + 1)
        Q = np.zeros((steps + 1, n))
        QD = np.zeros((steps + 1, n))
        Q[0], QD[0] = q, qd
        t = 0.0
        for k in range(1, steps + 1):
            a1 = f(t, q, qd)
            q2, qd2 = q + 0.5 * dt * qd, qd + 0.5 * dt * a1
            a2 = f(t + 0.5 * dt, q2, qd2)
            q3, qd3 = q + 0.5 * dt * qd2, qd + 0.5 * dt * a2
            a3 = f(t + 0.5 * dt, q3, qd3)
            q4, qd4 = q + dt * qd3, qd + dt * a3
            a4 = f(t + dt, q4, qd4)
            q = q + dt / 6 * (qd + 2 * qd2 + 2 * qd3 + qd4)
            qd = qd + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
            t = k * dt
            ts[k], Q[k], QD[k] = t, q, qd
        return Simulation(ts, Q, QD)
