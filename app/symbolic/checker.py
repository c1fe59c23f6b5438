"""The answer checker: is a student's entry equal to dhlab's, and if not, where does it differ?

Equality is decided symbolically where cheap (the canonical polynomial of the
difference, reduced modulo s² + c² = 1, is zero) and always confirmed
numerically at random configurations within the joint limits and random
positive parameter values (an identity must hold for every value).

>>> from app.model import load_robot
>>> robot = load_robot("planar-2r")
>>> check_answer(robot, "T[1,4]", "l1*c1 + l2*c12")["correct"]
True
>>> check_answer(robot, "T[1,4]", "l1*c1 - l2*c12")["hint"]
'the term l2*c12 has the wrong sign'
"""

from __future__ import annotations

import random
import re
from collections.abc import Mapping

import sympy

from app.model.expressions import ExpressionError, parse_expression
from app.model.robot import Robot
from app.symbolic.notation import Notation, textbook_text
from app.symbolic.simplify import canonical_polynomial, textbook_form

TARGET = re.compile(
    r"^\s*(?:(?P<det>det)|(?P<V>V)|(?P<name>A\d|T0_\d|T|J|D|c|phi|tau)\s*\[\s*(?P<indices>\d+(?:\s*,\s*\d+)*)\s*\])\s*$"
)
SAMPLES = 24
TOLERANCE = 1e-8


class CheckError(ValueError):
    """A target or answer that cannot be checked; the message says why."""


class _Shorthand(Mapping):
    """Textbook names in an answer: c1 = cos q1, s23 = sin(q2 + q3), c234 = cos(q2 + q3 + q4)."""

    def __init__(self, joint_variables: list[sympy.Symbol], robot_names: set[str]):
        self.variables = joint_variables
        self.robot_names = robot_names  # a robot symbol named c1 stays that symbol

    def __getitem__(self, name: str) -> sympy.Expr:
        match = re.fullmatch(r"([cs])(\d+)", name)
        if not match or len(self.variables) >= 10 or name in self.robot_names:
            raise KeyError(name)
        digits = [int(d) for d in match.group(2)]
        if any(d < 1 or d > len(self.variables) for d in digits) or len(set(digits)) != len(digits):
            raise KeyError(name)
        angle = sum((self.variables[d - 1] for d in digits), sympy.Integer(0))
        return sympy.cos(angle) if match.group(1) == "c" else sympy.sin(angle)

    def __contains__(self, name: object) -> bool:
        try:
            self[name]  # type: ignore[index]
        except KeyError:
            return False
        return True

    def __iter__(self):
        return iter(())

    def __len__(self) -> int:
        return 0


def parse_answer(robot: Robot, answer: str) -> sympy.Expr:
    """The student's answer in the expression language plus textbook shorthand (c1, s23, q1_dot)."""
    return parse_expression(answer, names=_Shorthand(robot.joint_variables, {s.name for s in robot.symbols()}))


