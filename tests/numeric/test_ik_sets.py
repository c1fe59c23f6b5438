"""Degenerate IK targets on each singular set, and the set each degenerate case names (app.numeric.ik_sets).

Oracles and independent values:

* the DH tables are written out here from the robot files' numbers, and every pose and every check of a solution is
  the forward kinematics of tests/oracles.py (a product of DH matrices that never imports the app);
* each configuration on a singular set is built from its geometry, found by bisection on oracle frames (the wrist
  centre in the plane through axis 1 parallel to axis 2; the links before and after the elbow on one line) or from
  a textbook condition (q5 = 0; a2 c2 + a3 c23 = 0 for the articulated arm; q2 = 0 and d3 = 0 for the Stanford arm);
* the set a degenerate case names must be the one the singularity analysis names there (the banner's
  ``SingularSets.nearest`` at that configuration), and its title must be the expected words ("wrist singularity"…).
"""

from __future__ import annotations

import json
import math
from functools import cache

import numpy as np
import pytest

from app.model import load_robot
from app.numeric.evaluate import compiled_robot
from app.numeric.ik_closed import inverse_kinematics, inverse_kinematics_answer
from app.numeric.ik_sets import case_sets, name_degenerate, sets_of
from app.numeric.singular_sets import SingularSets
from app.symbolic.derivation import derive_kinematics
from tests.oracles import NumericDHRobot, first_principles_link_frames

PI = math.pi


def table(a, alpha, d, types=None) -> NumericDHRobot:
    n = len(a)
    return NumericDHRobot("standard", types or ["R"] * n, a=a, alpha=alpha, d=d, theta=[0.0] * n, mass=[0.0] * n,
                          com=[[0.0] * 3] * n, inertia=[np.zeros((3, 3))] * n)


# the robot files' DH tables (standard DH, θ_i = q_i; the Stanford arm's d3 = q3)
ORACLES = {
    "puma560": table([0, 0.4318, 0.0203, 0, 0, 0], [PI / 2, 0, -PI / 2, PI / 2, -PI / 2, 0], [0, 0, 0.15005, 0.4318, 0, 0]),
    "ur5e": table([0, -0.425, -0.3922, 0, 0, 0], [PI / 2, 0, 0, PI / 2, -PI / 2, 0], [0.1625, 0, 0, 0.1333, 0.0997, 0.0996]),
    "stanford": table([0] * 6, [-PI / 2, PI / 2, 0, -PI / 2, PI / 2, 0], [0, 0.154, 0, 0, 0, 0.1], ["R", "R", "P", "R", "R", "R"]),
    "articulated-6r-spherical-wrist": table([0, 0.5, 0.4, 0, 0, 0], [PI / 2, 0, 0, -PI / 2, PI / 2, 0], [0.4, 0, 0, 0, 0, 0.1]),
    "planar-2r": table([1.0, 0.8], [0, 0], [0, 0]),
    "planar-3r": table([1.0, 0.8, 0.5], [0, 0, 0], [0, 0, 0]),
    "scara": table([0.35, 0.3, 0, 0], [0, PI, 0, 0], [0.4, 0, 0, 0], ["R", "R", "P", "R"]),  # its modified table, in standard DH
}
GENERIC = {"puma560": [0.3, -0.4, 0.5, 0.6, 0.7, 0.8], "ur5e": [0.3, -1.2, 1.4, -1.8, -1.4, 0.3],
           "stanford": [0.4, 0.7, 0.8, 0.3, 0.9, -0.5], "articulated-6r-spherical-wrist": [0.4, 0.5, -1.1, 0.3, 0.9, -0.5],
           "planar-2r": [0.3, 1.2], "planar-3r": [0.3, 1.2, -0.4], "scara": [0.3, 1.2, 0.1, -0.4]}


def frames(name, q) -> list[np.ndarray]:
    """T_0^0 … T_0^n by the oracle."""
    return [np.eye(4)] + first_principles_link_frames(ORACLES[name], np.asarray(q, float))


def pose(name, q) -> np.ndarray:
    return frames(name, q)[-1]


def bisect(f, lo: float, hi: float) -> float:
    flo = f(lo)
    assert flo * f(hi) < 0, "no sign change to bisect"
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if (f(mid) < 0) == (flo < 0):
            lo, flo = mid, f(mid)
        else:
            hi = mid
    return 0.5 * (lo + hi)


def solve_joint(name, q, joint: int, f, lo: float, hi: float) -> list[float]:
    """q with joint ``joint`` (0-based) set where f(frames) changes sign between lo and hi."""
    q = list(map(float, q))

    def g(value):
        q[joint] = value
        return f(frames(name, q))

    q[joint] = bisect(g, lo, hi)
    return q


