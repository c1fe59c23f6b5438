"""Test-side helpers for the symbolic core, written independently of ``app.symbolic``.

* :func:`spec_from_numeric` turns an oracle ``NumericDHRobot`` into a dhlab spec
  (the one converter of this directory);
* :func:`snap_angles` rounds a random robot's twists and offsets to multiples
  of π/2 (written ``pi/2`` in the spec), the case the symbolic core is fast at;
* :func:`std_to_modified_spec` rewrites a standard-DH spec in modified DH;
* :class:`SpecReference` evaluates *any* spec numerically the textbook way
  (cells evaluated one by one with sympy's own ``sympify``/``lambdify``, the
  DH matrices written out, products, central differences), extra bodies and
  coupled drives included: an oracle for what the oracles in tests/oracles.py
  cannot model;
* :func:`shorthand` turns the textbook's ``c1 s23 c234`` into sympy;
* :func:`canonical` is an independent proof of equality of trig polynomials
  (Gröbner-basis remainder modulo s² + c² − 1), used as ``canonical(a - b) == 0``.
"""

from __future__ import annotations

import math
import re
import sys
from functools import cache
from pathlib import Path

import numpy as np
import sympy
from hypothesis import HealthCheck, settings

try:  # tests/ as a package or as a plain directory on sys.path
    from tests import oracles as o
except ModuleNotFoundError:  # pragma: no cover
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    import oracles as o  # type: ignore[no-redef]

# Hypothesis: few examples (each one may evaluate a cached symbolic derivation), no deadline,
# reproducible, and no example database written into the repository.
SETTINGS = settings(
    max_examples=5,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture, HealthCheck.differing_executors],
)

BUILTIN = [
    "planar-2r", "planar-2r-remote", "five-bar-parallelogram", "cartesian-3p",
    "articulated-6r-spherical-wrist", "planar-3r", "puma560", "stanford", "scara",
]

_HALF_PI_TEXT = {0: "0", 1: "pi/2", -1: "-pi/2", 2: "pi", -2: "-pi", 3: "3*pi/2", -3: "-3*pi/2", 4: "2*pi", -4: "-2*pi"}


def real(name: str) -> sympy.Symbol:
    return sympy.Symbol(name, real=True)


# ---------------------------------------------------------------------------
# NumericDHRobot -> spec
# ---------------------------------------------------------------------------


def angle_text(x: float, exact: bool = True) -> str:
    """``pi/2`` etc. for a float that *is* k·π/2 (k·math.pi/2 exactly), else ``repr(float)``."""
    x = float(x)
    if exact:
        k = round(x / (math.pi / 2))
        if k in _HALF_PI_TEXT and x == k * math.pi / 2:
            return _HALF_PI_TEXT[k]
    return repr(x)


def snap_angles(r: o.NumericDHRobot) -> o.NumericDHRobot:
    """The same robot with every α and θ offset rounded to the nearest multiple of π/2."""
    snap = lambda x: round(float(x) / (math.pi / 2)) * (math.pi / 2)  # noqa: E731
    return o.NumericDHRobot(
        r.convention, list(r.types), list(r.a), [snap(x) for x in r.alpha], list(r.d), [snap(x) for x in r.theta],
        list(r.mass), [list(c) for c in r.com], [[list(row) for row in I] for I in r.inertia], list(r.gravity),
    )


def spec_from_numeric(r: o.NumericDHRobot, *, angles: str = "exact", links: bool = True, name: str = "random") -> dict:
    """A dhlab spec for ``r``: θ = "q{i} + offset" (R), d = "q{i} + offset" (P), numbers as repr(float).

    ``angles``: ``"exact"`` writes multiples of π/2 as ``pi/2`` and other angles as floats;
    ``"float"`` writes every angle as a float; ``"symbols"`` writes every angle that is not a
    multiple of π/2 as a symbol (``al3``, ``th2``) whose value goes into ``parameters``.
    """
    if angles not in ("exact", "float", "symbols"):
        raise ValueError(angles)
    parameters: dict[str, float] = {}

    def ang(x: float, sym: str) -> str:
        text = angle_text(x, exact=angles != "float")
        if angles == "symbols" and not re.fullmatch(r"-?(\d\*)?(pi|0)(/2)?", text):
            parameters[sym] = float(x)
            return sym
        return text

    joints = []
    for i, t in enumerate(r.types, start=1):
        k = i - 1
        row = {"type": t, "q": f"q{i}", "a": repr(float(r.a[k])), "alpha": ang(r.alpha[k], f"al{i}")}
        if t == "R":
            row["d"] = repr(float(r.d[k]))
            row["theta"] = f"q{i} + {ang(r.theta[k], f'th{i}')}"
        else:
            row["d"] = f"q{i} + {float(r.d[k])!r}"
            row["theta"] = ang(r.theta[k], f"th{i}")
        row["limits"] = [-math.pi, math.pi]
        joints.append(row)
    spec = {"name": name, "convention": r.convention, "joints": joints, "parameters": parameters,
            "gravity": [repr(float(g)) for g in r.gravity]}
    if links:
        spec["links"] = [
            {
                "mass": repr(float(r.mass[i])),
                "com": [repr(float(x)) for x in r.com[i]],
                "inertia": [[repr(float(x)) for x in row] for row in r.inertia[i]],
            }
            for i in range(r.n)
        ]
    return spec


