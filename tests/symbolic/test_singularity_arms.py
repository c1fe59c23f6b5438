"""det J of real arms and random tables, against Robotics Toolbox's numeric Jacobians and numpy's SVD.

* Library arms (Robotics Toolbox for Python's ``models.DH``, typed as a student types the
  table: twists as multiples of pi, lengths as decimals): constant · Π factor^power equals
  numpy's det of RTB's ``jacob0`` at random q (det J is the same in every frame and about every
  point, so the base-frame tool Jacobian is a fair reference, sign included).
* Every factor vanishes on a set where J loses rank (SVD of RTB's J at a point found by
  root-finding along one joint), and not at a generic point; its condition is named in words.
* 7-axis arms: each 6×6 minor shown equals det of RTB's J without that column; every reported
  set (a shared factor, or single-joint factors vanishing together) is one where rank J < 6.
* Random tables (hypothesis, bounded) against a first-principles DH product's Jacobian.
* A deadline gives status "partial" within a bounded overrun.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import sympy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from app.model import load_robot
from app.symbolic.kinematics import chain_kinematics, geometric_jacobian
from app.symbolic.singularity import COMPLETE, PARTIAL, jacobian_singularity

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from oracles import NumericDHRobot, first_principles_jacobian, rtb_dh_spec  # noqa: E402

rtb_models = pytest.importorskip("roboticstoolbox.models.DH")

SIX_AXIS = ["UR3", "UR5", "UR10", "Puma560", "Stanford", "KR5", "IRB140", "Jaco", "Mico"]
SEVEN_AXIS = ["LWR4", "Panda", "kinova-gen3"]  # kinova-gen3: the library's arm against the Gen3 user guide's table (Sawyer: sympy's factoring of one minor sometimes runs for minutes)
GENERIC = "rank J drops where"


def kinematic_robot(a, alpha, d) -> NumericDHRobot:
    n = len(a)
    return NumericDHRobot("standard", ["R"] * n, a, alpha, d, [0.0] * n, [0.0] * n, [[0.0] * 3] * n, [np.zeros((3, 3)).tolist()] * n)


_cache: dict[str, tuple] = {}


def arm(name: str):
    """(RTB model, dhlab robot, singularity result), derived once per arm."""
    if name not in _cache:
        if name == "kinova-gen3":
            from .test_library_arms import kinova_gen3_rtb
            model, robot = kinova_gen3_rtb(), load_robot(name)
        else:
            model = getattr(rtb_models, name)()
            model.tool = np.eye(4)
            robot = load_robot(rtb_dh_spec(model))
        _cache[name] = (model, robot, jacobian_singularity(robot))
    return _cache[name]


def numeric(robot, expr):
    return sympy.lambdify(robot.joint_variables, expr, "math")


def smallest_singular_ratio(J: np.ndarray) -> float:
    values = np.linalg.svd(J, compute_uv=False)
    return values[min(J.shape) - 1] / values[0]


def root_along_joint(f, variables, all_variables, rng, tries: int = 30):
    """A configuration with f = 0: random q, then brentq along one of ``variables`` over a grid."""
    for attempt in range(tries):
        q = rng.uniform(-math.pi, math.pi, len(all_variables))
        index = all_variables.index(variables[attempt % len(variables)])
        grid = np.linspace(-math.pi, math.pi, 181)

        def along(x, q=q, index=index):
            p = q.copy()
            p[index] = x
            return f(*p)
        values = [along(x) for x in grid]
        for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:]):
            if fa == 0:
                q[index] = a
                return q
            if fa * fb < 0:
                q[index] = brentq(along, a, b, xtol=1e-14)
                return q
    return None


@pytest.mark.parametrize("name", SIX_AXIS)
def test_library_arm_det_matches_robotics_toolbox(name):
    model, robot, result = arm(name)
    assert result.status == COMPLETE
    det = numeric(robot, result.constant * sympy.Mul(*(f**e for f, e in zip(result.factors, result.multiplicities))))
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = rng.uniform(-math.pi, math.pi, 6)
        expected = np.linalg.det(model.jacob0(q))
        assert det(*q) == pytest.approx(expected, rel=1e-7, abs=1e-12)


@pytest.mark.parametrize("name", SIX_AXIS)
def test_library_arm_factors_vanish_where_rank_drops_and_are_named(name):
    model, robot, result = arm(name)
    q = robot.joint_variables
    rng = np.random.default_rng(2)
    generic = rng.uniform(-math.pi, math.pi, 6)
    assert smallest_singular_ratio(model.jacob0(generic)) > 1e-5
    assert result.factors
    for factor, condition in zip(result.factors, result.conditions):
        f = numeric(robot, factor)
        assert abs(f(*generic)) > 1e-6, factor
        point = root_along_joint(f, [v for v in q if v in factor.free_symbols], q, rng)
        assert point is not None, factor
        assert smallest_singular_ratio(model.jacob0(point)) < 1e-7, (factor, point)
        assert not condition["description"].startswith(GENERIC), (factor, condition)


@pytest.mark.parametrize("name", ["Jaco", "Mico"])
def test_kinova_60_degree_wrist_factor_is_named_as_coupled(name):
    """The Kinova wrist (twists of π/3) is not spherical: RTB's axes 4, 5, 6 at a random q do not pass through one
    point, and det J has one factor over arm and wrist joints, which the description says."""
    model, _, result = arm(name)
    T = model.fkine_all(np.random.default_rng(4).uniform(-math.pi, math.pi, 6))
    (p3, z3), (p4, z4), (p5, z5) = ((T[k].t, T[k].a) for k in (3, 4, 5))  # axis k + 1 is z_k through o_k
    lstsq = np.linalg.lstsq(np.column_stack([z3, -z4]), p4 - p3, rcond=None)[0]
    meet = p3 + lstsq[0] * z3
    assert np.linalg.norm(np.cross(z5, meet - p5)) > 1e-3  # axis 6 misses where axes 4 and 5 come closest
    (condition,) = result.conditions
    assert condition["description"].startswith("coupled arm and wrist singularity: axes 4, 5 and 6 do not meet")


def test_ur_wrist_and_shoulder_are_named_in_the_books_words():
    _, _, result = arm("UR5")
    words = " ".join(c["description"] for c in result.conditions)
    assert "axes 2, 3, 4 and 6 are parallel" in words
    assert "shoulder singularity" in words and "elbow singularity" in words


def _minor_checks(name: str):
    model, robot, result = arm(name)
    q = robot.joint_variables
    (title, latex), *_ = result.steps
    assert "minors" in title and latex.count("M_{") == 7
    rng = np.random.default_rng(3)
    generic = rng.uniform(-math.pi, math.pi, 7)
    assert smallest_singular_ratio(model.jacob0(generic)) > 1e-5
    assert result.factors, "no singular set named"
    for factor, condition in zip(result.factors, result.conditions):
        if factor.is_Pow and factor.exp == sympy.S.Half:  # single-joint factors vanishing together
            point = generic.copy()
            for part in sympy.Add.make_args(factor.base):
                f = part.base
                variable = next(v for v in q if v in f.free_symbols)
                index = q.index(variable)
                g = numeric(robot, f)

                def along(x, index=index, g=g, point=point):
                    p = point.copy()
                    p[index] = x
                    return g(*p)
                grid = np.linspace(-math.pi, math.pi, 181)
                values = [along(x) for x in grid]
                a, b = next((a, b) for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:]) if fa * fb <= 0)
                point[index] = brentq(along, a, b, xtol=1e-14) if along(a) * along(b) < 0 else (a if along(a) == 0 else b)
        else:
            f = numeric(robot, factor)
            point = root_along_joint(f, [v for v in q if v in factor.free_symbols], q, rng)
        assert smallest_singular_ratio(model.jacob0(point)) < 1e-7, (factor, point)
        assert not condition["description"].startswith(GENERIC), condition
    return model, robot, result


@pytest.mark.parametrize("name", SEVEN_AXIS)
def test_seven_axis_arm_sets_are_where_rank_drops(name):
    _minor_checks(name)


def test_panda_offset_elbow_with_its_wrist_is_named_by_its_geometry():
    """RTB's Panda where rank J drops (s5 = 0 and the offset elbow's q4 root): axes 4 and 6 (z4, z6, modified DH) are
    parallel and their plane holds the shoulder, where axes 1, 2 and 3 meet; the set's description says so."""
    model, _, result = arm("Panda")
    (condition,) = [c for c in result.conditions if "s_{5} = 0" in c["latex"] and "c_{4}" in c["latex"]]  # s5 = 0 with the offset elbow
    assert condition["description"].startswith("singularity: axes 4 and 6 are parallel and their plane holds the point where axes 1, 2 and 3 meet")
    q = np.random.default_rng(5).uniform(-1, 1, 7)
    q[4] = 0.0

    def minor(x, locked):  # det J of the arm with one joint locked, along q4
        return np.linalg.det(np.delete(model.jacob0(np.r_[q[:3], x, q[4:]]), locked, axis=1))
    grid = np.linspace(-math.pi, math.pi, 361)
    roots = {round(brentq(minor, a, b, args=(locked,), xtol=1e-15), 9) for locked in range(7)
             for a, b in zip(grid[:-1], grid[1:]) if minor(a, locked) * minor(b, locked) < 0}
    shared = [x for x in roots if smallest_singular_ratio(model.jacob0(np.r_[q[:3], x, q[4:]])) < 1e-7]
    assert shared, roots
    q[3] = shared[0]
    T = model.fkine_all(q)
    z4, z6, p4, p6, shoulder = T[4].a, T[6].a, T[4].t, T[6].t, T[1].t
    assert np.linalg.norm(np.cross(z4, z6)) < 1e-9
    normal = np.cross(z4, p6 - p4)
    assert abs(np.dot(shoulder - p4, normal / np.linalg.norm(normal))) < 1e-9


