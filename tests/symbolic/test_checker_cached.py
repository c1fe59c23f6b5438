"""The answer checker with dhlab's value read back from a cached derivation (check_answer(..., cached_expected)):
the same verdicts and hints as deriving it, for right answers in other forms and every printed error of
textbook.md, and no derivation at all."""

from __future__ import annotations

import contextlib
import itertools
from functools import cache

import pytest
import sympy

from app.model import load_robot
from app.model.expressions import parse_expression
from app.model.spec import spec_key
from app.symbolic import checker, singularity
from app.symbolic import dynamics as dyn
from app.symbolic import kinematics as kin
from app.symbolic.checker import check_answer, expected_text, expected_value, parse_target, target_kind
from app.symbolic.derivation import derive_dynamics, derive_kinematics
from app.symbolic.simplify import canonical_polynomial

from .test_checker import PRINTED_6R, RIGHT_6R, SIX_R, H

# right answers in other forms than the textbook's (expanded, factored, written out, other angle sums)
OTHER_FORMS_6R = {
    "T[1,3]": "cos(q1)*sin(q5)*cos(q2+q3+q4) + sin(q1)*cos(q5)",
    "T[1,4]": "c1*(a2*c2 + a3*cos(q2 + q3)) + d6*(c1*s5*c234 + s1*c5)",
    "T[2,4]": "a2*s1*c2 + a3*s1*(c2*c3 - s2*s3) + d6*s1*s5*c234 - d6*c1*c5",
    "T[3,3]": "s5*(s2*c34 + c2*s34)",
    "T[3,4]": "d1 + a2*s2 + a3*(s2*c3 + c2*s3) + d6*s5*s234",
    "T[3,1]": "c5*c6*(s23*c4 + c23*s4) + s6*c234",
    "T[2,2]": "-(s1*c5*s6*c234 + s1*c6*s234 + c1*s5*s6)",
}

# textbook.md problem 8 (planar 2R): right answers, other forms and the printed sign errors
PLANAR_2R = [
    ("c[1,2,1]", H, True),
    ("c[2,1,1]", H, True),
    ("c[2,2,1]", H, True),
    ("c[1,1,2]", f"-{H}", True),
    ("c[1,1,1]", "0", True),
    ("c[2,2,2]", "0", True),
    ("c[2,2,1]", f"-{H}", False),  # printed sign error
    ("c[1,1,2]", H, False),  # printed sign error
    ("D[1,1]", "m1*lc1^2 + m2*(l1^2 + lc2^2 + 2*l1*lc2*c2) + I1 + I2", True),
    ("D[1,1]", "m1*lc1**2 + m2*l1**2 + m2*lc2**2 + 2*m2*l1*lc2*cos(q2) + I1 + I2", True),
    ("D[1,2]", "m2*(lc2^2 + l1*lc2*c2) + I2", True),
    ("D[2,2]", "m2*lc2^2 + I2", True),
    ("phi[1]", "(m1*lc1 + m2*l1)*g*c1 + m2*lc2*g*c12", True),
    ("phi[1]", "g*(m1*lc1*c1 + m2*(l1*c1 + lc2*(c1*c2 - s1*s2)))", True),
    ("phi[2]", "m2*lc2*g*c12", True),
    ("phi[2]", "m2*lc2*g*c1", False),
    ("V", "m1*g*lc1*s1 + m2*g*(l1*s1 + lc2*s12)", True),
    ("tau[2]", f"(m2*(lc2^2 + l1*lc2*c2) + I2)*q1_ddot + (m2*lc2^2 + I2)*q2_ddot - {H}*q1_dot^2 + m2*lc2*g*c12", True),
    ("tau[2]", f"(m2*(lc2^2 + l1*lc2*c2) + I2)*q1_ddot + (m2*lc2^2 + I2)*q2_ddot + {H}*q1_dot^2 + m2*lc2*g*c12", False),
]


@cache
def derivation(name: str, kind: str) -> dict:
    robot = load_robot(name)
    return derive_kinematics(robot) if kind == "kinematics" else derive_dynamics(robot)