def std_to_modified_spec(spec: dict) -> tuple[dict, list[str]]:
    """Rewrite a standard-DH spec in modified DH (kinematics only).

    Standard row i gives (a_i, α_i, d_i, θ_i); the modified table puts a_{i-1}, α_{i-1} in row i
    (a_0 = α_0 = 0) and keeps d_i, θ_i. Trans_x and Rot_x commute, so
    A_1^std ⋯ A_n^std = A_1^mod ⋯ A_n^mod · Trans_x(a_n) Rot_x(α_n): returns the modified spec and
    the cells (a_n, α_n) of that fixed tool transform.
    """
    assert spec.get("convention", "standard") == "standard"
    rows = spec["joints"]
    new = []
    for i, row in enumerate(rows):
        prev = rows[i - 1] if i else {"a": "0", "alpha": "0"}
        new.append({**row, "a": prev.get("a", "0"), "alpha": prev.get("alpha", "0")})
    out = {k: v for k, v in spec.items() if k not in ("links", "bodies")}
    out.update(convention="modified", joints=new)
    return out, [rows[-1].get("a", "0"), rows[-1].get("alpha", "0")]


# ---------------------------------------------------------------------------
# Evaluating the core's sympy results numerically
# ---------------------------------------------------------------------------


def parameter_values(robot, rng: np.random.Generator | None = None) -> dict[sympy.Symbol, float]:
    """Numeric values of every non-joint symbol of ``robot`` (its parameters, else random in [0.5, 1.5])."""
    rng = rng or np.random.default_rng(0)
    return {s: float(robot.parameters.get(s.name, rng.uniform(0.5, 1.5))) for s in robot.parameter_symbols()}


def numeric(exprs, args, values: dict | None = None):
    """A numpy function of ``args`` returning the float array of ``exprs`` (any shape), parameters fixed."""
    if isinstance(exprs, sympy.MatrixBase):
        shape = exprs.shape
        flat = list(exprs)
    else:
        arr = np.array(exprs, dtype=object)
        shape = arr.shape
        flat = list(arr.ravel())
    flat = [sympy.sympify(e).xreplace(values or {}) for e in flat]
    leftover = set().union(*(e.free_symbols for e in flat)) - set(args)
    assert not leftover, f"unexpected symbols {leftover}"
    f = sympy.lambdify(list(args), flat, modules="numpy", cse=True)

    def call(*values_):
        return np.array(f(*values_), dtype=float).reshape(shape)

    return call


def random_q(rng: np.random.Generator, robot) -> np.ndarray:
    return np.array([rng.uniform(-math.pi, math.pi) if j.type == "R" else rng.uniform(-1.0, 1.0) for j in robot.joints])


# ---------------------------------------------------------------------------
# A numeric reference for any spec (coupled drives, extra bodies)
# ---------------------------------------------------------------------------


def _vee(S: np.ndarray) -> np.ndarray:
    return np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]]) / 2.0


