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
from dataclasses import dataclass

import sympy

from app.model.expressions import ExpressionError, parse_expression
from app.model.robot import Robot
from app.symbolic.notation import Notation, textbook_text
from app.symbolic.simplify import canonical_polynomial, textbook_form

TARGET = re.compile(
    r"^\s*(?:(?P<det>det)|(?P<V>V)|(?P<name>A\d|T0_\d|T|J|D|c|phi|tau)\s*\[\s*(?P<indices>\d+(?:\s*,\s*\d+)*)\s*\])\s*$"
)
SAMPLES = 24
MAX_REGROUPED_TERMS = 24  # a wrong answer's difference with more terms is shown expanded, not in textbook form
READ_BACK_LENGTH = 10_000_000  # dhlab's own results (a PUMA D entry is ~1,700 characters)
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


@dataclass(frozen=True)
class Target:
    """One checkable quantity: ``name`` (A, T, J, det, D, c, V, phi, tau), the frame of A_i / T0^k, 1-based indices."""

    name: str
    frame: int | None
    indices: tuple[int, ...]

    @property
    def kind(self) -> str:
        """Which derivation holds it: ``kinematics`` or ``dynamics``."""
        return "kinematics" if self.name in ("A", "T", "J", "det") else "dynamics"

    @property
    def part(self) -> str:
        """Which part of that derivation's staged answer holds it (docs/contract.md, 'Staged answers')."""
        return {"A": "kinematics", "T": "kinematics", "J": "kinematics", "det": "singularity", "D": "D",
                "c": "christoffel", "V": "phi", "phi": "phi"}.get(self.name, self.name)


def target_kind(target: str) -> str | None:
    """``kinematics`` or ``dynamics``: which derivation answers ``target`` (None when it is not a target at all).

    >>> target_kind("T0_3[1,4]"), target_kind("c[1,2,1]"), target_kind("Q[1]")
    ('kinematics', 'dynamics', None)
    """
    match = TARGET.match(target or "")
    if not match:
        return None
    name = match.group("name") or ""
    return "kinematics" if match.group("det") or name in ("T", "J") or name[:1] in ("A", "T") else "dynamics"


def parse_target(robot: Robot, target: str) -> Target:
    """The target named as in docs/contract.md (A3[2,4], T[1,1], T0_3[1,1], J[1,2], det, D[1,2], c[1,2,1], V, phi[1],
    tau[2]; 1-based indices), checked against the robot; CheckError says what is wrong."""
    match = TARGET.match(target or "")
    if not match:
        raise CheckError(f"unknown target {target!r}; use e.g. A3[2,4], T[1,1], T0_3[1,1], J[1,2], det, D[1,2], c[1,2,1], V, phi[1], tau[2]")
    n = robot.dof
    if match.group("det"):
        return Target("det", None, ())
    name = match.group("name") or "V"
    indices = tuple(int(i) for i in match.group("indices").split(",")) if match.group("indices") else ()
    if name in ("D", "c", "V", "phi", "tau") and not robot.has_dynamics:
        raise CheckError("this robot has no links (masses and inertias), so it has no dynamics to check")

    def entry(rows: int, cols: int) -> None:
        if len(indices) != 2 or not (1 <= indices[0] <= rows and 1 <= indices[1] <= cols):
            raise CheckError(f"{name} is {rows}×{cols}: give [row, column] with 1 ≤ row ≤ {rows}, 1 ≤ column ≤ {cols}")

    frame = None
    if name.startswith("A"):
        frame = int(name[1:])
        if not 1 <= frame <= n:
            raise CheckError(f"the robot has A1 … A{n}")
        entry(4, 4)
        return Target("A", frame, indices)
    if name == "T" or name.startswith("T0_"):
        frame = n if name == "T" else int(name[3:])
        if not 1 <= frame <= n:
            raise CheckError(f"the robot has T0_1 … T0_{n}")
        entry(4, 4)
        return Target("T", frame, indices)
    if name == "J":
        entry(6, n)
    elif name == "D":
        entry(n, n)
    elif name == "c":
        if len(indices) != 3 or not all(1 <= i <= n for i in indices):
            raise CheckError(f"c needs three indices [i,j,k], each from 1 to {n}")
    elif name != "V" and (len(indices) != 1 or not 1 <= indices[0] <= n):
        raise CheckError(f"{name} needs one index from 1 to {n}")
    return Target(name, frame, indices)


def missing_part(robot: Robot, target: str, derivation: Mapping) -> str | None:
    """Why a staged answer cannot give ``target``'s value: its part ended without it (over its budget); None when
    the part is there, still running, or the answer has no statuses.

    >>> from app.model import load_robot
    >>> answer = {"parts": [{"name": "singularity", "status": "unfinished", "unfinished": ["det J: over its budget of 20 s"]}]}
    >>> missing_part(load_robot("planar-2r"), "det", answer)
    'det J cannot be checked: the derivation did not reach it (det J: over its budget of 20 s)'
    """
    try:
        part = parse_target(robot, target).part
    except CheckError:
        return None
    entry = next((p for p in derivation.get("parts", []) if p.get("name") == part), None)
    if entry is None or entry.get("status") in ("complete", "running"):
        return None
    name = "det J" if part == "singularity" else target
    reason = "; ".join(entry.get("unfinished") or []) or entry.get("status")
    return f"{name} cannot be checked: the derivation did not reach it ({reason})"


