"""Test-side references for app.numeric, written independently of it.

* :func:`spec_from_numeric` turns an oracle ``NumericDHRobot`` into a dhlab spec;
* :class:`Reference` evaluates a dhlab Robot the textbook way: every DH cell
  lambdified on its own, each row's 4×4 matrix written out (Spong eq. 3.10,
  Craig eq. 3.6), products of matrices, and central finite differences for
  Jacobians, D(q) = Σ m Jvᵀ Jv + Jωᵀ R I Rᵀ Jω and φ = ∂V/∂q.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import sympy

try:  # tests/ as a package or as a plain directory
    from tests import oracles  # noqa: F401
except ModuleNotFoundError:  # pragma: no cover
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    import oracles  # noqa: F401

from app.model import load_robot
from app.model.expressions import symbol

BUILTIN = [
    "planar-2r", "planar-2r-remote", "five-bar-parallelogram", "cartesian-3p",
    "articulated-6r-spherical-wrist", "planar-3r", "puma560", "stanford", "scara",
]


# a robot whose cells are not affine in q, with a coupled body: exercises H = ∂²v/∂q²
NONLINEAR = {
    "name": "nonlinear cells",
    "convention": "standard",
    "joints": [
        {"type": "R", "q": "q1", "a": "l1", "alpha": "pi/2", "d": "0.3", "theta": "q1 + 0.2*sin(q2)"},
        {"type": "P", "q": "q2", "a": "0.1*q1", "alpha": "-pi/3", "d": "q2 + q2**2/4", "theta": "0.4"},
        {"type": "R", "q": "q3", "a": "0.5", "alpha": "0.7*cos(q3)", "d": "0.1", "theta": "q3 - q1 + atan2(q2, 2)"},
    ],
    "parameters": {"l1": 0.6},
    "links": [
        {"mass": "2", "com": ["-0.3", "0.05", "0"], "inertia": [["0.05", "0.001", "0"], ["0.001", "0.04", "0"], ["0", "0", "0.03"]]},
        {"mass": "1.5", "com": ["0", "0.1", "-0.2"], "inertia": [["0.02", "0", "0"], ["0", "0.02", "0.002"], ["0", "0.002", "0.01"]]},
        {"mass": "0.7", "com": ["-0.25", "0", "0.05"], "inertia": [["0.004", "0", "0"], ["0", "0.01", "0"], ["0", "0", "0.01"]]},
    ],
    "bodies": [
        {"name": "counterweight", "frame": 1, "chain": [{"a": "-0.2", "alpha": "0", "d": "0", "theta": "-q2"}],
         "mass": "0.9", "com": ["0", "0", "0"], "inertia": [["0.001", "0", "0"], ["0", "0.001", "0"], ["0", "0", "0.001"]]},
    ],
    "gravity": ["0.5", "-1", "-9.81"],
}


def spec_from_numeric(r) -> dict:
    """A dhlab spec for an oracle ``NumericDHRobot`` (theta = "q_i + offset" for R, d = "q_i + offset" for P)."""
    joints = []
    for i, t in enumerate(r.types, start=1):
        row = {"type": t, "q": f"q{i}", "a": repr(float(r.a[i - 1])), "alpha": repr(float(r.alpha[i - 1]))}
        if t == "R":
            row["d"] = repr(float(r.d[i - 1]))
            row["theta"] = f"q{i} + {float(r.theta[i - 1])!r}"
        else:
            row["d"] = f"q{i} + {float(r.d[i - 1])!r}"
            row["theta"] = repr(float(r.theta[i - 1]))
        row["limits"] = [-math.pi, math.pi]
        joints.append(row)
    links = [
        {
            "mass": repr(float(r.mass[i])),
            "com": [repr(float(x)) for x in r.com[i]],
            "inertia": [[repr(float(x)) for x in row] for row in r.inertia[i]],
        }
        for i in range(r.n)
    ]
    return {
        "name": "random", "convention": r.convention, "joints": joints, "links": links,
        "gravity": [repr(float(g)) for g in r.gravity], "parameters": {},
    }


def robot_from_numeric(r):
    return load_robot(spec_from_numeric(r))


def dh_standard(a, alpha, d, theta) -> np.ndarray:
    """Spong eq. (3.10) (tests/oracles.py)."""
    return oracles.dh_matrix("standard", a, alpha, d, theta)


def dh_modified(a, alpha, d, theta) -> np.ndarray:
    """Craig eq. (3.6) (tests/oracles.py; a = a_{i-1}, alpha = α_{i-1})."""
    return oracles.dh_matrix("modified", a, alpha, d, theta)


def vee(S: np.ndarray) -> np.ndarray:
    return np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]]) / 2.0


class Reference:
    """A dhlab Robot evaluated the textbook way (module docstring)."""

    def __init__(self, robot, parameters: dict | None = None):
        values = dict(robot.parameters)
        values.update(parameters or {})
        subs = {symbol(k): v for k, v in values.items()}
        q = robot.joint_variables
        self.n = robot.dof
        self.dh = dh_standard if robot.convention == "standard" else dh_modified

        def fn(expr):
            return sympy.lambdify(q, sympy.sympify(expr).xreplace(subs), modules="math")

        def row_fns(row):
            return tuple(fn(c) for c in (row.a, row.alpha, row.d, row.theta))

        self.rows = [row_fns(j.row) for j in robot.joints]
        self.bodies = [(b.frame, [row_fns(r) for r in b.chain]) for b in robot.bodies]
        self.gravity = np.array([float(sympy.sympify(g).xreplace(subs)) for g in robot.gravity])
        self.inertials = []
        if robot.links is not None:
            items = list(robot.links) + [b.inertial for b in robot.bodies]
            for item in items:
                m = float(item.mass.xreplace(subs))
                c = np.array([float(x.xreplace(subs)) for x in item.com])
                I = np.array(item.inertia.xreplace(subs).tolist(), dtype=float)
                self.inertials.append((m, c, I))

    def _matrix(self, fns, q) -> np.ndarray:
        a, alpha, d, theta = (f(*q) for f in fns)
        return self.dh(float(a), float(alpha), float(d), float(theta))

    def frames(self, q) -> list[np.ndarray]:
        T = np.eye(4)
        out = []
        for fns in self.rows:
            T = T @ self._matrix(fns, q)
            out.append(T)
        return out

    def body_poses(self, q) -> list[np.ndarray]:
        frames = self.frames(q)
        poses = list(frames)
        for frame, chain in self.bodies:
            T = np.eye(4) if frame == 0 else frames[frame - 1]
            for fns in chain:
                T = T @ self._matrix(fns, q)
            poses.append(T)
        return poses

    def tool_jacobian(self, q, h=1e-6) -> np.ndarray:
        q = np.asarray(q, float)
        T = self.frames(q)[-1]
        J = np.zeros((6, self.n))
        for j in range(self.n):
            e = np.zeros(self.n)
            e[j] = h
            Tp, Tm = self.frames(q + e)[-1], self.frames(q - e)[-1]
            J[:3, j] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
            J[3:, j] = vee((Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ T[:3, :3].T)
        return J

    def com_jacobians(self, q, h=1e-6):
        q = np.asarray(q, float)
        poses = self.body_poses(q)
        plus, minus = [], []
        for j in range(self.n):
            e = np.zeros(self.n)
            e[j] = h
            plus.append(self.body_poses(q + e))
            minus.append(self.body_poses(q - e))
        out = []
        for b, (m, c, I) in enumerate(self.inertials):
            R = poses[b][:3, :3]
            Jv = np.zeros((3, self.n))
            Jw = np.zeros((3, self.n))
            for j in range(self.n):
                Tp, Tm = plus[j][b], minus[j][b]
                cp = Tp[:3, :3] @ c + Tp[:3, 3]
                cm = Tm[:3, :3] @ c + Tm[:3, 3]
                Jv[:, j] = (cp - cm) / (2 * h)
                Jw[:, j] = vee((Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ R.T)
            out.append((m, I, R, Jv, Jw))
        return out

    def inertia(self, q) -> np.ndarray:
        D = np.zeros((self.n, self.n))
        for m, I, R, Jv, Jw in self.com_jacobians(q):
            D += m * Jv.T @ Jv + Jw.T @ R @ I @ R.T @ Jw
        return D

    def potential(self, q) -> float:
        poses = self.body_poses(np.asarray(q, float))
        return float(-sum(m * self.gravity @ (poses[b][:3, :3] @ c + poses[b][:3, 3]) for b, (m, c, _) in enumerate(self.inertials)))

    def gravity_vector(self, q, h=1e-6) -> np.ndarray:
        q = np.asarray(q, float)
        out = np.zeros(self.n)
        for j in range(self.n):
            e = np.zeros(self.n)
            e[j] = h
            out[j] = (self.potential(q + e) - self.potential(q - e)) / (2 * h)
        return out


def close(a, b, tol, scale=None):
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    assert a.shape == b.shape, (a.shape, b.shape)
    s = max(1.0, float(np.abs(b).max()) if b.size else 1.0) if scale is None else scale
    err = float(np.abs(a - b).max()) if a.size else 0.0
    assert err <= tol * s, f"max error {err:.3e} > {tol:.1e} × {s:.3g}"


def random_q(numeric, rng) -> np.ndarray:
    return np.array([rng.uniform(lo, hi) for lo, hi in numeric.limits])


def assert_same_answer(a: dict, b: dict, tol: float = 1e-10) -> None:
    """Two evaluate answers (docs/contract.md) are the same to a page: the same keys, shapes, types and discrete
    values, numbers equal to ``tol`` of each block's scale (the compiled kernels and the direct algorithms agree to
    round-off, never bit for bit)."""
    assert list(a) == list(b)
    for key in a:
        x, y = a[key], b[key]
        if key in ("rank", "near_singular", "warnings"):
            assert x == y, (key, x, y)
        elif key == "christoffel":
            assert [(c["i"], c["j"], c["k"]) for c in x] == [(c["i"], c["j"], c["k"]) for c in y]
            close([c["value"] for c in x], [c["value"] for c in y], tol)
        else:
            assert type(x) is type(y) and np.shape(x) == np.shape(y), key
            close(x, y, tol)
