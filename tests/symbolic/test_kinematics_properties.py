"""Property tests of the symbolic kinematics on random DH tables (both conventions, R and P, 1–7 joints).

The core's sympy results, with the random robot's numbers in the cells, are
lambdified and compared with the independent oracles of tests/oracles.py
(first principles, Robotics Toolbox, Pinocchio) at configurations drawn by
hypothesis. Each random robot's symbolic derivation is computed once (cached).

Robots come in three flavours (support.spec_from_numeric): ``exact`` (twists
and offsets snapped to multiples of π/2 and written ``pi/2``: the textbook
case, fast), ``float`` (arbitrary angles as decimals; the core is slow there,
see test_core_regressions.py, so at most 3 joints) and ``symbols`` (arbitrary
angles as symbols whose values are substituted at evaluation).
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
from app.symbolic.kinematics import forward_kinematics, geometric_jacobian, link_transforms, relative_transform
from app.symbolic.singularity import jacobian_singularity

from .support import SETTINGS, numeric, o, parameter_values, snap_angles, spec_from_numeric, std_to_modified_spec

# (seed, n, convention, types, angles)
CASES = [
    (11, 1, "standard", "R", "exact"), (12, 1, "modified", "P", "exact"),
    (13, 2, "standard", "PR", "exact"), (14, 2, "modified", "RP", "exact"),
    (15, 3, "standard", "RRR", "exact"), (16, 3, "modified", "PRR", "exact"),
    (17, 4, "standard", "RPRR", "exact"), (18, 4, "modified", "RRPR", "exact"),
    (19, 5, "standard", "PRRRP", "exact"), (20, 5, "modified", "RRRRR", "exact"),
    (21, 6, "standard", "RRRRRR", "exact"), (22, 6, "modified", "RRPRRR", "exact"),
    (23, 7, "standard", "RRRPRRR", "exact"), (24, 7, "modified", "PRRRRRR", "exact"),
    (31, 2, "standard", "RR", "float"), (32, 2, "modified", "PR", "float"),
    (33, 3, "standard", "RPR", "float"), (34, 3, "modified", "RRR", "float"),
    (41, 4, "standard", "RRRR", "symbols"), (42, 4, "modified", "RPRR", "symbols"),
]
IDS = [f"{n}{conv[0]}-{types}-{angles}-s{seed}" for seed, n, conv, types, angles in CASES]
STANDARD_EXACT = [c for c in CASES if c[2] == "standard" and c[4] == "exact"]


@dataclass
class Case:
    numeric: o.NumericDHRobot  # the oracle robot (angles snapped for "exact")
    robot: object  # the core's Robot
    spec: dict
    args: list  # joint variables
    values: dict  # parameter symbol -> value
    frames: list  # the core's T0^i (sympy)
    jacobian: sympy.Matrix
    frames_fn: object
    jacobian_fn: object


@cache
def case(key) -> Case:
    seed, n, convention, types, angles = key
    r = o.random_robot(np.random.default_rng(seed), n, convention, types)
    if angles == "exact":
        r = snap_angles(r)
    spec = spec_from_numeric(r, angles=angles, links=False)
    robot = robot_from_spec(spec)
    frames = [sympy.Matrix(T) for T in forward_kinematics(robot)]
    J = sympy.Matrix(geometric_jacobian(robot))
    values = parameter_values(robot)
    args = robot.joint_variables
    return Case(r, robot, spec, args, values, frames, J,
                numeric([list(T) for T in frames], args, values), numeric(J, args, values))


def q_strategy(n: int):
    return st.lists(st.floats(-3.2, 3.2, allow_nan=False, allow_infinity=False), min_size=n, max_size=n).map(np.array)


def close(a, b, tol=1e-9):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.allclose(a, b, rtol=tol, atol=tol * max(1.0, float(np.abs(b).max(initial=0.0))))


@pytest.mark.parametrize("key", CASES, ids=IDS)
@SETTINGS
@given(data=st.data())
def test_forward_kinematics_matches_oracles(key, data):
    c = case(key)
    q = data.draw(q_strategy(c.numeric.n), label="q")
    ours = c.frames_fn(*q).reshape(c.numeric.n, 4, 4)
    reference = o.first_principles_link_frames(c.numeric, q)
    for i, (T, R) in enumerate(zip(ours, reference), start=1):
        assert close(T, R), f"T0^{i}"
    assert close(ours[-1], o.rtb_fk(c.numeric, q)), "RTB fkine"
    assert np.allclose(ours[-1][3], [0, 0, 0, 1]) and np.allclose(ours[-1][:3, :3] @ ours[-1][:3, :3].T, np.eye(3))


@pytest.mark.parametrize("key", CASES, ids=IDS)
@SETTINGS
@given(data=st.data())
def test_jacobian_matches_oracles(key, data):
    c = case(key)
    q = data.draw(q_strategy(c.numeric.n), label="q")
    J = c.jacobian_fn(*q)
    assert J.shape == (6, c.numeric.n)
    assert close(J, o.first_principles_jacobian(c.numeric, q)), "first principles (complex step)"
    assert close(J, o.rtb_jacob0(c.numeric, q)), "RTB jacob0"
    assert close(J, o.pin_jacobian(c.numeric, q).reshape(6, -1)), "Pinocchio frame Jacobian (flat for n = 1)"


@pytest.mark.parametrize("key", CASES, ids=IDS)
@SETTINGS
@given(data=st.data())
def test_jacobian_is_the_derivative_of_the_symbolic_fk(key, data):
    """J_v = ∂o_n/∂q and [ω]× = Ṙ Rᵀ, by central differences of the core's own FK."""
    c = case(key)
    n = c.numeric.n
    q = data.draw(q_strategy(n), label="q")
    J = c.jacobian_fn(*q)
    T = lambda x: c.frames_fn(*x).reshape(n, 4, 4)[-1]  # noqa: E731
    R = T(q)[:3, :3]
    h = 1e-6
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        Tp, Tm = T(q + e), T(q - e)
        v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ R.T
        assert np.allclose(W, -W.T, atol=1e-6)
        w = np.array([W[2, 1], W[0, 2], W[1, 0]])
        assert np.allclose(J[:3, j], v, atol=1e-6), f"column {j + 1}, linear"
        assert np.allclose(J[3:, j], w, atol=1e-6), f"column {j + 1}, angular"