def in_shoulder_plane(centre_frame: int):
    """(z0 × z1)·(o_c − o0): the point o_c (a frame's origin) off the plane through axis 1 parallel to axis 2."""
    def f(F):
        return float(np.cross(F[0][:3, 2], F[1][:3, 2]) @ (F[centre_frame][:3, 3] - F[0][:3, 3]))
    return f


def stretched(shoulder: int, elbow: int, wrist: int):
    """((o_e − o_s) × (o_w − o_e))·z_s: the links from the shoulder axis to the elbow axis and on to the wrist point
    turn about the parallel axes; zero when they lie on one line (stretched or folded)."""
    def f(F):
        z = F[shoulder][:3, 2]
        return float(np.cross(F[elbow][:3, 3] - F[shoulder][:3, 3], F[wrist][:3, 3] - F[elbow][:3, 3]) @ z)
    return f


# frames (0-based in frames()): axis i is z_{i-1} through o_{i-1}; the PUMA's wrist centre is o4, the articulated
# arm's o3 (= o4 = o5), the UR's point where axes 5 and 6 meet is o5
def configurations():
    a2, a3 = 0.5, 0.4
    q3 = 1.0
    articulated_shoulder = [0.7, math.atan2(a2 + a3 * math.cos(q3), a3 * math.sin(q3)), q3, 0.3, 0.9, -0.5]  # a2 c2 + a3 c23 = 0
    puma_elbow = solve_joint("puma560", [0.3, -0.4, 0.0, 0.6, 0.7, 0.8], 2, stretched(1, 2, 4), -2.0, 0.0)
    return [
        # (arm, configuration, the degenerate case, the words of the set's title, the number of solutions)
        ("puma560", [0.3, -0.4, 0.5, 0.6, 0.0, 0.8], "wrist", "wrist singularity", 7),
        ("puma560", puma_elbow, "elbow", "elbow singularity", 4),
        ("puma560", solve_joint("puma560", [0.3, 0.0, 0.5, 0.6, 0.7, 0.8], 1, in_shoulder_plane(4), -0.5, 1.5), "shoulder",
         "shoulder singularity", 4),
        ("ur5e", [0.3, -1.2, 1.4, -1.8, 0.0, 0.3], "wrist", "wrist singularity", None),
        ("ur5e", [0.3, -1.2, 0.0, -1.8, -1.4, 0.3], "elbow", "elbow singularity", None),
        ("ur5e", solve_joint("ur5e", [0.3, 0.0, 1.4, -1.8, -1.4, 0.3], 1, in_shoulder_plane(5), -2.5, -1.0), "shoulder",
         "shoulder singularity", None),
        ("stanford", [0.4, 0.7, 0.8, 0.3, 0.0, -0.5], "wrist", "wrist singularity", None),
        ("stanford", [0.4, 0.0, 0.8, 0.3, 0.9, -0.5], "shoulder", "s_{2} = 0", 4),  # the boom along z0
        ("stanford", [0.4, 0.7, 0.0, 0.3, 0.9, -0.5], "boom", "q_{3} = 0", None),  # d3 = 0 (outside the limits)
        ("articulated-6r-spherical-wrist", [0.4, 0.5, -1.1, 0.3, 0.0, -0.5], "wrist", "wrist singularity", 4),  # axis 4 ⟂ the arm plane in all four
        ("articulated-6r-spherical-wrist", [0.4, 0.5, 0.0, 0.3, 0.9, -0.5], "elbow", "elbow singularity", 4),
        ("articulated-6r-spherical-wrist", articulated_shoulder, "shoulder", "shoulder singularity", 4),
        ("planar-2r", [0.6, 0.0], "elbow", "elbow singularity", 1),
        ("planar-2r", [0.6, PI], "elbow", "elbow singularity", 1),
        ("planar-3r", [0.6, 0.0, 0.4], "elbow", "elbow singularity", 1),
        ("scara", [0.6, 0.0, 0.1, 0.4], "elbow", "elbow singularity", 1),
    ]


CONFIGURATIONS = configurations()


@cache
def singularity(name: str) -> dict:
    return derive_kinematics(load_robot(name))["singularity"]


@cache
def arm_and_sets(name: str):
    robot = load_robot(name)
    arm = compiled_robot(robot)
    return arm, sets_of(robot, arm, singularity(name))


def reaches(name: str, q, T) -> bool:
    reached = pose(name, q)
    if name == "planar-2r":  # two joints place the tool point only
        return bool(np.abs(reached[:2, 3] - T[:2, 3]).max() < 1e-9)
    return bool(np.abs(reached - T).max() < 1e-9)


@pytest.mark.parametrize(("name", "q", "case", "words", "count"), CONFIGURATIONS,
                         ids=[f"{c[0]}-{c[2]}-{i}" for i, c in enumerate(CONFIGURATIONS)])
