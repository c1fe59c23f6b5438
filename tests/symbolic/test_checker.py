"""The answer checker on right answers in other forms, the printed errors of textbook.md, and mutations."""

import pytest

from app.model import load_robot
from app.symbolic.checker import CheckError, check_answer

SIX_R = "articulated-6r-spherical-wrist"

# textbook.md problem 6: the correct entries, typed from the textbook (not from dhlab's output)
RIGHT_6R = {
    "T[1,1]": "c1*c5*c6*c234 - c1*s6*s234 - s1*s5*c6",
    "T[1,2]": "-c1*(c5*s6*c234 + c6*s234) + s1*s5*s6",
    "T[1,3]": "c1*s5*c234 + s1*c5",
    "T[1,4]": "a2*c1*c2 + a3*c1*c23 + d6*(c1*s5*c234 + s1*c5)",
    "T[2,1]": "s1*c5*c6*c234 - s1*s6*s234 + c1*s5*c6",
    "T[2,2]": "-s1*c5*s6*c234 - s1*c6*s234 - c1*s5*s6",
    "T[2,3]": "s1*s5*c234 - c1*c5",
    "T[2,4]": "a2*s1*c2 + a3*s1*c23 + d6*(s1*s5*c234 - c1*c5)",
    "T[3,1]": "c5*c6*s234 + s6*c234",
    "T[3,2]": "c6*c234 - c5*s6*s234",
    "T[3,3]": "s5*s234",
    "T[3,4]": "d1 + a2*s2 + a3*s23 + d6*s5*s234",
    "T0_3[1,4]": "a2*c1*c2 + a3*c1*c23",
    "T0_3[3,2]": "c23",
}

# the printed solution's errors listed in textbook.md, with the slip the hint should name
PRINTED_6R = {
    "T[1,1]": ("c1*c5*c6*c23 - c1*s6*s23 - s1*s5*s6", None),
    "T[1,2]": ("-c1*(c5*s6*c23 + c6*s23) + s1*s5*s6", "angle sums"),
    "T[1,3]": ("c1*s5*c23 + s1*c5", "angle sums"),
    "T[1,4]": ("a2*c1*c2 + a3*c1*c23 + d6*(c1*s5*c23 + s1*c5)", "c23"),
    "T[2,1]": ("s1*c5*c6*c23 - s1*s6*s23 + c1*s5*s6", None),
    "T[2,2]": ("-s1*c5*c6*c234 - s1*c6*s234 - c1*s5*s6", "c6"),
}


@pytest.mark.parametrize("target", list(RIGHT_6R))
def test_textbook_answers_are_correct(target):
    result = check_answer(load_robot(SIX_R), target, RIGHT_6R[target])
    assert result["correct"], result
    assert result["counterexample"] is None


@pytest.mark.parametrize("target", list(PRINTED_6R))
def test_printed_errors_are_rejected_with_a_counterexample(target):
    answer, slip = PRINTED_6R[target]
    result = check_answer(load_robot(SIX_R), target, answer)
    assert not result["correct"]
    example = result["counterexample"]
    assert example is not None and abs(example["expected"] - example["answer"]) > 1e-6
    if slip:
        assert slip in result["hint"], result["hint"]


@pytest.mark.parametrize(
    "target, answer",
    [
        ("T[1,3]", "cos(q1)*sin(q5)*cos(q2+q3+q4) + sin(q1)*cos(q5)"),  # written out
        ("T0_3[1,4]", "c1*(a2*c2 + a3*(c2*c3 - s2*s3))"),  # factored and expanded sum of angles
        ("T[3,3]", "s5*(s2*c34 + c2*s34)"),
    ],
)
def test_equal_forms_are_correct(target, answer):
    assert check_answer(load_robot(SIX_R), target, answer)["correct"]


# textbook.md problem 8 (planar 2R), with h = -m2*l1*lc2*s2
H = "(-m2*l1*lc2*s2)"


@pytest.mark.parametrize(
    "target, answer, correct",
    [
        ("c[1,2,1]", H, True),
        ("c[2,1,1]", H, True),
        ("c[2,2,1]", H, True),
        ("c[1,1,2]", f"-{H}", True),
        ("c[2,2,2]", "0", True),
        ("c[2,2,1]", f"-{H}", False),  # the printed sign error
        ("c[1,1,2]", H, False),  # the printed sign error
        ("D[1,1]", "m1*lc1^2 + m2*(l1^2 + lc2^2 + 2*l1*lc2*c2) + I1 + I2", True),
        ("D[1,2]", "m2*(lc2^2 + l1*lc2*c2) + I2", True),
        ("phi[1]", "(m1*lc1 + m2*l1)*g*c1 + m2*lc2*g*c12", True),
        ("phi[2]", "m2*lc2*g*c12", True),
        ("V", "m1*g*lc1*s1 + m2*g*(l1*s1 + lc2*s12)", True),
        ("tau[2]", f"(m2*(lc2^2 + l1*lc2*c2) + I2)*q1_ddot + (m2*lc2^2 + I2)*q2_ddot - {H}*q1_dot^2 + m2*lc2*g*c12", True),
    ],
)
def test_planar_2r_dynamics(target, answer, correct):
    result = check_answer(load_robot("planar-2r"), target, answer)
    assert result["correct"] is correct, result


@pytest.mark.parametrize(
    "answer, hint",
    [
        ("-(l1*c1 + l2*c12)", "sign is flipped"),
        ("2*(l1*c1 + l2*c12)", "factor of 2"),
        ("l1*s1 + l2*s12", "swapped"),
        ("l1*c1", "missing"),
        ("l1*c1 + l2*c12 + l2*c2", "should not be there"),
        ("0", "yours is 0, but this entry is not: it depends on l1, l2, q1, q2"),  # not "off by a factor of 0"
    ],
)
def test_mutations_get_a_hint_that_locates_the_slip(answer, hint):
    result = check_answer(load_robot("planar-2r"), "T[1,4]", answer)
    assert not result["correct"] and hint in result["hint"], result["hint"]


@pytest.mark.parametrize(
    "target, answer, message",
    [
        ("Q[1]", "1", "unknown target"),
        ("T[5,1]", "1", "4×4"),
        ("c[1,2]", "1", "three indices"),
        ("T[1,1]", "__import__('os')", "cannot be read"),
        ("T[1,1]", "x + 1", "unknown name x"),
        ("T[1,1]", "c19", "unknown name c19"),
    ],
)
def test_bad_targets_and_answers_are_clear_errors(target, answer, message):
    with pytest.raises(CheckError, match=message):
        check_answer(load_robot("planar-2r"), target, answer)


def test_determinant_of_the_6r():
    result = check_answer(load_robot(SIX_R), "det", "-a2*a3*s3*s5*(a2*c2 + a3*c23)")
    flipped = check_answer(load_robot(SIX_R), "det", "a2*a3*s3*s5*(a2*c2 + a3*c23)")
    assert result["correct"] != flipped["correct"]  # exactly one sign is right
