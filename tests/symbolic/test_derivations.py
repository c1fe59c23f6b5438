"""derive_kinematics / derive_dynamics give the shapes of docs/contract.md for every built-in robot.

Every entry string must parse back (app.model.expressions.parse_expression) to
the core's sympy value, LaTeX must be in textbook shorthand, decimals must be
exact, and the numbers must agree with the independent numeric evaluator
support.SpecReference at random configurations.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import sympy

from app.model.expressions import parse_expression as _parse_cell
from app.model.spec import builtin_spec
from app.symbolic.dynamics import christoffel_symbols, inertia_matrix
from app.symbolic.kinematics import forward_kinematics, geometric_jacobian, link_transforms
from app.symbolic.singularity import jacobian_singularity

from .support import BUILTIN, SpecReference, real

DYNAMICS = ["planar-2r", "planar-2r-remote", "five-bar-parallelogram", "planar-3r", "cartesian-3p", "scara",
            pytest.param("stanford", marks=pytest.mark.slow)]
KINEMATICS_KEYS = {"joint_variables", "A", "T", "jacobian", "singularity", "steps"}
DYNAMICS_KEYS = {"D", "christoffel", "C", "V", "phi", "tau", "steps"}
# A sympy Float prints 15 significant digits (0.500000000000000); dhlab prints exact decimals (0.4318, issue 18),
# which never end in 0.
FLOAT = re.compile(r"\d\.\d*0(?!\d)")
TRIG_OF_PLAIN_SUM = re.compile(r"\\(cos|sin)(\^\{\d+\})?\{\\left\(\s*q_\{\d\}(\s*\+\s*q_\{\d\})*\s*\\right\)\}")


def parse_expression(text: str):
    """Parse a result string with the cell language's parser (results may exceed the 200-character cap of a
    spec cell, which is an input-size policy, not part of the language)."""
    return _parse_cell(text, max_length=1_000_000)


def check_matrix(m: dict, rows: int, cols: int) -> None:
    assert set(m) >= {"rows", "cols", "entries", "latex"}
    assert (m["rows"], m["cols"]) == (rows, cols)
    assert len(m["entries"]) == rows and all(len(r) == cols for r in m["entries"])
    assert all(isinstance(e, str) and e for r in m["entries"] for e in r)
    assert m["latex"].startswith("\\begin{bmatrix}") and m["latex"].endswith("\\end{bmatrix}")
    check_latex(m["latex"])


def check_expression(e: dict) -> None:
    assert set(e) >= {"expr", "latex"} and isinstance(e["expr"], str) and isinstance(e["latex"], str)
    check_latex(e["latex"])


def check_latex(latex: str) -> None:
    assert "cos(" not in latex and "sin(" not in latex, latex
    assert not TRIG_OF_PLAIN_SUM.search(latex), f"a plain joint sum not in shorthand: {latex}"
    assert not FLOAT.search(latex), f"a float in {latex}"
    assert "\\operatorname" not in latex


def check_steps(steps: list) -> None:
    assert steps
    for s in steps:
        assert set(s) >= {"title", "latex"}
        assert isinstance(s["title"], str) and s["title"].strip()
        assert isinstance(s["latex"], str) and s["latex"].strip()
        assert not FLOAT.search(s["latex"]) and "cos(" not in s["latex"]


def equal_value(text: str, value, variables) -> bool:
    """parse_expression(text) is the sympy value (structurally, or numerically at random points)."""
    assert not FLOAT.search(text), f"a float in the entry {text!r}"
    parsed = parse_expression(text)
    value = sympy.sympify(value)
    if parsed == value or sympy.expand(parsed - value) == 0:
        return True
    syms = sorted(parsed.free_symbols | value.free_symbols, key=str)
    fa, fb = sympy.lambdify(syms, parsed, "math"), sympy.lambdify(syms, value, "math")
    rng = np.random.default_rng(0)
    for _ in range(5):
        x = [rng.uniform(-3, 3) for _ in syms]
        if not math.isclose(fa(*x), fb(*x), rel_tol=1e-12, abs_tol=1e-12):
            return False
    return True


def entries_equal(matrix: dict, values: sympy.Matrix, variables) -> None:
    for i in range(values.rows):
        for j in range(values.cols):
            assert equal_value(matrix["entries"][i][j], values[i, j], variables), f"[{i + 1},{j + 1}]"


def read(text: str) -> sympy.Expr:
    """A result string read by sympy itself (trusted test input; independent of the app's parser)."""
    names = set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", text)) - {"sin", "cos", "tan", "sqrt", "pi", "atan2", "asin", "acos", "atan", "Abs"}
    return sympy.sympify(text, locals={n: real(n) for n in names})


def evaluate_entries(matrix: dict, variables, subs: dict) -> np.ndarray:
    return np.array([[float(read(e).xreplace(subs)) for e in row] for row in matrix["entries"]])


# ---------------------------------------------------------------------------
# Kinematics, every built-in robot
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("robot_id", BUILTIN)
def test_kinematics_shape(robot_id, builtin, kinematics_of):
    robot = builtin(robot_id)
    result = kinematics_of(robot_id)
    n = robot.dof
    assert set(result) >= KINEMATICS_KEYS
    assert result["joint_variables"] == [q.name for q in robot.joint_variables]
    assert len(result["A"]) == n
    for A in result["A"]:
        check_matrix(A, 4, 4)
        assert A["entries"][3] == ["0", "0", "0", "1"]
    check_matrix(result["T"], 4, 4)
    check_matrix(result["jacobian"], 6, n)
    sing = result["singularity"]
    check_expression(sing["expression"])
    for f in sing["factors"]:
        check_expression(f)
        assert parse_expression(f["expr"]).free_symbols & set(robot.joint_variables)
    assert isinstance(sing["conditions"], list) and len(sing["conditions"]) == len(sing["factors"])
    for c in sing["conditions"]:
        assert set(c) >= {"latex", "description"} and c["latex"] and c["description"]
    check_steps(result["steps"])


@pytest.mark.parametrize("robot_id", BUILTIN)
def test_kinematics_entries_reparse_to_the_core_values(robot_id, builtin, kinematics_of):
    robot = builtin(robot_id)
    result = kinematics_of(robot_id)
    q = robot.joint_variables
    for A_json, A in zip(result["A"], link_transforms(robot)):
        entries_equal(A_json, sympy.Matrix(A), q)
    entries_equal(result["T"], sympy.Matrix(forward_kinematics(robot)[-1]), q)
    entries_equal(result["jacobian"], sympy.Matrix(geometric_jacobian(robot)), q)
    sing = jacobian_singularity(robot)
    assert equal_value(result["singularity"]["expression"]["expr"], sing.determinant, q)
    for f_json, f in zip(result["singularity"]["factors"], sing.factors):
        assert equal_value(f_json["expr"], f, q)


def _subs(robot, q) -> dict:
    return {real(k): v for k, v in robot.parameters.items()} | dict(zip(robot.joint_variables, q))


def _random_q(robot, rng):
    return np.array([rng.uniform(*j.limits) for j in robot.joints])


@pytest.mark.parametrize("robot_id", BUILTIN)
def test_kinematics_numbers_match_independent_evaluation(robot_id, builtin, kinematics_of):
    """T, J and det from the JSON strings agree with SpecReference at the robot's parameters."""
    robot = builtin(robot_id)
    result = kinematics_of(robot_id)
    ref = SpecReference(builtin_spec(robot_id))
    rng = np.random.default_rng(1)
    n = robot.dof
    det = read(result["singularity"]["expression"]["expr"])
    samples = np.array([ref.jacobian(_random_q(robot, rng)) for _ in range(4)])
    rows = [i for i in range(6) if np.abs(samples[:, i]).max() > 1e-6]  # rows of J not identically zero
    position_rows = [r for r in rows if r < 3]
    for _ in range(3):
        q = _random_q(robot, rng)
        subs = _subs(robot, q)
        assert np.allclose(evaluate_entries(result["T"], q, subs), ref.fk(q), atol=1e-12)
        J = ref.jacobian(q)
        assert np.allclose(evaluate_entries(result["jacobian"], q, subs), J, atol=1e-7)
        ours = float(det.xreplace(subs))
        if n == 6:
            expected = np.linalg.det(J)
        else:  # the square part of J that carries the motion: the rows that are not identically zero
            square = J[rows] if len(rows) == n else J[position_rows] if len(position_rows) == n else J.T @ J
            expected = np.linalg.det(square)
        assert math.isclose(abs(ours), abs(expected), rel_tol=1e-6, abs_tol=1e-9), (ours, expected)


def test_articulated_arm_T_in_shorthand(kinematics_of):
    result = kinematics_of("articulated-6r-spherical-wrist")
    latex = result["T"]["latex"]
    for token in ("c_{234}", "s_{234}", "c_{23}", "s_{23}", "c_{1}", "s_{5}", "d_{6}", "a_{2}"):
        assert token in latex, token
    assert "\\cos" not in latex and "\\sin" not in latex
    steps = {s["title"]: s["latex"] for s in result["steps"]}
    assert any("c_{234}" in v for k, v in steps.items() if "Entries" in k)
    factors = [f["latex"] for f in result["singularity"]["factors"]]
    assert "s_{3}" in factors and "s_{5}" in factors
    assert any("c_{23}" in f and "c_{2}" in f for f in factors)


def test_planar_2r_singularity_and_steps(kinematics_of):
    result = kinematics_of("planar-2r")
    assert [f["latex"] for f in result["singularity"]["factors"]] == ["s_{2}"]
    titles = [s["title"] for s in result["steps"]]
    assert titles[0].startswith("DH table")
    assert any(t.startswith("A_1") for t in titles) and any(t.startswith("A_2") for t in titles)
    assert titles.index(next(t for t in titles if t.startswith("A_1"))) < titles.index(next(t for t in titles if "Determinant" in t))


# ---------------------------------------------------------------------------
# Dynamics
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("robot_id", DYNAMICS)
def test_dynamics_shape_and_reparse(robot_id, builtin, dynamics_of):
    robot = builtin(robot_id)
    result = dynamics_of(robot_id)
    n = robot.dof
    q = robot.joint_variables
    assert set(result) >= DYNAMICS_KEYS
    check_matrix(result["D"], n, n)
    check_matrix(result["C"], n, n)
    check_expression(result["V"])
    assert len(result["phi"]) == n and len(result["tau"]) == n
    for e in result["phi"] + result["tau"]:
        check_expression(e)
    check_steps(result["steps"])
    D = sympy.Matrix(inertia_matrix(robot))
    entries_equal(result["D"], D, q)
    assert all(result["D"]["entries"][i][j] == result["D"]["entries"][j][i] for i in range(n) for j in range(n))
    christoffel = christoffel_symbols(D, q)
    listed = {}
    for c in result["christoffel"]:
        assert set(c) >= {"i", "j", "k", "expr", "latex"}
        assert all(isinstance(c[x], int) and 1 <= c[x] <= n for x in "ijk")
        key = (c["i"], c["j"], c["k"])
        assert key not in listed
        listed[key] = c
        assert equal_value(c["expr"], christoffel[key], q)
        assert parse_expression(c["expr"]) != 0
        check_latex(c["latex"])
    assert set(listed) == {k for k, v in christoffel.items() if v != 0}, "exactly the nonzero c_ijk"
    for text in [result["V"]["expr"], *(p["expr"] for p in result["phi"]), *(t["expr"] for t in result["tau"])]:
        assert not FLOAT.search(text)
        parse_expression(text)
    names = {s.name for t in result["tau"] for s in parse_expression(t["expr"]).free_symbols}
    assert names <= {x.name for x in q} | {f"{x.name}_dot" for x in q} | {f"{x.name}_ddot" for x in q} | set(robot.parameters)


@pytest.mark.parametrize("robot_id", DYNAMICS)
def test_dynamics_numbers_match_independent_evaluation(robot_id, builtin, dynamics_of):
    """D, C, φ, τ from the JSON strings agree with SpecReference (textbook formulas, finite differences)."""
    robot = builtin(robot_id)
    result = dynamics_of(robot_id)
    ref = SpecReference(builtin_spec(robot_id))
    rng = np.random.default_rng(2)
    n = robot.dof
    names = [x.name for x in robot.joint_variables]
    for _ in range(2):
        q, qd, qdd = _random_q(robot, rng), rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
        subs = _subs(robot, q) | {real(f"{a}_dot"): v for a, v in zip(names, qd)} | {real(f"{a}_ddot"): v for a, v in zip(names, qdd)}
        assert np.allclose(evaluate_entries(result["D"], q, subs), ref.inertia(q), atol=1e-7), "D"
        assert np.allclose(evaluate_entries(result["C"], q, subs), ref.coriolis(q, qd), atol=1e-5), "C"
        phi = np.array([float(read(p["expr"]).xreplace(subs)) for p in result["phi"]])
        assert np.allclose(phi, ref.gravity_torques(q), atol=1e-6), "φ"
        tau = np.array([float(read(t["expr"]).xreplace(subs)) for t in result["tau"]])
        assert np.allclose(tau, ref.torques(q, qd, qdd), atol=1e-5), "τ"
        assert math.isclose(float(read(result["V"]["expr"]).xreplace(subs)), ref.potential(q), abs_tol=1e-9), "V"


def test_dynamics_of_a_robot_without_links_is_refused(builtin):
    from app.model import robot_from_spec
    from app.symbolic.derivation import derive_dynamics

    robot = robot_from_spec({"joints": [{"type": "R", "a": "1"}]})
    with pytest.raises(ValueError):
        derive_dynamics(robot)