def expected_value(robot: Robot, target: str) -> sympy.Expr:
    """dhlab's value of one quantity named as in CONTRACT.md: A3[2,4], T[1,1], T0_3[1,1], J[1,2], det, D[1,2],
    c[1,2,1], V, phi[1], tau[2] (1-based indices)."""
    from app.symbolic import dynamics as dyn
    from app.symbolic.kinematics import chain_kinematics, forward_kinematics, geometric_jacobian, link_transforms
    from app.symbolic.singularity import jacobian_singularity

    match = TARGET.match(target or "")
    if not match:
        raise CheckError(f"unknown target {target!r}; use e.g. A3[2,4], T[1,1], T0_3[1,1], J[1,2], det, D[1,2], c[1,2,1], V, phi[1], tau[2]")
    n = robot.dof
    if match.group("det"):
        return jacobian_singularity(robot).determinant
    name = match.group("name") or "V"
    indices = [int(i) for i in match.group("indices").split(",")] if match.group("indices") else []
    if name in ("D", "c", "V", "phi", "tau") and not robot.has_dynamics:
        raise CheckError("this robot has no links (masses and inertias), so it has no dynamics to check")

    def entry(matrix: sympy.Matrix, rows: int, cols: int) -> sympy.Expr:
        if len(indices) != 2 or not (1 <= indices[0] <= rows and 1 <= indices[1] <= cols):
            raise CheckError(f"{name} is {rows}×{cols}: give [row, column] with 1 ≤ row ≤ {rows}, 1 ≤ column ≤ {cols}")
        return matrix[indices[0] - 1, indices[1] - 1]

    if name.startswith("A"):
        i = int(name[1:])
        if not 1 <= i <= n:
            raise CheckError(f"the robot has A1 … A{n}")
        return entry(link_transforms(robot)[i - 1], 4, 4)
    if name == "T" or name.startswith("T0_"):
        k = n if name == "T" else int(name[3:])
        if not 1 <= k <= n:
            raise CheckError(f"the robot has T0_1 … T0_{n}")
        return entry(forward_kinematics(robot)[k - 1], 4, 4)
    if name == "J":
        return entry(geometric_jacobian(robot, chain_kinematics(robot)), 6, n)
    bodies = dyn.body_jacobians(robot)
    D = dyn.inertia_matrix(robot, bodies)
    if name == "D":
        return entry(D, n, n)
    if name == "c":
        if len(indices) != 3 or not all(1 <= i <= n for i in indices):
            raise CheckError(f"c needs three indices [i,j,k], each from 1 to {n}")
        return dyn.christoffel_symbols(D, robot.joint_variables)[tuple(indices)]
    V = dyn.potential_energy(robot, bodies)
    if name == "V":
        return V
    if len(indices) != 1 or not 1 <= indices[0] <= n:
        raise CheckError(f"{name} needs one index from 1 to {n}")
    phi = dyn.gravity_vector(V, robot.joint_variables)
    if name == "phi":
        return phi[indices[0] - 1]
    q = robot.joint_variables
    C = dyn.coriolis_matrix(dyn.christoffel_symbols(D, q), dyn.velocity_symbols(q))
    return dyn.joint_torques(D, C, phi, dyn.velocity_symbols(q), dyn.acceleration_symbols(q))[indices[0] - 1]


def _samples(robot: Robot, symbols: set[sympy.Symbol], count: int, use_robot_values: bool) -> list[dict]:
    rng = random.Random(20261214)
    joints = {j.variable: j.limits for j in robot.joints}
    points = []
    for _ in range(count):
        point = {}
        for s in sorted(symbols, key=lambda symbol: symbol.name):  # same points in every process
            if s in joints:
                point[s] = rng.uniform(*joints[s])
            elif use_robot_values and s.name in robot.parameters:
                point[s] = robot.parameters[s.name]
            else:
                point[s] = rng.uniform(0.5, 2.0)
        points.append(point)
    return points


def _value(expr: sympy.Expr, point: dict) -> float | None:
    try:
        value = complex(sympy.sympify(sympy.sympify(expr).xreplace(point)).evalf())
    except (TypeError, ValueError, ZeroDivisionError):
        return None
    return value.real if abs(value.imag) < 1e-12 else None


def _differs(a: float | None, b: float | None) -> bool:
    if a is None or b is None:
        return a is not b
    return abs(a - b) > TOLERANCE * (1 + abs(a) + abs(b))


def _constant_ratio(robot: Robot, expected: sympy.Expr, answer: sympy.Expr) -> sympy.Expr | None:
    """answer / expected when it is the same number at every sample point (cheap: no simplify of big ratios)."""
    ratios = []
    for point in _samples(robot, expected.free_symbols | answer.free_symbols, 6, use_robot_values=False):
        e, a = _value(expected, point), _value(answer, point)
        if e is None or a is None or abs(e) < 1e-9:
            continue
        ratios.append(a / e)
    if len(ratios) < 3 or max(ratios) - min(ratios) > 1e-9 * (1 + abs(ratios[0])) or abs(ratios[0] - 1) < 1e-9:
        return None
    return sympy.nsimplify(ratios[0], rational=True, tolerance=1e-9)