def test_a_target_on_a_singular_set_gives_the_reduced_family_and_names_that_set(name, q, case, words, count):
    arm, sets = arm_and_sets(name)
    T = pose(name, q)
    answer = inverse_kinematics_answer(arm, T=T, sets=sets)
    json.dumps(answer, allow_nan=False)  # no NaN or infinity anywhere
    solutions = answer["solutions"]
    assert solutions and all(reaches(name, s["q"], T) for s in solutions)
    if count is not None:
        assert len(solutions) == count, [s["q"] for s in solutions]
    generic = len(inverse_kinematics(arm, pose(name, GENERIC[name])).solutions)
    assert len(solutions) < generic  # the branches that meet on the set are one solution
    assert answer["degenerate"] == [entry["note"] for entry in answer["degenerate_sets"]]
    entries = [entry for entry in answer["degenerate_sets"] if entry["case"] == case]
    assert len(entries) == 1, answer["degenerate_sets"]
    entry = entries[0]
    assert entry["status"] == "named" and entry["reason"] is None and entry["solutions"]
    assert all(0 <= i < len(solutions) for i in entry["solutions"])
    banner = sets.nearest(q)  # what the singularity analysis (and the page's banner) names at this configuration
    assert banner is not None and banner["distance"] < 1e-6
    assert words in banner["title"] or banner["condition_latex"].startswith(words)
    named = [(s["title"], s["condition_latex"]) for s in entry["singular_sets"]]
    assert (banner["title"], banner["condition_latex"]) == named[0], named


@pytest.mark.parametrize("name", sorted(GENERIC))
def test_a_generic_target_gives_no_degenerate_note(name):
    arm, sets = arm_and_sets(name)
    answer = inverse_kinematics_answer(arm, T=pose(name, GENERIC[name]), sets=sets)
    assert answer["degenerate"] == [] and answer["degenerate_sets"] == []
    assert sets.nearest(GENERIC[name]) is None


def test_every_case_of_the_wrist_arms_is_found_on_its_own_set():
    # the calibration: each case arises on the set whose condition it is (the PUMA's three; the Stanford shoulder on
    # s2 = 0 and, with the boom retracted to d3 = 0, on q3 = 0 too)
    def conditions(name):
        arm, sets = arm_and_sets(name)
        return {case: [sets.sets[i].condition_latex.split(" ")[0] for i in indices] for case, indices in case_sets(arm, sets).items()}

    assert conditions("puma560") == {"elbow": ["0.0203"], "shoulder": ["0.4318"], "wrist": ["s_{5}"]}
    assert conditions("stanford") == {"axis 2": ["q_{3}"], "boom": ["q_{3}"], "shoulder": ["s_{2}", "q_{3}"], "wrist": ["s_{5}"]}
    assert conditions("ur5e") == {"elbow": ["s_{3}"], "shoulder": ["0.425"], "wrist": ["s_{5}"]}


def test_a_target_on_two_sets_names_each_case_its_own():
    # q5 = 0 with the elbow stretched: the configuration is on both sets, each case names the one it is
    q = [0.3, -0.4, 0.0, 0.6, 0.0, 0.8]
    q = solve_joint("puma560", q, 2, stretched(1, 2, 4), -2.0, 0.0)
    arm, sets = arm_and_sets("puma560")
    answer = inverse_kinematics_answer(arm, T=pose("puma560", q), sets=sets)
    titles = {entry["case"]: [s["title"] for s in entry["singular_sets"]] for entry in answer["degenerate_sets"]}
    assert titles == {"wrist": ["wrist singularity"], "elbow": ["elbow singularity"]}
    assert all(reaches("puma560", s["q"], pose("puma560", q)) for s in answer["solutions"])


def test_without_the_singularity_analysis_the_answer_says_so():
    arm, _ = arm_and_sets("puma560")
    T = pose("puma560", [0.3, -0.4, 0.5, 0.6, 0.0, 0.8])
    entry = inverse_kinematics_answer(arm, T=T)["degenerate_sets"][0]
    assert entry["status"] == "unavailable" and entry["singular_sets"] == [] and "not given" in entry["reason"]
    entry = inverse_kinematics_answer(arm, T=T, unavailable="the derivation took too long")["degenerate_sets"][0]
    assert entry["reason"] == "the derivation took too long"
    running = SingularSets([], status="running")  # the staged derivation's singularity part has not arrived
    entry = name_degenerate(arm, inverse_kinematics(arm, T), running)[0]
    assert entry["status"] == "unavailable" and "still running" in entry["reason"]


def test_an_unreachable_target_names_no_set():
    arm, sets = arm_and_sets("planar-2r")
    T = np.eye(4)
    T[0, 3] = 3.0
    entry = inverse_kinematics_answer(arm, T=T, sets=sets)["degenerate_sets"][0]
    assert entry["case"] == "unreachable" and entry["status"] == "none" and entry["singular_sets"] == [] and entry["solutions"] == []