def expected_text(robot: Robot, target: str, derivation: Mapping) -> str | None:
    """The value of ``target`` as printed in a /api/kinematics or /api/dynamics answer of ``robot`` (the one
    :meth:`Target.kind` names), or None when that answer does not hold it (T0_k for k < n) or the target is wrong.

    >>> from app.model import load_robot
    >>> from app.symbolic.derivation import derive_kinematics
    >>> robot = load_robot("planar-2r")
    >>> expected_text(robot, "T[1,4]", derive_kinematics(robot))
    'l1*cos(q1) + l2*cos(q1 + q2)'
    """
    try:
        t = parse_target(robot, target)
        status = next((p["status"] for p in derivation.get("parts", []) if p.get("name") == t.part), "complete")
        if status != "complete":  # a staged answer whose part has not arrived
            return None
        r, c = (t.indices[0] - 1, t.indices[1] - 1) if len(t.indices) == 2 else (0, 0)
        if t.name == "A":
            return derivation["A"][t.frame - 1]["entries"][r][c]
        if t.name == "T":
            return derivation["T"]["entries"][r][c] if t.frame == robot.dof else None
        if t.name in ("J", "D"):
            return derivation["jacobian" if t.name == "J" else "D"]["entries"][r][c]
        if t.name == "det":
            return derivation["singularity"]["expression"]["expr"]
        if t.name == "c":
            i, j, k = t.indices
            return next((s["expr"] for s in derivation["christoffel"] if (s["i"], s["j"], s["k"]) == (i, j, k)), "0")
        if t.name == "V":
            return derivation["V"]["expr"]
        return derivation[t.name][t.indices[0] - 1]["expr"]
    except (CheckError, KeyError, IndexError, TypeError):
        return None


def expected_value(robot: Robot, target: str) -> sympy.Expr:
    """dhlab's value of one quantity named as in docs/contract.md (:func:`parse_target`), derived here."""
    from app.symbolic import dynamics as dyn
    from app.symbolic.kinematics import chain_kinematics, forward_kinematics, geometric_jacobian, link_transforms
    from app.symbolic.singularity import jacobian_singularity

    t = parse_target(robot, target)
    if t.name == "det":
        return jacobian_singularity(robot).determinant
    at = (t.indices[0] - 1, t.indices[1] - 1) if len(t.indices) == 2 else None
    if t.name == "A":
        return link_transforms(robot)[t.frame - 1][at]
    if t.name == "T":
        return forward_kinematics(robot)[t.frame - 1][at]
    if t.name == "J":
        return geometric_jacobian(robot, chain_kinematics(robot))[at]
    q = robot.joint_variables
    bodies = dyn.body_jacobians(robot)
    D = dyn.inertia_matrix(robot, bodies)
    if t.name == "D":
        return D[at]
    if t.name == "c":
        return dyn.christoffel_symbols(D, q)[t.indices]
    V = dyn.potential_energy(robot, bodies)
    if t.name == "V":
        return V
    phi = dyn.gravity_vector(V, q)
    if t.name == "phi":
        return phi[t.indices[0] - 1]
    C = dyn.coriolis_matrix(dyn.christoffel_symbols(D, q), dyn.velocity_symbols(q))
    return dyn.joint_torques(D, C, phi, dyn.velocity_symbols(q), dyn.acceleration_symbols(q))[t.indices[0] - 1]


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
    text = lambda e: textbook_text(e, q, robot.numbers)  # noqa: E731
    if expected == 0:
        return f"the right value is 0; yours is {text(answer)}"
    if answer == 0:  # not "off by a factor of 0"
        names = sorted(s.name for s in expected.free_symbols)
        if not names:
            return f"yours is 0; the right value is {text(expected)}"
        return f"yours is 0, but this entry is not: it depends on {', '.join(names)}"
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


def check_answer(robot: Robot, target: str, answer_text: str, cached_expected: str | None = None) -> dict:
    """The /api/check answer: correct, expected, answer, difference, counterexample, hint.

    ``cached_expected`` is dhlab's value of the target as printed in a cached
    derivation (:func:`expected_text`); it is read back with the whitelisting
    parser instead of deriving the value again.  Without it the value is derived
    (:func:`expected_value`).
    """
    if cached_expected is None:
        expected = sympy.sympify(expected_value(robot, target))
    else:
        parse_target(robot, target)  # the same errors for a wrong target either way
        expected = parse_expression(cached_expected, max_length=READ_BACK_LENGTH)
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
    notation = Notation.of(robot)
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
    if correct:
        simplified = sympy.Integer(0)
    elif len(sympy.Add.make_args(difference)) > MAX_REGROUPED_TERMS:
        simplified = difference  # regrouping (TR10i) is quadratic in the terms: 10 s for a PUMA d11; shown expanded
    else:
        simplified = textbook_form(difference)
    return {
        "correct": correct,
        "expected": notation.expression(expected),
        "answer": notation.expression(answer),
        "difference": notation.expression(simplified),
        "counterexample": counterexample,
        "hint": "correct" if correct else _hint(robot, expected, answer, simplified),
    }
