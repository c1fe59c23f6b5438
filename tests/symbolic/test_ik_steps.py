"""The inverse kinematics as steps (app.symbolic.ik_steps): the symbolic pieces against Spong's closed forms and
against numbers from an independent forward kinematics (tests/numeric/numeric_support.Reference)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy

from app.model import load_robot
from app.symbolic.derivation import derive_kinematics
from app.symbolic.ik_steps import (
    arm_coefficients,
    inverse_kinematics_steps,
    lift_equation,
    planar_coefficients,
)
from tests.numeric.numeric_support import Reference

ARMS = ["articulated-6r-spherical-wrist", "puma560", "abb-irb120", "stanford"]


def test_the_articulated_arm_gives_spongs_formulas():
    robot = load_robot("articulated-6r-spherical-wrist")
    parts = arm_coefficients(robot)
    a2, a3, d6 = sympy.symbols("a2 a3 d6", real=True)
    xc, yc = sympy.symbols("x_c y_c", real=True)
    assert list(parts["centre in tool"]) == [0, 0, -d6]  # o_c = o − d6 R k (Spong eq. 4.8)
    assert parts["law of cosines"] == (a2**2 + a3**2, 2 * a2 * a3, 0)  # D = (r² + s² − a2² − a3²) / (2 a2 a3) = c3
    assert parts["shoulder"] == (-yc, xc, 0)  # x_c s1 − y_c c1 = 0: θ1 = atan2(y_c, x_c) or + π
    latex = " ".join(step["latex"] for step in inverse_kinematics_steps(robot))
    assert "D = \\frac" in latex and "2 a_{2} a_{3}" in latex and "o_{x} - d_{6} r_{13}" in latex


def test_the_puma_law_of_cosines_has_its_offsets():
    # r² = K + A c3 + B s3 with K = a2² + a3² + d4², A = 2 a2 a3, B = ∓2 a2 d4 (Craig §4.7, the PUMA's a3 and d4)
    K, A, B = (float(x) for x in arm_coefficients(load_robot("puma560"))["law of cosines"])
    a2, a3, d4 = 0.4318, 0.0203, 0.4318
    assert K == pytest.approx(a2**2 + a3**2 + d4**2, abs=1e-12)
    assert A == pytest.approx(2 * a2 * a3, abs=1e-12) and abs(B) == pytest.approx(2 * a2 * d4, abs=1e-12)


@pytest.mark.parametrize("name", ARMS)
def test_every_symbolic_piece_holds_at_the_numbers_of_an_independent_forward_kinematics(name):
    robot = load_robot(name)
    reference = Reference(robot)
    parts = arm_coefficients(robot)
    values = {sympy.Symbol(k, real=True): v for k, v in robot.parameters.items()}
    xc, yc, zc = sympy.symbols("x_c y_c z_c", real=True)
    theta = sympy.symbols("theta_1:7", real=True)
    q_symbols = robot.joint_variables
    rng = np.random.default_rng(4)
    for _ in range(5):
        q = rng.uniform(-1.2, 1.2, 6)
        T = reference.frames(q)[-1]
        c = np.array([float(x.xreplace(values)) for x in parts["centre in tool"]])
        centre = T[:3, :3] @ c + T[:3, 3]
        # the DH angles of this robot at q (θ2 = q2 − π/2 for the IRB 120)
        dh = [float((j.row.theta if j.type == "R" else j.row.d).xreplace(values).xreplace(dict(zip(q_symbols, q)))) for j in robot.joints]
        at = {xc: centre[0], yc: centre[1], zc: centre[2], **values}
        for i, symbol in enumerate(q_symbols):
            at[symbol] = dh[i]
            at[theta[i]] = dh[i]
        A, B, C = (float(sympy.sympify(x).xreplace(at)) for x in parts["shoulder"])
        assert A * math.cos(dh[0]) + B * math.sin(dh[0]) == pytest.approx(C, abs=1e-12)
        # the wrist centre's distance from axis 2, squared, from the reference frames: axis 2 is z of frame 1 (standard DH)
        frame1 = reference.frames(q)[0]
        d = centre - frame1[:3, 3]
        r2 = float(d @ d - (d @ frame1[:3, 2]) ** 2)
        if "boom" in parts:  # a d3² + b d3 + c = r², d3 = q3
            a, b, c0 = (float(sympy.sympify(x).xreplace(at)) for x in parts["boom"])
            d3 = float(robot.joints[2].row.d.xreplace(values).xreplace(dict(zip(q_symbols, q))))
            assert a * d3**2 + b * d3 + c0 == pytest.approx(r2, abs=1e-12)
        else:
            K, A3, B3 = (float(sympy.sympify(x).xreplace(at)) for x in parts["law of cosines"])
            assert K + A3 * math.cos(dh[2]) + B3 * math.sin(dh[2]) == pytest.approx(r2, abs=1e-12)
        plane = [float(x.xreplace(at)) for x in parts["plane"]]
        forearm = [float(x.xreplace(at)) for x in parts["forearm"]]
        theta2 = math.atan2(plane[1], plane[0]) - math.atan2(forearm[1], forearm[0])
        assert math.remainder(theta2 - dh[1], 2 * math.pi) == pytest.approx(0.0, abs=1e-12)


def test_arms_without_written_steps_say_how_they_are_solved():
    assert inverse_kinematics_steps(load_robot("ur5e"))[0]["title"] == "The wrist point on axis 6"
    assert "No closed form" in inverse_kinematics_steps(load_robot("panda"))[0]["latex"]


def test_the_planar_arms_give_spongs_two_link_solution():
    l1, l2, l3 = sympy.symbols("l1 l2 l3", real=True)
    q2 = sympy.Symbol("q2", real=True)
    parts = planar_coefficients(load_robot("planar-2r"))
    assert parts["law of cosines"] == (l1**2 + l2**2, 2 * l1 * l2, 0)  # D = (x² + y² − l1² − l2²) / (2 l1 l2)
    assert sympy.simplify(parts["link"] - sympy.Matrix([l1 + l2 * sympy.cos(q2), l2 * sympy.sin(q2), 0])) == sympy.zeros(3, 1)
    assert list(planar_coefficients(load_robot("planar-3r"))["point in tool"]) == [-l3, 0, 0]  # x_w = x − l3 cos φ
    titles = [s["title"] for s in inverse_kinematics_steps(load_robot("planar-2r-remote"))]
    assert titles[-1] == "Joint variables"  # θ2 = q2 − q1


def test_the_scara_is_the_two_link_solution_with_its_lift_from_the_height():
    """The library SCARA (modified DH, α2 = π: z3 and the quill point down from the height d1, the tool on axis 4):
    D = (x² + y² − l1² − l2²)/(2 l1 l2), q3 = d1 − o_z, and θ4 = θ1 + θ2 − φ (φ = atan2(r21, r11), the tool's turn)."""
    robot = load_robot("scara")
    l1, l2, d1, oz = sympy.symbols("l1 l2 d1 o_z", real=True)
    parts = planar_coefficients(robot)
    assert parts["law of cosines"] == (l1**2 + l2**2, 2 * l1 * l2, 0)
    assert list(parts["point in tool"]) == [0, 0, 0]
    symbol, value = lift_equation(robot)
    assert symbol == robot.joint_variables[2] and sympy.expand(value - (d1 - oz)) == 0
    steps = {step["title"]: step["latex"] for step in inverse_kinematics_steps(robot)}
    assert list(steps)[:2] == ["The wrist point (axis 4)", "Elbow: θ2 by the law of cosines"]
    assert "\\theta_4 = \\operatorname{atan2}\\left(r_{11} s_{12} - r_{21} c_{12}, r_{11} c_{12} + r_{21} s_{12}\\right)" in steps[
        "θ4: the rest of the rotation about z"]
    reference = Reference(robot)
    for q in ([0.5, -0.7, 0.1, 0.2], [-1.2, 1.9, 0.17, -2.5]):
        T = reference.frames(np.array(q))[-1]
        assert float(value.xreplace({d1: robot.parameters["d1"], oz: T[2, 3]})) == pytest.approx(q[2], abs=1e-12)


def test_the_cartesian_arm_reads_each_slide_off_one_coordinate():
    # the spec: d1 moves along z0, d2 along y0, d3 along x0
    steps = inverse_kinematics_steps(load_robot("cartesian-3p"))
    assert steps[-1]["title"] == "The joint values: one solution"
    assert steps[-1]["latex"].startswith("d_{1} = o_{z},\\quad d_{2} = o_{y},\\quad d_{3} = o_{x}")


def test_the_stanford_boom_is_d3_squared_equal_to_r_squared():
    d2 = sympy.Symbol("d2", real=True)
    xc, yc = sympy.symbols("x_c y_c", real=True)
    parts = arm_coefficients(load_robot("stanford"))
    assert parts["boom"] == (1, 0, 0)  # d3 = ±√(r² + s²) (Spong §4.4)
    assert parts["shoulder"] == (yc, -xc, d2)  # the shoulder offset d2: y_c c1 − x_c s1 = d2


@pytest.mark.parametrize("name", ["ur5e", "ur20"])
def test_the_ur_steps_hold_at_the_numbers_of_an_independent_forward_kinematics(name):
    from app.symbolic.ik_steps import parallel_axes_coefficients

    robot = load_robot(name)
    reference = Reference(robot)
    parts = parallel_axes_coefficients(robot)
    q_symbols = robot.joint_variables  # UR tables drive θ_i = q_i
    r = {sympy.Symbol(f"r_{i + 1}{j + 1}", real=True): (i, j) for i in range(3) for j in range(3)}
    o = sympy.symbols("o_x o_y o_z", real=True)
    xw, yw, zw = sympy.symbols("x_w y_w z_w", real=True)
    rng = np.random.default_rng(5)
    for _ in range(4):
        q = rng.uniform(-2.5, 2.5, 6)
        T = reference.frames(q)[-1]
        w = T[:3, :3] @ np.array([float(x) for x in parts["wrist point in tool"]]) + T[:3, 3]
        at = {**{s: T[i, j] for s, (i, j) in r.items()}, **dict(zip(o, T[:3, 3])), xw: w[0], yw: w[1], zw: w[2],
              **dict(zip(q_symbols, q))}

        def number(expr, at=at):
            return float(sympy.sympify(expr).xreplace(at))

        A, B, C = map(number, parts["shoulder"])
        assert A * math.cos(q[0]) + B * math.sin(q[0]) == pytest.approx(C, abs=1e-12)
        A5, B5, C5 = map(number, parts["wrist"])
        assert A5 * math.cos(q[4]) + B5 * math.sin(q[4]) == pytest.approx(C5, abs=1e-12)
        m, a = parts["theta6"]
        theta6 = math.atan2(number(m[1]), number(m[0])) - math.atan2(number(a[1]), number(a[0]))
        assert math.remainder(theta6 - q[5], 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
        x4, y4 = number(parts["axis 4 point"][0]), number(parts["axis 4 point"][1])
        K, A3, B3 = map(number, parts["law of cosines"])
        assert K + A3 * math.cos(q[2]) + B3 * math.sin(q[2]) == pytest.approx(x4**2 + y4**2, abs=1e-12)
        u = parts["forearm"]
        theta2 = math.atan2(y4, x4) - math.atan2(number(u[1]), number(u[0]))
        assert math.remainder(theta2 - q[1], 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(("name", "expected"), [
    ("puma560", {"Shoulder: θ1": "shoulder singularity", "Elbow: θ3": "elbow singularity", "θ5, θ4, θ6": "wrist singularity"}),
    ("ur5e", {"Shoulder: θ1": "shoulder singularity", "θ6:": "wrist singularity", "Elbow: θ3": "elbow singularity"}),
    ("stanford", {"Shoulder: θ1": "singular configuration}\\; s_{2} = 0", "Boom: d3": "singular configuration}\\; q_{3} = 0",
                  "θ5, θ4, θ6": "wrist singularity}\\; s_{5} = 0"}),
    ("articulated-6r-spherical-wrist", {"Shoulder: θ1": "shoulder singularity}\\; a_{2} c_{2} + a_{3} c_{23} = 0",
                                        "Elbow: θ3": "elbow singularity}\\; s_{3} = 0", "θ5, θ4, θ6": "wrist singularity"}),
    ("planar-2r", {"Elbow: θ2": "elbow singularity}\\; s_{2} = 0"}),
    ("planar-3r", {"Elbow: θ2": "elbow singularity}\\; s_{2} = 0"}),
    ("scara", {"Elbow: θ2": "elbow singularity}\\; s_{2} = 0"}),
])
def test_each_degenerate_case_names_the_singular_set_of_the_kinematics_derivation(name, expected):
    robot = load_robot(name)
    steps = inverse_kinematics_steps(robot, derive_kinematics(robot)["singularity"])
    for title, words in expected.items():
        latex = next(step["latex"] for step in steps if step["title"].startswith(title))
        assert "\\text{this is the }\\text{" + words in latex and "found in the kinematics derivation" in latex, latex
    unknown = inverse_kinematics_steps(robot, None, "the derivation did not finish within 20 s")
    latex = next(step["latex"] for step in unknown if step["title"].startswith(next(iter(expected))))
    assert "is not known: the derivation did not finish within 20 s" in latex and "this is the" not in latex