def test_iiwa_stretched_elbow_is_shared_by_every_minor():
    _, _, result = arm("LWR4")
    assert sympy.sin(sympy.Symbol("q4", real=True)) in result.factors
    assert any("wrist" in c["description"] or "axes 5 and 7" in c["description"] for c in result.conditions)


def test_planar_4r_names_the_straight_chain():
    """Four parallel axes, rows v_x, v_y, ω_z: rank J < 3 exactly where joints 1-4 lie on one line."""
    robot = load_robot({"name": "4R", "convention": "standard", "joints": [
        {"type": "R", "q": f"q{i}", "a": f"l{i}", "alpha": "0", "d": "0", "theta": f"q{i}"} for i in range(1, 5)]})
    result = jacobian_singularity(robot)
    assert result.status == COMPLETE
    q2, q3 = sympy.symbols("q2 q3", real=True)
    assert sympy.sqrt(sympy.sin(q2) ** 2 + sympy.sin(q3) ** 2) in result.factors
    r = kinematic_robot([1.0, 0.7, 0.5, 0.3], [0.0] * 4, [0.0] * 4)
    for q in ([0.3, 0.0, math.pi, 1.1], [0.3, math.pi, 0.0, -2.0]):
        J = first_principles_jacobian(r, q)[[0, 1, 5]]
        assert smallest_singular_ratio(J) < 1e-9
    assert smallest_singular_ratio(first_principles_jacobian(r, [0.3, 0.0, 0.4, 1.1])[[0, 1, 5]]) > 1e-3