class SpecReference:
    """Numeric kinematics and dynamics of a spec dict, by the textbook formulas and finite differences.

    Cells are parsed by ``sympy.sympify`` (these are trusted test strings), never by app code.
    """

    H = 1e-6

    def __init__(self, spec: dict, parameters: dict[str, float] | None = None):
        self.convention = spec.get("convention", "standard")
        joints = spec["joints"]
        self.n = len(joints)
        self.qnames = [j.get("q", f"q{i + 1}") for i, j in enumerate(joints)]
        self.qsyms = [real(n) for n in self.qnames]
        params = dict(spec.get("parameters", {}))
        params.update(parameters or {})
        if "g" not in params:
            params["g"] = 9.81
        self.params = params

        def cell(text) -> callable:
            expr = sympy.sympify(str(text), locals={**{n: real(n) for n in self.qnames}, **{k: real(k) for k in params}})
            expr = expr.subs({real(k): v for k, v in params.items()})
            extra = expr.free_symbols - set(self.qsyms)
            assert not extra, f"no value for {extra} in {text!r}"
            return sympy.lambdify([self.qsyms], expr, modules="math")

        def row(raw: dict, joint_type: str | None = None, index: int | None = None) -> tuple:
            defaults = {"a": "0", "alpha": "0", "d": "0", "theta": "0"}
            if joint_type is not None:
                defaults["theta" if joint_type == "R" else "d"] = self.qnames[index]
            return tuple(cell(raw.get(k, defaults[k])) for k in ("a", "alpha", "d", "theta"))

        self.rows = [row(j, j.get("type", "R"), i) for i, j in enumerate(joints)]
        self.masses = []  # (frame k, chain rows, mass, com, inertia)
        for k, link in enumerate(spec.get("links") or [], start=1):
            self.masses.append((k, [], *self._inertial(link, cell)))
        for body in spec.get("bodies") or []:
            self.masses.append((body.get("frame", 0), [row(r) for r in body.get("chain", [])], *self._inertial(body, cell)))
        self.gravity = np.array([cell(g)([0.0] * self.n) for g in spec.get("gravity", ["0", "0", "-g"])], float)

    @staticmethod
    def _inertial(raw: dict, cell) -> tuple:
        mass = cell(raw["mass"])
        com = [cell(c) for c in raw.get("com", ["0", "0", "0"])]
        inertia = [[cell(x) for x in r] for r in raw.get("inertia", [["0"] * 3] * 3)]
        return mass, com, inertia

    def _row_matrix(self, row, q) -> np.ndarray:
        return o.dh_matrix(self.convention, *(f(list(q)) for f in row))

    def frames(self, q) -> list[np.ndarray]:
        """[T0^1, ..., T0^n]."""
        T = np.eye(4)
        out = []
        for row in self.rows:
            T = T @ self._row_matrix(row, q)
            out.append(T)
        return out

    def fk(self, q) -> np.ndarray:
        return self.frames(q)[-1]

    def _pose_jacobian(self, pose, q) -> np.ndarray:
        """6×n [v; ω] of the origin of the frame pose(q), central differences."""
        q = np.asarray(q, float)
        R = pose(q)[:3, :3]
        J = np.zeros((6, self.n))
        for j in range(self.n):
            e = np.zeros(self.n)
            e[j] = self.H
            Tp, Tm = pose(q + e), pose(q - e)
            J[:3, j] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * self.H)
            J[3:, j] = _vee((Tp[:3, :3] - Tm[:3, :3]) / (2 * self.H) @ R.T)
        return J

    def jacobian(self, q) -> np.ndarray:
        return self._pose_jacobian(self.fk, q)

    def body_poses(self, q) -> list[tuple[np.ndarray, float, np.ndarray, np.ndarray]]:
        """(T0 of the body frame, mass, com in that frame, inertia) of every link and body."""
        frames = [np.eye(4)] + self.frames(q)
        out = []
        for k, chain, mass, com, inertia in self.masses:
            T = frames[k]
            for row in chain:
                T = T @ self._row_matrix(row, q)
            qq = list(q)
            out.append((T, mass(qq), np.array([c(qq) for c in com]), np.array([[x(qq) for x in r] for r in inertia])))
        return out

    def _com_pose(self, b: int, q) -> np.ndarray:
        T, _, com, _ = self.body_poses(q)[b]
        P = T.copy()
        P[:3, 3] = T[:3, :3] @ com + T[:3, 3]
        return P

    def inertia(self, q) -> np.ndarray:
        q = np.asarray(q, float)
        D = np.zeros((self.n, self.n))
        for b, (T, m, _, I) in enumerate(self.body_poses(q)):
            J = self._pose_jacobian(lambda x, b=b: self._com_pose(b, x), q)
            R = T[:3, :3]
            D += m * J[:3].T @ J[:3] + J[3:].T @ R @ I @ R.T @ J[3:]
        return (D + D.T) / 2

    def potential(self, q) -> float:
        return -sum(m * self.gravity @ (T[:3, :3] @ c + T[:3, 3]) for T, m, c, _ in self.body_poses(q))

    def gravity_torques(self, q) -> np.ndarray:
        q = np.asarray(q, float)
        h = 1e-5
        return np.array([(self.potential(q + h * e) - self.potential(q - h * e)) / (2 * h) for e in np.eye(self.n)])

    def coriolis(self, q, qd) -> np.ndarray:
        """C_kj = Σ_i c_ijk q̇_i from central differences of D."""
        q = np.asarray(q, float)
        h = 1e-4
        dD = np.array([(self.inertia(q + h * e) - self.inertia(q - h * e)) / (2 * h) for e in np.eye(self.n)])
        c = 0.5 * (np.einsum("ikj->ijk", dD) + np.einsum("jki->ijk", dD) - np.einsum("kij->ijk", dD))
        return np.einsum("ijk,i->kj", c, np.asarray(qd, float))

    def torques(self, q, qd, qdd) -> np.ndarray:
        return self.inertia(q) @ np.asarray(qdd, float) + self.coriolis(q, qd) @ np.asarray(qd, float) + self.gravity_torques(q)