@contextlib.contextmanager
def derived_once():
    """The derivations expected_value calls, each computed once per robot (so comparing with the derived path is
    affordable): T0^i and det J."""
    memo: dict = {}
    originals = kin.forward_kinematics, singularity.jacobian_singularity

    def once(function):
        def wrapper(robot, *args):
            key = (function.__name__, spec_key(robot), len(args))
            if key not in memo:
                memo[key] = function(robot, *args)
            return memo[key]
        return wrapper

    kin.forward_kinematics, singularity.jacobian_singularity = (once(f) for f in originals)
    try:
        yield
    finally:
        kin.forward_kinematics, singularity.jacobian_singularity = originals


@pytest.fixture(autouse=True, scope="module")
def _derive_once():
    with derived_once():
        yield


def both_ways(name: str, target: str, answer: str) -> tuple[dict, dict]:
    """(from the cached text, derived as before)."""
    robot = load_robot(name)
    cached = expected_text(robot, target, derivation(name, target_kind(target)))
    assert cached is not None
    return check_answer(robot, target, answer, cached), check_answer(robot, target, answer)


def same_verdict(fast: dict, slow: dict) -> None:
    assert fast["correct"] == slow["correct"]
    assert fast["hint"] == slow["hint"]
    assert (fast["counterexample"] is None) == (slow["counterexample"] is None)
    if fast["counterexample"] is not None:
        assert fast["counterexample"]["q"] == slow["counterexample"]["q"]
        assert fast["counterexample"]["expected"] == pytest.approx(slow["counterexample"]["expected"], rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("target", [t for t in RIGHT_6R if not t.startswith("T0_")])
def test_textbook_answers_are_correct_from_the_cache(target):
    fast, slow = both_ways(SIX_R, target, RIGHT_6R[target])
    assert fast["correct"] and fast["counterexample"] is None
    same_verdict(fast, slow)


@pytest.mark.parametrize("target", list(OTHER_FORMS_6R))
def test_other_forms_are_correct_from_the_cache(target):
    fast, slow = both_ways(SIX_R, target, OTHER_FORMS_6R[target])
    assert fast["correct"], fast
    same_verdict(fast, slow)


@pytest.mark.parametrize("target", list(PRINTED_6R))
def test_printed_errors_get_the_same_verdict_and_hint_from_the_cache(target):
    answer, slip = PRINTED_6R[target]
    fast, slow = both_ways(SIX_R, target, answer)
    assert not fast["correct"]
    example = fast["counterexample"]
    assert example is not None and abs(example["expected"] - example["answer"]) > 1e-6
    if slip:
        assert slip in fast["hint"], fast["hint"]
    same_verdict(fast, slow)


@pytest.mark.parametrize("target, answer, correct", PLANAR_2R)
def test_planar_2r_dynamics_from_the_cache(target, answer, correct):
    fast, slow = both_ways("planar-2r", target, answer)
    assert fast["correct"] is correct, fast
    same_verdict(fast, slow)


def test_the_determinant_from_the_cache():
    right, wrong = "-a2*a3*s3*s5*(a2*c2 + a3*c23)", "a2*a3*s3*s5*(a2*c2 + a3*c23)"
    verdicts = []
    for answer in (right, wrong):
        fast, slow = both_ways(SIX_R, "det", answer)
        same_verdict(fast, slow)
        verdicts.append(fast["correct"])
    assert verdicts.count(True) == 1  # exactly one sign is right


def test_a_cached_check_derives_nothing(monkeypatch):
    """With the cached text the checker never calls the symbolic derivation (expected_value)."""
    robot = load_robot(SIX_R)
    cached = expected_text(robot, "T[1,1]", derivation(SIX_R, "kinematics"))

    def forbidden(*args, **kwargs):
        raise AssertionError("derived again")

    monkeypatch.setattr(checker, "expected_value", forbidden)
    assert check_answer(robot, "T[1,1]", RIGHT_6R["T[1,1]"], cached)["correct"]
    assert not check_answer(robot, "T[1,1]", PRINTED_6R["T[1,1]"][0], cached)["correct"]
    with pytest.raises(AssertionError, match="derived again"):
        check_answer(robot, "T[1,1]", RIGHT_6R["T[1,1]"])


def test_the_cached_value_is_the_one_used():
    """A cached text that differs from dhlab's value decides the verdict (so the test above is not vacuous)."""
    robot = load_robot("planar-2r")
    assert check_answer(robot, "T[1,4]", "l1*c1", "l1*cos(q1)")["correct"]
    assert not check_answer(robot, "T[1,4]", "l1*c1")["correct"]


def dhlab_values(robot) -> dict:
    """Every target's value from the functions expected_value uses, each computed once."""
    n, q = robot.dof, robot.joint_variables
    values = {}
    for i, A in enumerate(kin.link_transforms(robot), start=1):
        values.update({f"A{i}[{r + 1},{c + 1}]": A[r, c] for r in range(3) for c in range(4)})
    T = kin.forward_kinematics(robot)[-1]
    values.update({f"T[{r + 1},{c + 1}]": T[r, c] for r in range(3) for c in range(4)})
    J = kin.geometric_jacobian(robot, kin.chain_kinematics(robot))
    values.update({f"J[{r + 1},{c + 1}]": J[r, c] for r in range(6) for c in range(n)})
    values["det"] = singularity.jacobian_singularity(robot).determinant
    bodies = dyn.body_jacobians(robot)
    D = dyn.inertia_matrix(robot, bodies)
    values.update({f"D[{r + 1},{c + 1}]": D[r, c] for r in range(n) for c in range(n)})
    christoffel = dyn.christoffel_symbols(D, q)
    values.update({f"c[{i},{j},{k}]": christoffel[(i, j, k)] for i, j, k in itertools.product(range(1, n + 1), repeat=3)})
    values["V"] = V = dyn.potential_energy(robot, bodies)
    phi = dyn.gravity_vector(V, q)
    qd, qdd = dyn.velocity_symbols(q), dyn.acceleration_symbols(q)
    tau = dyn.joint_torques(D, dyn.coriolis_matrix(christoffel, qd), phi, qd, qdd)
    values.update({f"phi[{k + 1}]": phi[k] for k in range(n)})
    values.update({f"tau[{k + 1}]": tau[k] for k in range(n)})
    return values


@pytest.mark.parametrize("name", ["planar-2r", "five-bar-parallelogram", "scara", "planar-2r-remote"])
def test_every_cached_entry_reads_back_as_dhlabs_value(name):
    robot = load_robot(name)
    values = dhlab_values(robot)
    for target in ("T[1,4]", "J[2,1]", "det", "D[1,2]", "c[1,2,1]", "phi[1]", f"tau[{robot.dof}]", "V"):  # the same as derived
        assert sympy.expand(sympy.sympify(expected_value(robot, target)) - values[target]) == 0, target
    for target, value in values.items():
        text = expected_text(robot, target, derivation(name, target_kind(target)))
        difference = parse_expression(text, max_length=10**7) - sympy.sympify(value)
        assert canonical_polynomial(sympy.expand(difference)) == 0, (target, text)


def test_what_the_cache_does_not_hold():
    robot = load_robot(SIX_R)
    kinematics = derivation(SIX_R, "kinematics")
    assert expected_text(robot, "T0_3[1,4]", kinematics) is None  # only T0^n is in the answer: derived instead
    assert expected_text(robot, "T0_6[1,4]", kinematics) == kinematics["T"]["entries"][0][3]
    assert expected_text(robot, "T[5,1]", kinematics) is None  # a wrong target: the checker says why
    assert expected_text(robot, "T[1,1]", {}) is None  # not a derivation
    assert expected_text(load_robot("planar-2r"), "c[1,1,1]", derivation("planar-2r", "dynamics")) == "0"
    assert parse_target(robot, "T0_3[2,4]").frame == 3 and parse_target(robot, "det").kind == "kinematics"
    assert [target_kind(t) for t in ("A2[1,1]", "J[1,1]", "det", "D[1,1]", "V", "tau[1]", "x")] == [
        "kinematics", "kinematics", "kinematics", "dynamics", "dynamics", "dynamics", None]


def test_a_large_difference_is_shown_expanded():
    """Regrouping a difference of more than MAX_REGROUPED_TERMS terms into sum-of-angles form is skipped (it is
    quadratic in the terms: 10 s for a wrong answer to the PUMA's d11); the difference is still right."""
    robot = load_robot("planar-2r")
    big = " + ".join(f"{k}*l1*cos(q1)*cos(q2)**{k}" for k in range(1, checker.MAX_REGROUPED_TERMS + 3))
    result = check_answer(robot, "T[1,4]", "l1*cos(q1)", big)
    assert not result["correct"]
    shown = parse_expression(result["difference"]["expr"], max_length=10**7)
    expected = parse_expression(big, max_length=10**7)
    assert sympy.expand(shown - (parse_expression("l1*cos(q1)") - expected)) == 0
