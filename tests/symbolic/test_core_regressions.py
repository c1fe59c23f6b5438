"""Minimal reproductions of core bugs found while writing tests/symbolic.

Fixed bugs stay here as regression tests. A bug still open is marked
``xfail(strict=True)``: when the core is fixed the test XPASSes, which fails the
run, and the marker must be removed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy

from app.model import load_robot, robot_from_spec
from app.model.expressions import ExpressionError, parse_expression
from app.symbolic.derivation import derive_dynamics, derive_kinematics
from app.symbolic.dynamics import inertia_matrix

from .support import SpecReference, numeric, real

ZERO_INERTIA = [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "0"]]


def _two_link(theta1: str = "q1", alpha1: str = "0", com2=("0", "0", "0")) -> dict:
    return {
        "joints": [{"type": "R", "a": "1", "alpha": alpha1, "theta": theta1}, {"type": "R", "a": "1"}],
        "links": [{"mass": "1", "com": ["0", "0", "0"], "inertia": ZERO_INERTIA},
                  {"mass": "1", "com": list(com2), "inertia": ZERO_INERTIA}],
        "parameters": {"m": 2.0, "k": 3.0},
    }


@pytest.mark.parametrize("theta1,alpha1", [("q1 + 0.3", "0"), ("q1 + pi/6", "0"), ("q1", "0.3"), ("q1 - 2", "pi/4")])
def test_dynamics_with_a_constant_angle_that_is_not_a_multiple_of_half_pi(theta1, alpha1):
    """A DH offset θ = q1 + 0.3 or a twist α = 0.3 is an ordinary robot (most real arms have one).
    Was: inertia_matrix / derive_dynamics raised ValueError ('not a polynomial in cos/sin ...')."""
    spec = _two_link(theta1, alpha1)
    robot = robot_from_spec(spec)
    D = numeric(sympy.Matrix(inertia_matrix(robot)), robot.joint_variables)
    q = np.array([0.4, -1.1])
    assert np.allclose(D(*q), SpecReference(spec).inertia(q), atol=1e-7)


def test_dynamics_with_a_parameter_in_a_denominator():
    """E.g. the balanced five-bar, lc4 written as m3*lc3*l2/(m4*l1); minimal: com x = m/k.
    Was: ValueError, the polynomial ring was QQ[params]."""
    spec = _two_link(com2=("m/k", "0", "0"))
    robot = robot_from_spec(spec)
    result = derive_dynamics(robot)
    m, k = real("m"), real("k")
    d22 = parse_expression(result["D"]["entries"][1][1])
    assert sympy.simplify(d22 - (1 + m / k) ** 2) == 0


def test_factored_determinant_step_keeps_multiplicities():
    """Was: Stanford det = q3² s2 s5 shown in the 'Factored' step as s2 · q3 · s5."""
    result = derive_kinematics(load_robot("stanford"))
    assert parse_expression(result["singularity"]["expression"]["expr"]) == real("q3") ** 2 * sympy.sin(real("q2")) * sympy.sin(real("q5"))
    factored = next(s["latex"] for s in result["steps"] if s["title"] == "Factored")
    assert "q_{3}^{2}" in factored, factored


@pytest.mark.parametrize("op", ["+", "*"])
def test_parser_accepts_a_flat_sum_of_many_terms(op):
    """Was: 'x+x+...+x' (45 terms, 89 characters, no parentheses) refused as 'nested more than 40 levels
    deep', which also made the Stanford arm's derived C and tau entries unparseable by parse_expression
    (the contract promises that any client can parse entries back)."""
    text = op.join(["x"] * 45)
    x = real("x")
    assert parse_expression(text) == (45 * x if op == "+" else x**45)


def test_parser_depth_cap_still_refuses_real_nesting():
    """Whatever the fix, deep parentheses must still be refused (guards the fix of the test above)."""
    with pytest.raises(ExpressionError):
        parse_expression("(" * 60 + "x" + ")" * 60)
    with pytest.raises(ExpressionError):
        parse_expression("sin(" * 45 + "x" + ")" * 45)
    assert math.isclose(float(parse_expression("+".join(["1"] * 20))), 20.0)


@pytest.mark.parametrize("theta1,alpha1", [("q1 + 0.3", "0"), ("q1", "0.3")])
def test_constant_angles_are_reduced_by_pythagoras(theta1, alpha1):
    """Two unit links, unit point masses at the frame origins: with θ1 = q1 + 0.3, D is the planar 2R's
    [[3 + 2c2, 1 + c2], [1 + c2, 1]] exactly; with α1 = 0.3, d22 = 1 (o2 is 1 from the z1 axis)."""
    D = inertia_matrix(robot_from_spec(_two_link(theta1, alpha1)))
    c2 = sympy.cos(real("q2"))
    if alpha1 == "0":
        assert D == sympy.Matrix([[3 + 2 * c2, 1 + c2], [1 + c2, 1]])
    else:
        assert D[1, 1] == 1
    # reduced by Pythagoras like the joint angles: sin of a constant appears at most to the first power
    constants = [f for f in sympy.Matrix(D).atoms(sympy.sin) if not f.free_symbols]
    squares = [p for p in sympy.Matrix(D).atoms(sympy.Pow) if p.base in constants and p.exp >= 2]
    assert not squares, f"unreduced {squares} in {D}"
    assert sum(sympy.count_ops(entry) for entry in D) < 40, D


@pytest.mark.parametrize("cells", [
    [("0.426", "pi/3", "0.29", "q1"), ("-0.091", "-pi/2", "q2 - 0.238", "pi/2"), ("0.496", "pi/4", "-0.402", "q3 + pi/2")],
    [("l1", "pi/6", "d1", "q1"), ("sqrt(l2 + 1)", "0", "0", "q2 - q1"), ("0", "pi/2", "q3", "0")],
    [("l1", "pi/6", "d1", "q1"), ("Abs(q1)", "0", "0", "q2 - q1"), ("0", "pi/2", "q3", "0")],
])
def test_the_position_jacobian_is_sympys_own_derivative(cells):
    """J_v is differentiated by symengine for speed; it must be exactly the expression sympy's diff gives (the
    derivation's steps and the checker read it), with the symbols' assumptions, for every function a cell may use."""
    from app.symbolic.kinematics import chain_kinematics, partial_derivatives

    joints = [{"type": "P" if "q" in d else "R", "q": f"q{i}", "a": a, "alpha": alpha, "d": d, "theta": theta}
              for i, (a, alpha, d, theta) in enumerate(cells, start=1)]
    robot = load_robot({"name": "t", "convention": "standard", "joints": joints})
    o = chain_kinematics(robot).frames[-1][:3, 3]
    ours = partial_derivatives(o, robot.joint_variables)
    assert ours == o.jacobian(robot.joint_variables)
    assert all(s.is_real for e in ours for s in e.free_symbols)