# ---------------------------------------------------------------------------
# Textbook shorthand and an independent equality test
# ---------------------------------------------------------------------------

_SHORT = re.compile(r"\b([cs])(\d+)\b")


def shorthand(text: str, variables: list[sympy.Symbol] | None = None, symbols: dict | None = None) -> sympy.Expr:
    """``"a2*c1*c2 + a3*c1*c23"`` → sympy, with c23 = cos(q2 + q3) (q_i = variables[i-1])."""
    variables = variables or [real(f"q{i}") for i in range(1, 10)]
    names: dict[str, sympy.Expr] = {}

    def repl(m: re.Match) -> str:
        fn, digits = m.groups()
        key = f"__{fn}{digits}"
        angle = sum(variables[int(d) - 1] for d in digits)
        names[key] = sympy.cos(angle) if fn == "c" else sympy.sin(angle)
        return key

    body = _SHORT.sub(repl, text)
    local = {**names, **(symbols or {})}
    for word in set(re.findall(r"\b[A-Za-z_][A-Za-z0-9_]*\b", body)) - set(local) - {"pi", "cos", "sin", "sqrt"}:
        local[word] = real(word)
    return sympy.sympify(body, locals=local)


def shorthand_tokens(text: str) -> list[str]:
    """The LaTeX spellings (``c_{234}``) of the shorthand factors in ``text``."""
    return sorted({f"{fn}_{{{digits}}}" for fn, digits in _SHORT.findall(text)})


def canonical(expr: sympy.Expr) -> sympy.Expr:
    """Normal form of a polynomial in sin/cos of sums of symbols (coefficients rational functions of
    the other symbols): expand the angle sums, bring to one fraction, then take the numerator's
    remainder modulo {s_x² + c_x² − 1} (a Gröbner basis, so the remainder is canonical)."""
    numerator, denominator = sympy.fraction(sympy.together(sympy.expand_trig(sympy.sympify(expr))))
    if denominator.atoms(sympy.sin, sympy.cos):
        raise ValueError(f"trig functions in a denominator: {expr}")
    expr = sympy.expand(numerator)
    funcs = sorted(expr.atoms(sympy.sin, sympy.cos), key=str)
    args = sorted({f.args[0] for f in funcs}, key=str)
    if any(not a.is_Symbol for a in args):
        raise ValueError(f"not a polynomial in sin/cos of symbols: {expr}")
    c = {a: sympy.Dummy(f"c_{a}") for a in args}
    s = {a: sympy.Dummy(f"s_{a}") for a in args}
    poly = expr.xreplace({**{sympy.cos(a): c[a] for a in args}, **{sympy.sin(a): s[a] for a in args}})
    if not args:
        return sympy.expand(poly) / denominator
    gens = [s[a] for a in args] + [c[a] for a in args]
    others = sorted(poly.free_symbols - set(gens), key=str)
    _, remainder = sympy.reduced(poly, [s[a] ** 2 + c[a] ** 2 - 1 for a in args], *gens, *others, order="lex")
    return sympy.expand(remainder) / denominator


def same(a, b) -> bool:
    return canonical(sympy.sympify(a) - sympy.sympify(b)) == 0


def numerically_equal(a, b, variables, *, points: int = 20, seed: int = 0, rtol: float = 1e-9) -> bool:
    """a == b at ``points`` random values of every free symbol (joint variables and parameters)."""
    a, b = sympy.sympify(a), sympy.sympify(b)
    syms = sorted((a.free_symbols | b.free_symbols | set(variables)), key=str)
    fa = sympy.lambdify(syms, a, modules="math")
    fb = sympy.lambdify(syms, b, modules="math")
    rng = np.random.default_rng(seed)
    for _ in range(points):
        x = [float(rng.uniform(-math.pi, math.pi)) if s in variables else float(rng.uniform(0.3, 2.0)) for s in syms]
        va, vb = fa(*x), fb(*x)
        if not math.isclose(va, vb, rel_tol=rtol, abs_tol=rtol):
            return False
    return True


@cache
def q_symbols(n: int) -> tuple[sympy.Symbol, ...]:
    return tuple(real(f"q{i}") for i in range(1, n + 1))