def _hint(robot: Robot, expected: sympy.Expr, answer: sympy.Expr, difference: sympy.Expr) -> str:
    q = robot.joint_variables
    text = lambda e: textbook_text(e, q)  # noqa: E731
    if expected == 0:
        return f"the right value is 0; yours is {text(answer)}"
    if canonical_polynomial(expected + answer) == 0:
        return "the sign is flipped: your answer is the negative of the right one"
    ratio = _constant_ratio(robot, expected, answer)
    if ratio is not None:
        return f"off by a factor of {text(ratio)}"
    swapped = answer.xreplace({**{sympy.cos(a.args[0]): sympy.sin(a.args[0]) for a in answer.atoms(sympy.cos)},
                                **{sympy.sin(a.args[0]): sympy.cos(a.args[0]) for a in answer.atoms(sympy.sin)}})
    if canonical_polynomial(swapped - expected) == 0:
        return "sines and cosines are swapped"
    expected_angles = {f.args[0] for f in expected.atoms(sympy.cos, sympy.sin)}
    answer_angles = {f.args[0] for f in answer.atoms(sympy.cos, sympy.sin)}
    missing = expected_angles - answer_angles
    extra = answer_angles - expected_angles
    if missing and extra:
        names = lambda angles: ", ".join(sorted(f"θ = {a}" for a in angles))  # noqa: E731
        return f"check the angle sums: the right answer has {names(missing)} where yours has {names(extra)}"
    expected_terms = set(sympy.Add.make_args(sympy.expand(expected)))
    answer_terms = set(sympy.Add.make_args(sympy.expand(answer)))
    only_expected, only_answer = expected_terms - answer_terms, answer_terms - expected_terms
    if len(only_expected) == 1 and len(only_answer) == 1:
        right, wrong = only_expected.pop(), only_answer.pop()
        if wrong == -right:
            return f"the term {text(right)} has the wrong sign"
        right_factors, wrong_factors = set(sympy.Mul.make_args(right)), set(sympy.Mul.make_args(wrong))
        missing, extra = right_factors - wrong_factors, wrong_factors - right_factors
        if missing and extra and right_factors & wrong_factors and len(missing) + len(extra) <= 4:
            return (f"one term is wrong: you wrote {text(sympy.Mul(*extra))} where the right term {text(right)} "
                    f"has {text(sympy.Mul(*missing))}")
        return f"one term is wrong: {text(wrong)} should be {text(right)}"
    if only_expected and not only_answer:
        return f"a term is missing: {text(sympy.Add(*only_expected))}"
    if only_answer and not only_expected:
        return f"a term should not be there: {text(sympy.Add(*only_answer))}"
    terms = sympy.Add.make_args(sympy.expand(difference))
    if len(terms) <= 2:
        return f"a term has the wrong sign or is missing: the difference is {text(difference)}"
    return "the answer differs from the right one; compare term by term"


def check_answer(robot: Robot, target: str, answer_text: str) -> dict:
    """The /api/check answer: correct, expected, answer, difference, counterexample, hint."""
    expected = sympy.sympify(expected_value(robot, target))
    try:
        answer = parse_answer(robot, answer_text)
    except ExpressionError as error:
        raise CheckError(f"the answer cannot be read: {error}") from None
    from app.symbolic.dynamics import acceleration_symbols, velocity_symbols

    q = robot.joint_variables
    known = robot.symbols() | set(q) | set(velocity_symbols(q)) | set(acceleration_symbols(q))
    unknown = sorted(s.name for s in answer.free_symbols - known)
    if unknown:
        raise CheckError(f"unknown name{'s' if len(unknown) > 1 else ''} {', '.join(unknown)} in the answer; "
                         f"this robot's symbols are {', '.join(sorted(s.name for s in known))} (and c1, s23, … for cos/sin)")
    notation = Notation(robot.joint_variables)
    difference = sympy.expand(answer - expected)
    symbols = expected.free_symbols | answer.free_symbols
    proved = canonical_polynomial(difference)
    counterexample = None
    if proved != 0:
        for point in _samples(robot, symbols, SAMPLES, use_robot_values=False):
            e, a = _value(expected, point), _value(answer, point)
            if e is None or a is None:
                continue  # outside the domain of sqrt/acos here: try another point
            if _differs(e, a):
                shown = _samples(robot, symbols, 1, use_robot_values=True)[0]
                shown.update({s: point[s] for s in point if s in robot.joint_variables})
                e_shown, a_shown = _value(expected, shown), _value(answer, shown)
                if e_shown is None or a_shown is None or not _differs(e_shown, a_shown):
                    shown = point
                    e_shown, a_shown = e, a
                counterexample = {
                    "q": {s.name: float(shown[s]) for s in robot.joint_variables if s in shown},
                    "parameters": {s.name: float(v) for s, v in sorted(shown.items(), key=lambda item: item[0].name) if s not in robot.joint_variables},
                    "expected": e_shown,
                    "answer": a_shown,
                }
                break
    correct = counterexample is None
    simplified = sympy.Integer(0) if correct else textbook_form(difference)
    return {
        "correct": correct,
        "expected": notation.expression(expected),
        "answer": notation.expression(answer),
        "difference": notation.expression(simplified),
        "counterexample": counterexample,
        "hint": "correct" if correct else _hint(robot, expected, answer, simplified),
    }
