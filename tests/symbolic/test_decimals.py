"""Numbers as the student typed them (issue 18): a table typed with decimals prints exact decimals in every
derivation, one typed with fractions (or symbols only) keeps fractions, a number typed as a fraction stays one, the
text forms read back exactly, factors and conditions keep the user's scale, and the checker takes decimals.

Every check on printed numbers here is written independently of the printer: how a table was typed is read from
its raw text (:func:`typed_numbers`), decimal literals are read with Python's ``decimal``/``fractions``, fractions
are found in the LaTeX by brace matching, and the PUMA's expected
strings are the issue's (its published table: a2 = 0.4318, a3 = 0.0203, d3 = 0.15005, d4 = 0.4318).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from decimal import Decimal
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
import sympy
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.model import load_robot
from app.model.expressions import parse_expression
from app.model.spec import builtin_robot_ids
from app.symbolic import dynamics as dyn
from app.symbolic.checker import check_answer, parse_answer
from app.symbolic.derivation import derive_kinematics
from app.symbolic.kinematics import chain_kinematics, geometric_jacobian, link_transforms
from app.symbolic.notation import Notation, decimal_text, expression_text, textbook_text
from app.symbolic.simplify import sum_of_angles
from app.symbolic.singularity import jacobian_singularity
from tests import oracles

from .support import BUILTIN, canonical

READ_BACK = 10_000_000
ROBOTS = Path(__file__).resolve().parents[2] / "robots"
CHEAP_DYNAMICS = ["planar-2r", "planar-2r-remote", "planar-3r", "cartesian-3p", "scara", "five-bar-parallelogram"]


def divides_a_power_of_ten(n: int) -> bool:
    while n % 2 == 0:
        n //= 2
    while n % 5 == 0:
        n //= 5
    return n == 1


def _braced(text: str, start: int) -> tuple[str, int]:
    """The contents of the brace group opening at text[start] and the index after it."""
    assert text[start] == "{", text[start:start + 20]
    depth = 0
    for i in range(start, len(text)):
        depth += {"{": 1, "}": -1}.get(text[i], 0)
        if depth == 0:
            return text[start + 1:i], i + 1
    raise AssertionError(f"unbalanced braces in {text[:80]}")


@dataclass(frozen=True)
class Typed:
    """How a spec's cells write numbers, read from its raw text here (not by dhlab): whether any cell has a decimal
    literal, and the magnitudes typed as fractions (the rational coefficients, π aside, of cells that divide by a
    whole number and have no decimal)."""

    decimals: bool
    fractions: frozenset


def typed_numbers(raw: dict) -> Typed:
    cells = []
    for joint in raw.get("joints", []):
        cells += [joint.get(key, "0") for key in ("a", "alpha", "d", "theta")]
    for inertial in list(raw.get("links") or []) + list(raw.get("bodies") or []):
        cells += [inertial.get("mass", "0"), *inertial.get("com", []), *(c for row in inertial.get("inertia", []) for c in row)]
        for row in inertial.get("chain", []):
            cells += [row.get(key, "0") for key in ("a", "alpha", "d", "theta")]
    cells += list(raw.get("gravity", []))
    decimals, fractions = False, set()
    for cell in cells:
        text = str(cell) if not isinstance(cell, float) else "0.0"
        has_decimal = isinstance(cell, float) or re.search(r"\d\.\d*|\.\d|\de[-+]?\d", text, re.I) is not None
        decimals |= has_decimal
        if not has_decimal and re.search(r"/\s*\d", text):
            for term in sympy.Add.make_args(sympy.sympify(text.replace("^", "**"), rational=True)):
                coefficient = term.as_coeff_Mul()[0]
                if coefficient.is_Rational and coefficient.q > 1 and not term.has(sympy.pi):
                    fractions.add(Fraction(abs(coefficient.p), coefficient.q))
    return Typed(decimals, frozenset(fractions))


def builtin_typed(robot_id: str) -> Typed:
    return typed_numbers(yaml.safe_load((ROBOTS / f"{robot_id}.yaml").read_text()))


DECIMAL_ROBOT = Typed(True, frozenset())  # what a robot typed only in decimals shows


def _misprinted(value: Fraction, typed: Typed) -> bool:
    """A fraction that should have been a decimal: its denominator divides a power of ten, the robot is typed in
    decimals, and the user did not type this number as a fraction."""
    return typed.decimals and value.denominator > 1 and divides_a_power_of_ten(value.denominator) and abs(value) not in typed.fractions


def decimal_fractions_in_latex(latex: str, typed: Typed = DECIMAL_ROBOT) -> list[str]:
    r"""Every \frac{x}{b} that should be a decimal: b an integer dividing a power of ten, x not a multiple of π,
    and x/b (its numeric coefficient over b) not typed as a fraction."""
    found = []
    for match in re.finditer(r"\\[td]?frac(?=\{)", latex):
        numerator, after = _braced(latex, match.end())
        denominator, _ = _braced(latex, after)
        if not denominator.strip().isdigit() or r"\pi" in numerator:
            continue
        leading = re.match(r"\s*(\d+)", numerator)
        value = Fraction(int(leading.group(1)) if leading else 1, int(denominator))
        if _misprinted(value, typed):
            found.append(rf"\frac{{{numerator}}}{{{denominator}}}")
    return found


def decimal_fractions_in_text(text: str, typed: Typed = DECIMAL_ROBOT) -> list[str]:
    """Every division by an integer literal that should be a decimal, unless it divides π (pi/2)."""
    found = []
    for m in re.finditer(r"(\S{0,12})/(\d+)(?![\d.])", text):
        if m.group(1).endswith("pi"):
            continue
        leading = re.search(r"(?<![\w.])(\d+)$", m.group(1))
        if _misprinted(Fraction(int(leading.group(1)) if leading else 1, int(m.group(2))), typed):
            found.append(m.group(0))
    return found


def decimal_values(text: str) -> set[Fraction]:
    """The exact values of the decimal literals (1.25, 0.0203) in a printed expression."""
    return {Fraction(Decimal(literal)) for literal in re.findall(r"(?<![\w.])\d+\.\d+", text)}


def assert_printed_exactly(exact: sympy.Expr, printed: dict, robot, typed: Typed = DECIMAL_ROBOT) -> None:
    """An Expression {"expr", "latex"} of an answer: expr reads back as exactly ``exact``, the shorthand text
    (CLI, hints) too, the LaTeX shows the same decimals, and no fraction that should be a decimal is left (a
    robot typed without decimals shows none)."""
    expr, latex = printed["expr"], printed["latex"]
    assert sympy.expand(parse_expression(expr, max_length=READ_BACK) - exact) == 0, expr
    text = textbook_text(exact, robot.joint_variables, robot.numbers)
    assert sympy.expand(parse_answer_long(robot, text) - exact) == 0, text
    assert not decimal_fractions_in_text(expr, typed), expr
    assert not decimal_fractions_in_text(text, typed), text
    assert not decimal_fractions_in_latex(latex, typed), latex
    if not typed.decimals:
        assert not decimal_values(latex) and not decimal_values(expr) and not decimal_values(text), (latex, expr)
    assert decimal_values(latex) <= decimal_values(expr) | {Fraction(abs(r.p), r.q) for r in exact.atoms(sympy.Rational)}, latex


def parse_answer_long(robot, text: str) -> sympy.Expr:
    if len(text) <= 200:
        return parse_answer(robot, text)
    from app.symbolic import checker

    return parse_expression(text, names=checker._Shorthand(robot.joint_variables, {s.name for s in robot.symbols()}), max_length=READ_BACK)


def check_kinematics_answer(robot, answer: dict, typed: Typed = DECIMAL_ROBOT) -> None:
    notation = Notation.of(robot)
    kinematics = chain_kinematics(robot)
    for A, printed in zip(link_transforms(robot), answer["A"], strict=True):
        _check_matrix(robot, notation, A, printed, typed)
    _check_matrix(robot, notation, kinematics.frames[-1].applyfunc(sum_of_angles), answer["T"], typed)
    _check_matrix(robot, notation, geometric_jacobian(robot, kinematics), answer["jacobian"], typed)
    singularity = jacobian_singularity(robot)
    assert_printed_exactly(singularity.determinant, answer["singularity"]["expression"], robot, typed)
    for factor, printed in zip(singularity.factors, answer["singularity"]["factors"], strict=True):
        assert_printed_exactly(factor, printed, robot, typed)
    # the factors in the user's scale still multiply to det J exactly (an independent canonical form); a redundant
    # arm's sets where several minors' factors vanish together are sqrt(f² + g²) terms beside its shared factors
    polynomial = [(f, m) for f, m in zip(singularity.factors, singularity.multiplicities)
                  if singularity.square_part.is_square or not (f.is_Pow and f.exp == sympy.S.Half)]
    product = singularity.constant * sympy.Mul(*(f**m for f, m in polynomial))
    assert canonical(product - singularity.determinant) == 0
    check_all_latex(answer, typed)


def _check_matrix(robot, notation: Notation, exact: sympy.MatrixBase, printed: dict, typed: Typed = DECIMAL_ROBOT) -> None:
    assert not decimal_fractions_in_latex(printed["latex"], typed), printed["latex"][:300]
    for r in range(exact.rows):
        for c in range(exact.cols):
            assert_printed_exactly(exact[r, c], {"expr": printed["entries"][r][c], "latex": notation.latex(exact[r, c])}, robot, typed)


def check_all_latex(answer: dict, typed: Typed = DECIMAL_ROBOT) -> None:
    """Every LaTeX string of an answer (the steps, conditions, matrices) and every expr string."""
    def walk(node):
        if isinstance(node, dict):
            for key, value in node.items():
                if key == "latex":
                    assert not decimal_fractions_in_latex(value, typed), value[:300]
                elif key == "expr":
                    assert not decimal_fractions_in_text(value, typed), value[:300]
                else:
                    walk(value)
        elif isinstance(node, list):
            for item in node:
                walk(item)

    walk(answer)


def test_decimal_text_is_the_exact_decimal():
    assert decimal_text(sympy.Rational(2159, 5000)) == "0.4318"
    assert decimal_text(sympy.Rational(-438277, 50000000)) == "-0.00876554"
    assert decimal_text(sympy.Rational(1, 3)) is None and decimal_text(sympy.Integer(7)) is None


@given(st.integers(-10**12, 10**12), st.integers(0, 30), st.integers(0, 30), st.integers(1, 50))
@settings(max_examples=300, deadline=None)
def test_decimal_text_against_pythons_decimal(p, twos, fives, other):
    q = 2**twos * 5**fives * other
    value = sympy.Rational(p, q)
    text = decimal_text(value)
    if value.q == 1 or not divides_a_power_of_ten(value.q):
        assert text is None
    else:
        assert Fraction(Decimal(text)) == Fraction(p, q)
        assert sympy.Rational(text) == value and parse_expression(text, max_length=READ_BACK) == value
        assert not text.endswith("0")  # no trailing zeros: the shortest exact decimal


def test_long_decimals_read_back_exactly():
    """More digits than a float holds: the parser keeps every digit typed (and so every digit printed)."""
    assert parse_expression("0.123456789012345678901") == sympy.Rational(123456789012345678901, 10**21)
    value = sympy.Rational(2159, 5000) ** 7 * sympy.Rational(203, 10000)
    assert parse_expression(expression_text(value), max_length=READ_BACK) == value


# the real arms of the library take 10 s and more each (twice here: the answer, then the exact values)
BUILTINS = [robot_id if robot_id in BUILTIN else pytest.param(robot_id, marks=pytest.mark.slow) for robot_id in builtin_robot_ids()]


@pytest.mark.parametrize("robot_id", BUILTINS)
def test_every_builtin_kinematics_prints_decimals_that_read_back_exactly(robot_id, builtin, kinematics_of):
    check_kinematics_answer(builtin(robot_id), kinematics_of(robot_id), builtin_typed(robot_id))


@pytest.mark.parametrize("robot_id", CHEAP_DYNAMICS)
def test_builtin_dynamics_print_decimals_that_read_back_exactly(robot_id, builtin, dynamics_of):
    robot, answer, typed = builtin(robot_id), dynamics_of(robot_id), builtin_typed(robot_id)
    notation = Notation.of(robot)
    q = robot.joint_variables
    bodies = dyn.body_jacobians(robot)
    D = dyn.inertia_matrix(robot, bodies)
    _check_matrix(robot, notation, D, answer["D"], typed)
    christoffel = dyn.christoffel_symbols(D, q)
    for printed in answer["christoffel"]:
        assert_printed_exactly(christoffel[(printed["i"], printed["j"], printed["k"])], printed, robot, typed)
    V = dyn.potential_energy(robot, bodies)
    assert_printed_exactly(V, answer["V"], robot, typed)
    phi = dyn.gravity_vector(V, q, dyn.mass_symbols(robot))
    for exact, printed in zip(phi, answer["phi"], strict=True):
        assert_printed_exactly(exact, printed, robot, typed)
    check_all_latex(answer, typed)


def test_the_puma_prints_as_its_table(kinematics_of):
    answer = kinematics_of("puma560")
    table = answer["steps"][0]["latex"]
    assert "2 & 0.4318 & 0 & 0 & q_{2}^{*}" in table and "3 & 0.0203 & - \\frac{\\pi}{2} & 0.15005 & q_{3}^{*}" in table
    assert answer["T"]["entries"][0][3] == "0.15005*sin(q1) - 0.4318*sin(q2 + q3)*cos(q1) + 0.4318*cos(q1)*cos(q2) + 0.0203*cos(q1)*cos(q2 + q3)"
    assert "0.15005 s_{1} + 0.4318 c_{1} c_{2} + 0.0203 c_{1} c_{23} - 0.4318 c_{1} s_{23}" in answer["T"]["latex"]
    singular = answer["singularity"]
    assert [f["latex"] for f in singular["factors"]] == ["0.4318 c_{2} + 0.0203 c_{23} - 0.4318 s_{23}", "0.0203 s_{3} + 0.4318 c_{3}", "s_{5}"]
    conditions = [c["latex"] for c in singular["conditions"]]
    assert conditions[0] == "0.4318 c_{2} + 0.0203 c_{23} - 0.4318 s_{23} = 0"
    assert r"q_{3} = - \operatorname{atan}{\left(0.4318 / 0.0203 \right)}" in conditions[1]
    assert r"q_{3} = \pi - \operatorname{atan}{\left(0.4318 / 0.0203 \right)}" in conditions[1]
    assert "4318" not in singular["expression"]["latex"].replace("0.4318", "")
    # det J as printed equals the determinant of an independent Jacobian (complex-step first principles)
    puma = oracles.NumericDHRobot("standard", ["R"] * 6, [0, 0.4318, 0.0203, 0, 0, 0],
                                  [math.pi / 2, 0, -math.pi / 2, math.pi / 2, -math.pi / 2, 0],
                                  [0, 0, 0.15005, 0.4318, 0, 0], [0] * 6, [0] * 6, [[0, 0, 0]] * 6, [np.zeros((3, 3))] * 6)
    det = parse_expression(singular["expression"]["expr"], max_length=READ_BACK)
    factored = check_answer(load_robot("puma560"), "det",
                            "0.4318*(0.4318*c2 + 0.0203*c23 - 0.4318*s23)*(0.0203*s3 + 0.4318*c3)*s5")
    assert factored["correct"], factored
    q = sympy.symbols("q1:7", real=True)
    rng = np.random.default_rng(18)
    for _ in range(5):
        point = rng.uniform(-1.5, 1.5, 6)
        expected = np.linalg.det(oracles.first_principles_jacobian(puma, point))
        assert float(det.subs(dict(zip(q, point)))) == pytest.approx(expected, rel=1e-7, abs=1e-12)


def test_factored_step_of_the_puma_is_in_the_users_scale(kinematics_of):
    factored = next(s["latex"] for s in kinematics_of("puma560")["steps"] if s["title"] == "Factored")
    assert factored == (r"\det = 0.4318 \cdot \left(0.4318 c_{2} + 0.0203 c_{23} - 0.4318 s_{23}\right) \cdot "
                        r"\left(0.0203 s_{3} + 0.4318 c_{3}\right) \cdot s_{5}")


PUMA_T14 = "0.15005*s1 + 0.4318*c1*c2 + 0.0203*c1*c23 - 0.4318*c1*s23"
PUMA_T14_FRACTIONS = "3001/20000*s1 + 2159/5000*c1*c2 + 203/10000*c1*c23 - 2159/5000*c1*s23"


@pytest.mark.parametrize("answer", [PUMA_T14, PUMA_T14_FRACTIONS, "0.15005*s1 + c1*(0.4318*c2 + 0.0203*c23 - 0.4318*s23)"])
def test_the_checker_takes_the_decimals_the_student_sees_and_fractions(answer):
    assert check_answer(load_robot("puma560"), "T[1,4]", answer)["correct"]


@pytest.mark.parametrize(
    "wrong_decimals, wrong_fractions, hint",
    [
        ("0.15005*s1 + 0.4318*c1*c2 + 0.0203*c1*c23 + 0.4318*c1*s23",
         "3001/20000*s1 + 2159/5000*c1*c2 + 203/10000*c1*c23 + 2159/5000*c1*s23", "the term -0.4318*c1*s23 has the wrong sign"),
        ("0.4318*c1*c2 + 0.0203*c1*c23 - 0.4318*c1*s23",
         "2159/5000*c1*c2 + 203/10000*c1*c23 - 2159/5000*c1*s23", "a term is missing: 0.15005*s1"),
        ("-(" + PUMA_T14 + ")", "-(" + PUMA_T14_FRACTIONS + ")", "sign is flipped"),
        ("0.5*(" + PUMA_T14 + ")", "(" + PUMA_T14_FRACTIONS + ")/2", "off by a factor of 0.5"),
    ],
)
def test_wrong_decimal_answers_get_the_same_hints_in_decimals(wrong_decimals, wrong_fractions, hint):
    robot = load_robot("puma560")
    decimals, fractions = check_answer(robot, "T[1,4]", wrong_decimals), check_answer(robot, "T[1,4]", wrong_fractions)
    assert not decimals["correct"] and not fractions["correct"]
    assert decimals["hint"] == fractions["hint"] and hint in decimals["hint"], decimals["hint"]
    assert not decimal_fractions_in_text(decimals["hint"])
    for key in ("expected", "answer", "difference"):
        assert not decimal_fractions_in_latex(decimals[key]["latex"]) and not decimal_fractions_in_text(decimals[key]["expr"])


def test_fractions_and_pi_keep_their_form():
    q1, l1 = sympy.symbols("q1 l1", real=True)
    notation = Notation([q1])
    assert notation.latex(sympy.pi / 2) == r"\frac{\pi}{2}"
    assert notation.latex(l1 / 3 + sympy.Rational(3, 4) * l1 * sympy.cos(q1)) == r"0.75 l_{1} c_{1} + \frac{l_{1}}{3}"
    assert expression_text(l1 / 3 + sympy.pi / 4) == "l1/3 + pi/4"


def two_link(a1, a2, com=None) -> dict:
    """A planar 2R typed with the given link lengths (strings as a student types them), optionally with links."""
    spec = {"name": "typed 2R", "convention": "standard", "joints": [
        {"type": "R", "q": "q1", "a": a1, "alpha": "0", "d": "0", "theta": "q1"},
        {"type": "R", "q": "q2", "a": a2, "alpha": "0", "d": "0", "theta": "q2"}]}
    if com is not None:
        spec["links"] = [{"mass": "m1", "com": [com, "0", "0"], "inertia": [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "I1"]]},
                         {"mass": "m2", "com": ["0", "0", "0"], "inertia": [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "I2"]]}]
        spec["gravity"] = ["0", "-g", "0"]
    return spec


def test_a_fraction_typed_stays_a_fraction_and_a_decimal_a_decimal():
    halves, decimals = load_robot(two_link("1/2", "1/4")), load_robot(two_link("0.5", "0.25"))
    fractions_T, decimals_T = derive_kinematics(halves)["T"], derive_kinematics(decimals)["T"]
    # the same arm, the same exact values: x = l1 c1 + l2 c12 with l1 = 1/2, l2 = 1/4
    q1, q2 = sympy.symbols("q1 q2", real=True)
    x = sympy.Rational(1, 2) * sympy.cos(q1) + sympy.Rational(1, 4) * sympy.cos(q1 + q2)
    for T in (fractions_T, decimals_T):
        assert sympy.expand(parse_expression(T["entries"][0][3]) - x) == 0
    assert fractions_T["entries"][0][3] == "cos(q1)/2 + cos(q1 + q2)/4"
    assert r"\frac{c_{1}}{2} + \frac{c_{12}}{4}" in fractions_T["latex"] and "0.5" not in fractions_T["latex"]
    assert decimals_T["entries"][0][3] == "0.5*cos(q1) + 0.25*cos(q1 + q2)"
    assert "0.5 c_{1} + 0.25 c_{12}" in decimals_T["latex"] and "frac" not in decimals_T["latex"]
    # in a robot typed with decimals, a number typed as a fraction keeps its form; the decimals stay decimals
    mixed = derive_kinematics(load_robot(two_link("1/2", "0.25")))["T"]
    assert mixed["entries"][0][3] == "cos(q1)/2 + 0.25*cos(q1 + q2)" and r"\frac{c_{1}}{2} + 0.25 c_{12}" in mixed["latex"]


def test_a_table_typed_without_decimals_keeps_its_fractions_in_the_dynamics():
    robot = load_robot(two_link("l1", "l2", com="-l1/2"))
    assert not robot.numbers.decimals
    from app.symbolic.derivation import derive_dynamics

    answer = derive_dynamics(robot)
    d11 = answer["D"]["latex"].split("&")[0]
    assert r"\frac{l_{1}^{2} m_{1}}{4}" in d11 and "0.25" not in answer["D"]["latex"], d11
    check_all_latex(answer, typed_numbers(two_link("l1", "l2", com="-l1/2")))
    # by hand: link 1's centre of mass halfway along it, link 2's mass at the tip of the arm
    l1, l2, m1, m2, I1, I2, q2 = sympy.symbols("l1 l2 m1 m2 I1 I2 q2", real=True)
    d11_expected = m1 * l1**2 / 4 + I1 + m2 * (l1**2 + l2**2 + 2 * l1 * l2 * sympy.cos(q2)) + I2
    assert sympy.simplify(parse_expression(answer["D"]["entries"][0][0], max_length=READ_BACK) - d11_expected) == 0


def test_how_cells_were_typed_is_part_of_the_robot():
    from app.api.cache import cache_key
    from app.model.spec import spec_key
    from app.symbolic.conventions import convert_convention

    halves, decimals = load_robot(two_link("1/2", "l2")), load_robot(two_link("0.5", "l2"))
    assert cache_key("kinematics", spec_key(halves)) != cache_key("kinematics", spec_key(decimals))
    for robot in (halves, decimals, load_robot("puma560"), load_robot("articulated-6r-spherical-wrist")):
        again = load_robot(robot.spec)  # the canonical spec reads back as the same robot, typed the same way
        assert again.numbers == robot.numbers and spec_key(again) == spec_key(robot)
    assert load_robot("puma560").spec["joints"][1]["a"] == "0.4318"
    converted = convert_convention(load_robot(two_link("l1/2", "l2")), "modified").converted
    assert not converted.numbers.decimals and "0.5" not in json.dumps(converted.spec)


# random tables typed with decimals (hypothesis, bounded): right-angle twists keep each derivation to a second
decimal_cell = st.builds(lambda m, places: format(Decimal(m).scaleb(-places), "f"),
                         st.integers(-20000, 20000), st.integers(1, 5))
row = st.fixed_dictionaries({
    "type": st.sampled_from(["R", "R", "P"]),
    "a": decimal_cell, "d": decimal_cell,
    "alpha": st.sampled_from(["0", "pi/2", "-pi/2"]),
    "offset": st.one_of(st.just(None), decimal_cell),
})


def spec_of(rows: list[dict]) -> dict:
    joints = []
    for i, r in enumerate(rows, start=1):
        q = f"q{i}"
        theta = q if r["type"] == "R" else (r["offset"] or "0")
        if r["type"] == "R" and r["offset"] is not None:
            theta = f"{q} + {r['offset']}"
        joints.append({"type": r["type"], "q": q, "a": r["a"], "alpha": r["alpha"],
                       "d": q if r["type"] == "P" else r["d"], "theta": theta})
    return {"name": "decimal table", "convention": "standard", "joints": joints}


@given(st.lists(row, min_size=2, max_size=3))
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_random_decimal_tables_print_decimals_that_read_back_exactly(rows):
    robot = load_robot(spec_of(rows))
    answer = derive_kinematics(robot)
    check_kinematics_answer(robot, answer, typed_numbers(spec_of(rows)))
    # the DH table step shows each typed decimal as typed (its exact value, trailing zeros aside)
    typed = {abs(Fraction(Decimal(r[key]))) for r in rows for key in ("a", "d") if r["type"] == "R" or key == "a"}
    assert {t for t in typed if t.denominator > 1} <= decimal_values(answer["steps"][0]["latex"])


@pytest.mark.parametrize("fmt", ["tex", "md"])
def test_documents_print_the_decimals_and_unrounded_parameters(fmt, builtin, kinematics_of):
    from app.export import export_derivation

    robot = builtin("puma560")
    text = export_derivation(robot, fmt, kinematics_of("puma560"), robot_id="puma560").text()
    assert "0.15005 s_{1} + 0.4318 c_{1} c_{2}" in text and "0.0203 s_{3} + 0.4318 c_{3}" in text
    assert not decimal_fractions_in_latex(text)
    assert "9.81" in text and "2.792527" in text  # g and joint 1's limit as typed, not rounded to 6 digits by :g