@pytest.mark.parametrize("key", [c for c in CASES if c[1] >= 2], ids=[i for c, i in zip(CASES, IDS) if c[1] >= 2])
def test_link_and_relative_transforms(key):
    c = case(key)
    n = c.numeric.n
    A = link_transforms(c.robot)
    assert len(A) == n
    rng = np.random.default_rng(key[0])
    q = rng.uniform(-math.pi, math.pi, n)
    frames = [np.eye(4)] + list(c.frames_fn(*q).reshape(n, 4, 4))
    for i in range(n):
        theta, d = (q[i] + c.numeric.theta[i], c.numeric.d[i]) if c.numeric.types[i] == "R" else (c.numeric.theta[i], q[i] + c.numeric.d[i])
        expected = o.dh_matrix(c.numeric.convention, c.numeric.a[i], c.numeric.alpha[i], d, theta)
        assert close(numeric(sympy.Matrix(A[i]), c.args, c.values)(*q), expected), f"A_{i + 1}"
    for i, j in {(0, n), (0, 1), (n - 1, n), (1, n), (max(0, n // 2 - 1), n // 2 + 1)}:
        if not 0 <= i < j <= n:
            continue
        Tij = numeric(sympy.Matrix(relative_transform(c.robot, i, j)), c.args, c.values)(*q)
        assert close(Tij, np.linalg.inv(frames[i]) @ frames[j]), f"T_{i}^{j}"


@pytest.mark.parametrize("key", [k for k in CASES if k[1] == 6], ids=[i for k, i in zip(CASES, IDS) if k[1] == 6])
def test_det_J_of_random_6_joint_robot(key):
    c = case(key)
    result = jacobian_singularity(c.robot)
    det = numeric([result.determinant], c.args, c.values)
    rng = np.random.default_rng(key[0] + 100)
    for _ in range(6):
        q = rng.uniform(-math.pi, math.pi, 6)
        expected = np.linalg.det(o.first_principles_jacobian(c.numeric, q))
        assert math.isclose(float(det(*q)[0]), expected, rel_tol=1e-7, abs_tol=1e-10)
    for f in result.factors:
        assert f.free_symbols & set(c.args)
    assert not sympy.sympify(result.constant).free_symbols & set(c.args)


def tool_transform(a_n: str, alpha_n: str) -> sympy.Matrix:
    """Trans_x(a_n) Rot_x(α_n), cells read by sympy (floats as exact rationals)."""
    a, alpha = sympy.sympify(a_n, rational=True), sympy.sympify(alpha_n, rational=True)
    c, s = sympy.cos(alpha), sympy.sin(alpha)
    return sympy.Matrix([[1, 0, 0, a], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


@cache
def modified_rewrite(key):
    """The core's FK (with the tool) and J of the modified-DH rewrite of a standard case, as numpy functions."""
    c = case(key)
    modified_spec, (a_n, alpha_n) = std_to_modified_spec(c.spec)
    modified = robot_from_spec(modified_spec)
    assert modified.convention == "modified"
    T_mod = sympy.Matrix(forward_kinematics(modified)[-1])
    J_mod = sympy.Matrix(geometric_jacobian(modified))
    tool = tool_transform(a_n, alpha_n)
    return T_mod * tool, numeric(T_mod * tool, c.args, c.values), numeric(J_mod, c.args, c.values), numeric(T_mod[:3, 3], c.args, c.values)


@pytest.mark.parametrize("key", STANDARD_EXACT, ids=[i for k, i in zip(CASES, IDS) if k in STANDARD_EXACT])
@SETTINGS
@given(data=st.data())
def test_standard_and_modified_rewrite_agree(key, data):
    """A standard table rewritten in modified DH, followed by the tool Trans_x(a_n) Rot_x(α_n), gives the
    same end-effector pose; the Jacobians agree after moving the reference point to the tool."""
    c = case(key)
    n = c.numeric.n
    _, pose_fn, jacobian_fn, origin_fn = modified_rewrite(key)
    q = data.draw(q_strategy(n), label="q")
    T_std = c.frames_fn(*q).reshape(n, 4, 4)[-1]
    assert close(pose_fn(*q), T_std)
    J_std, J_m = c.jacobian_fn(*q), jacobian_fn(*q)
    w = J_m[3:]
    shift = T_std[:3, 3] - origin_fn(*q).ravel()
    assert close(J_std[3:], w)
    assert close(J_std[:3], J_m[:3] + np.cross(w.T, shift).T)  # v_tool = v_o + ω × (p_tool − o)


@pytest.mark.parametrize("key", [k for k in STANDARD_EXACT if k[1] <= 4], ids=[i for k, i in zip(CASES, IDS) if k in STANDARD_EXACT and k[1] <= 4])
def test_standard_and_modified_rewrite_agree_symbolically(key):
    from .support import same

    T_mod_tool = modified_rewrite(key)[0]
    for x, y in zip(T_mod_tool, case(key).frames[-1]):
        assert same(x, y)


@SETTINGS
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(1, 3),
    convention=st.sampled_from(["standard", "modified"]),
    data=st.data(),
)
def test_random_small_robot_with_arbitrary_angles(seed, n, convention, data):
    """Whole random robots drawn by hypothesis (floats everywhere): FK and J against first principles."""
    r = o.random_robot(np.random.default_rng(seed), n, convention)
    robot = robot_from_spec(spec_from_numeric(r, angles="float", links=False))
    T = sympy.Matrix(forward_kinematics(robot)[-1])
    J = sympy.Matrix(geometric_jacobian(robot))
    q = data.draw(q_strategy(n), label="q")
    assert close(numeric(T, robot.joint_variables)(*q), o.first_principles_fk(r, q))
    assert close(numeric(J, robot.joint_variables)(*q), o.first_principles_jacobian(r, q))
