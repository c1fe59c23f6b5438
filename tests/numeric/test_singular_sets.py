"""Named singular sets (app.numeric.singular_sets) against det J computed numerically and closed-form distances.

* The factors' values, raised to integer powers, must multiply to det of the square part of J (up to a
  constant), with J from finite differences of the textbook DH product (``numeric_support.Reference``)
  and the square part chosen as the book does: all of J for six joints, else the rows in use when
  there are n of them, else the position rows, else JᵀJ.
* Near a singular set the distance |f|/‖∇f‖ is checked against the closed form of the joint-space
  distance: tan ε for sin q = sin ε, tan δ / √2 for sin(q1 − q2), and, for the 6R shoulder, the
  distance to the curve a2 c2 + a3 c23 = 0 found by a fine search.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from app.model import load_robot
from app.numeric.singular_sets import WARNING_DISTANCE, SingularSets
from app.symbolic.derivation import derive_kinematics

try:
    from numeric_support import BUILTIN, Reference
except ModuleNotFoundError:  # pragma: no cover
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from numeric_support import BUILTIN, Reference

_cache: dict[str, tuple] = {}


def robot_and_sets(robot_id: str):
    """(robot, the kinematics answer's singularity part, SingularSets), derived once per robot."""
    if robot_id not in _cache:
        robot = load_robot(robot_id)
        singularity = derive_kinematics(robot)["singularity"]
        _cache[robot_id] = (robot, singularity, SingularSets.from_derivation(robot, singularity))
    return _cache[robot_id]


def square_part_determinant(ref: Reference, q, n: int) -> float:
    J = ref.tool_jacobian(q)
    if n == 6:
        return float(np.linalg.det(J))
    rows = [r for r in range(6) if np.abs(J[r]).max() > 1e-7]
    position = [r for r in rows if r < 3]
    if len(rows) == n:
        return float(np.linalg.det(J[rows]))
    if len(position) == n:
        return float(np.linalg.det(J[position]))
    return float(np.linalg.det(J.T @ J))


def set_titled(sets: SingularSets, factor_latex_part: str):
    return next(s for s in sets.sets if factor_latex_part in s.factor_latex)


FACTORED = [r for r in BUILTIN if r != "cartesian-3p"]


@pytest.mark.parametrize("robot_id", FACTORED)
def test_factors_multiply_to_det_of_the_square_part(robot_id):
    robot, singularity, sets = robot_and_sets(robot_id)
    assert len(sets.sets) == len(singularity["factors"]) > 0
    ref = Reference(robot)
    rng = np.random.default_rng(sum(map(ord, robot_id)))
    logs, log_det = [], []
    while len(logs) < 14:
        q = np.array([rng.uniform(*j.limits) for j in robot.joints])
        f = np.array([s.value(*q) for s in sets.sets])
        if np.abs(f).min() < 1e-2:
            continue  # too close to a singular set for finite differences of J to give det J accurately
        logs.append(np.log(np.abs(f)))
        log_det.append(math.log(abs(square_part_determinant(ref, q, robot.dof))))
    A = np.column_stack([np.ones(len(logs)), np.array(logs)])
    solution, *_ = np.linalg.lstsq(A, np.array(log_det), rcond=None)
    powers = solution[1:]
    np.testing.assert_allclose(powers, np.round(powers), atol=1e-4)
    assert np.all(np.round(powers) >= 1)  # every factor really divides det J
    residual = A @ np.concatenate([[solution[0]], np.round(powers)]) - np.array(log_det)
    assert np.abs(residual - residual.mean()).max() < 1e-5  # det / Π f^m is constant


@pytest.mark.parametrize("robot_id", FACTORED)
def test_gradients_are_the_derivatives_of_the_factors(robot_id):
    robot, _, sets = robot_and_sets(robot_id)
    rng = np.random.default_rng(1)
    h = 1e-6
    for s in sets.sets:
        q = np.array([rng.uniform(*j.limits) for j in robot.joints])
        numeric = [(s.value(*(q + h * e)) - s.value(*(q - h * e))) / (2 * h) for e in np.eye(robot.dof)]
        np.testing.assert_allclose(s.gradient(*q), numeric, atol=1e-6)


def generic(robot_id):
    return {
        "planar-2r": [0.7, 1.3], "planar-2r-remote": [0.2, 1.6], "five-bar-parallelogram": [0.2, 1.6],
        "planar-3r": [0.3, 1.2, -0.6], "scara": [0.3, 1.2, 0.1, 0.4],
        "articulated-6r-spherical-wrist": [0.3, 0.4, 1.0, 0.5, 1.1, 0.2],
        "puma560": [0.3, -0.6, 0.4, 0.5, 1.1, 0.2], "stanford": [0.3, 1.2, 0.8, 0.5, 1.1, 0.2],
    }[robot_id]


@pytest.mark.parametrize("robot_id", FACTORED)
def test_nothing_is_named_far_from_every_singular_set(robot_id):
    _, _, sets = robot_and_sets(robot_id)
    assert sets.nearest(generic(robot_id)) is None


CASES = [  # robot, joint index (0-based), singular value of that joint, title
    ("planar-2r", 1, 0.0, "elbow singularity"),
    ("planar-2r", 1, math.pi, "elbow singularity"),
    ("planar-3r", 1, 0.0, "elbow singularity"),
    ("scara", 1, 0.0, "elbow singularity"),
    ("articulated-6r-spherical-wrist", 4, 0.0, "wrist singularity"),
    ("articulated-6r-spherical-wrist", 2, 0.0, "elbow singularity"),
    ("puma560", 4, 0.0, "wrist singularity"),
    ("puma560", 2, -math.atan2(4318, 203), "elbow singularity"),  # 203 s3 + 4318 c3 = 0 (a3 = 0.0203, d4 = 0.4318)
    ("stanford", 4, 0.0, "wrist singularity"),
    ("stanford", 1, 0.0, "singular configuration"),  # "the axis of prismatic joint 3 is parallel to the axis of joint 1"
]


@pytest.mark.parametrize("robot_id, joint, singular, title", CASES)
@pytest.mark.parametrize("epsilon_degrees", [0.3, 2.0, -4.0, 8.0])
def test_near_a_singular_set_it_is_named_with_its_distance(robot_id, joint, singular, title, epsilon_degrees):
    robot, singularity, sets = robot_and_sets(robot_id)
    epsilon = math.radians(epsilon_degrees)
    q = list(generic(robot_id))
    q[joint] = singular + epsilon
    near = sets.nearest(q)
    assert near is not None
    assert near["title"] == title
    assert near["distance"] == pytest.approx(math.degrees(abs(math.tan(epsilon))), rel=0.01)  # f = R sin(ε), ∇f = R cos(ε)
    assert near["distance_unit"] == "°"
    descriptions = [c["description"] for c in singularity["conditions"]]
    assert any(d.endswith(near["description"]) and d.startswith(title if title != "singular configuration" else "") for d in descriptions)
    assert near["severity"] == pytest.approx(1.0 - math.radians(near["distance"]) / WARNING_DISTANCE)
    assert 0.0 <= near["severity"] <= 1.0


@pytest.mark.parametrize("robot_id", ["articulated-6r-spherical-wrist", "stanford"])
def test_just_outside_the_warning_distance_nothing_is_named(robot_id):
    _, _, sets = robot_and_sets(robot_id)
    q = list(generic(robot_id))
    q[4] = math.atan(math.radians(10.5))  # tan q5 = 10.5° (in rad): just beyond 10°
    assert sets.nearest(q) is None
    q[4] = math.atan(math.radians(9.5))
    assert sets.nearest(q)["title"] == "wrist singularity"


@pytest.mark.parametrize("robot_id", ["planar-2r-remote", "five-bar-parallelogram"])
@pytest.mark.parametrize("delta_degrees", [0.5, -3.0, 6.0])
def test_coupled_elbow_distance_has_the_root_two(robot_id, delta_degrees):
    """f = sin(q1 − q2): ∇f = cos(q1 − q2) (1, −1), so |f|/‖∇f‖ = |tan δ| / √2."""
    _, _, sets = robot_and_sets(robot_id)
    delta = math.radians(delta_degrees)
    near = sets.nearest([0.4 + delta, 0.4])
    assert near["title"] == "elbow singularity"
    assert near["distance"] == pytest.approx(math.degrees(abs(math.tan(delta))) / math.sqrt(2.0), rel=1e-9)


def test_6r_shoulder_distance_is_the_distance_to_the_curve():
    robot, _, sets = robot_and_sets("articulated-6r-spherical-wrist")
    a2, a3 = robot.parameters["a2"], robot.parameters["a3"]
    q2s = 0.9
    q3s = math.acos(-a2 * math.cos(q2s) / a3) - q2s  # a2 c2 + a3 c23 = 0: the wrist centre on z0
    for epsilon in (0.005, 0.02, 0.05):
        q = [0.3, q2s + epsilon, q3s, 0.5, 1.1, 0.2]
        near = sets.nearest(q)
        assert near["title"] == "shoulder singularity"
        # the joint-space distance from (q2, q3) to the curve, by a fine search along it
        t = np.linspace(q2s - 0.3, q2s + 0.3, 600001)
        curve_q3 = np.arccos(np.clip(-a2 * np.cos(t) / a3, -1, 1)) - t
        distance = float(np.min(np.hypot(t - q[1], curve_q3 - q[2])))
        assert near["distance"] == pytest.approx(math.degrees(distance), rel=0.01)


def test_units_follow_the_joint_types():
    robot, _, sets = robot_and_sets("stanford")
    q3_set = set_titled(sets, "q_{3}")
    assert q3_set.unit == "m"  # the boom's extension q3: prismatic only
    assert all(s.unit == "°" for s in sets.sets if s is not q3_set)
    q = list(generic("stanford"))
    q[2] = 0.31
    near = sets.nearest(q, within=1.0)
    assert near["distance_unit"] == "m"
    assert near["distance"] == pytest.approx(0.31)  # |q3| / 1, not converted to degrees
    assert near["factor_latex"] == q3_set.factor_latex
    mixed = SingularSets.from_derivation(robot, {"factors": [{"expr": "q3*sin(q2)", "latex": "q_{3} s_{2}"}],
                                                 "conditions": [{"latex": "", "description": "mixed"}]})
    assert mixed.sets[0].unit == ""
    assert mixed.sets[0].title == "singular configuration"


def test_a_factor_whose_parameter_has_no_value_is_left_out():
    robot = load_robot("planar-2r")
    sets = SingularSets.from_derivation(robot, {
        "factors": [{"expr": "sin(q2)", "latex": "s_{2}"}, {"expr": "k*cos(q1)", "latex": "k c_{1}"}, {"expr": "l1*l2", "latex": "l_1 l_2"}],
        "conditions": [{"latex": "", "description": "elbow singularity: stretched"}, {"latex": "", "description": "x"},
                       {"latex": "", "description": "y"}],
    })
    assert [s.factor_latex for s in sets.sets] == ["s_{2}"]
    assert sets.nearest([1.5, 0.01])["description"] == "stretched"
    # with a value for k the second factor is a set of its own
    sets = SingularSets.from_derivation(robot, {
        "factors": [{"expr": "sin(q2)", "latex": "s_{2}"}, {"expr": "k*cos(q1)", "latex": "k c_{1}"}],
        "conditions": [{"latex": "", "description": "elbow singularity: stretched"}, {"latex": "", "description": "x"}],
    }, parameters={"k": 2.0})
    near = sets.nearest([math.pi / 2 - 0.01, 1.0])
    assert near["factor_latex"] == "k c_{1}"
    assert near["distance"] == pytest.approx(math.degrees(math.tan(0.01)), rel=1e-9)


@pytest.mark.parametrize("length", [1.0, 0.25, 1000.0])
def test_a_prismatic_set_is_named_within_the_same_scaled_distance_at_any_length_scale(length):
    """Metres or millimetres: the prismatic coordinate enters as q3/L, so the set q3 = 0 is named when
    |q3| < 10° · L (in radians) and its distance is reported in metres either way."""
    robot, singularity, _ = robot_and_sets("stanford")
    sets = SingularSets.from_derivation(robot, singularity, length=length)
    q = list(generic("stanford"))
    for fraction, named in ((0.5, True), (1.5, False)):
        q[2] = fraction * WARNING_DISTANCE * length
        near = sets.nearest(q)
        found = near is not None and "q_{3}" in near["factor_latex"]
        assert found is named, (fraction, near)
        if named:
            assert near["distance_unit"] == "m"
            assert near["distance"] == pytest.approx(abs(q[2]))  # |q3| / |∂f/∂q3|, for f = q3
            assert near["severity"] == pytest.approx(1 - fraction)