def test_deadline_gives_partial_within_a_bounded_overrun():
    robot = load_robot({"name": "6R", "convention": "standard", "joints": [
        {"type": "R", "q": f"q{i + 1}", "a": a, "alpha": alpha, "d": d, "theta": f"q{i + 1}"}
        for i, (a, alpha, d) in enumerate(zip(["0.1", "0.4", "0.05", "0.02", "0.03", "0.01"],
                                               ["pi/2", "0", "pi/2", "-pi/2", "pi/2", "0"],
                                               ["0.3", "0", "0", "0.35", "0", "0.08"]))]})
    kinematics = chain_kinematics(robot)
    J = geometric_jacobian(robot, kinematics)
    assert jacobian_singularity(robot, kinematics, J).status == COMPLETE  # warms sympy's caches, as for the runs below
    start = time.monotonic()
    assert jacobian_singularity(robot, kinematics, J).status == COMPLETE
    whole = time.monotonic() - start  # the budgets are fractions of what the whole (warm) analysis takes on this machine
    for budget in (whole / 20, whole / 4):  # factoring is about 3/4 of it, naming the factors the rest
        start = time.monotonic()
        result = jacobian_singularity(robot, kinematics, J, deadline=start + budget)
        assert time.monotonic() - start < budget + 5.0  # one bounded step past the deadline (a loaded machine)
        assert result.status == PARTIAL and result.unfinished


TWISTS = {"0": 0.0, "pi/2": math.pi / 2, "-pi/2": -math.pi / 2, "pi/3": math.pi / 3, "pi/4": math.pi / 4, "pi/6": math.pi / 6}


@settings(max_examples=5, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.lists(st.tuples(st.sampled_from(sorted(TWISTS)), st.sampled_from(["0", "0.3", "0.5"]), st.sampled_from(["0", "0.2", "0.4"])),
                min_size=3, max_size=5))
def test_random_tables_factors_vanish_where_rank_drops(rows):
    n = len(rows)
    robot = load_robot({"name": "random", "convention": "standard", "joints": [
        {"type": "R", "q": f"q{i + 1}", "a": a, "alpha": alpha, "d": d, "theta": f"q{i + 1}"}
        for i, (alpha, a, d) in enumerate(rows)]})
    result = jacobian_singularity(robot, deadline=time.monotonic() + 20)
    r = kinematic_robot([float(a) for _, a, _ in rows], [TWISTS[t] for t, _, _ in rows], [float(d) for _, _, d in rows])
    position = "position rows" in result.method
    rows_used = [i for i in range(6) if np.abs(first_principles_jacobian(r, np.full(n, 0.7))[i]).max() > 1e-9]

    def rank_deficit(q) -> float:
        J = first_principles_jacobian(r, q)
        return smallest_singular_ratio(J[:3] if position else J[rows_used])

    q = robot.joint_variables
    rng = np.random.default_rng(4)
    for factor in result.factors:
        if factor.is_Pow and factor.exp == sympy.S.Half:
            continue  # the sets of vanishing-together factors are checked on the library arms
        f = numeric(robot, factor)
        generic = rng.uniform(-math.pi, math.pi, n)
        assert abs(f(*generic)) > 1e-9
        point = root_along_joint(f, [v for v in q if v in factor.free_symbols], q, rng)
        if point is not None:
            assert rank_deficit(point) < 1e-6, (rows, factor, point)
