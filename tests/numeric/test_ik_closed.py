"""Inverse kinematics in closed form (app.numeric.ik_closed), checked against independent references.

* forward kinematics of every solution by the textbook DH product (numeric_support.Reference, not the app);
* the known number of solutions in general position (8 for a 6R or RRP arm with a spherical wrist, 2 for planar arms);
* Robotics Toolbox: the PUMA 560's analytic ``ikine_a`` (all eight configurations, with their l/r u/d n/f names),
  and ``ikine_LM`` started near each of our solutions converging back to it on the other arms;
* degenerate targets on each singular set: the documented reduced family, no NaN.
"""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import sympy

from app.model import load_robot
from app.model.expressions import symbol
from app.numeric import NumericRobot
from app.numeric.ik_closed import check_pose, inverse_kinematics

try:
    from tests.numeric.numeric_support import Reference, oracles
except ModuleNotFoundError:  # pragma: no cover
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from numeric_support import Reference, oracles

SIX_AXIS = ["puma560", "articulated-6r-spherical-wrist", "stanford", "abb-irb120"]
PLANAR = ["planar-2r", "planar-3r", "planar-2r-remote", "five-bar-parallelogram"]
POSITION_ROWS = {"planar-2r": 2, "planar-2r-remote": 2, "five-bar-parallelogram": 2}  # x, y only: compare positions

_arms: dict[str, tuple[NumericRobot, Reference, object]] = {}


def arm_of(name: str):
    if name not in _arms:
        robot = load_robot(name)
        _arms[name] = (NumericRobot.from_robot(robot), Reference(robot), robot)
    return _arms[name]


def wrapped(a, b) -> float:
    """The largest joint difference, angles of revolute joints taken modulo 2π."""
    return float(np.max(np.abs(np.angle(np.exp(1j * (np.asarray(a, float) - np.asarray(b, float)))))))


def distance(arm: NumericRobot, a, b) -> float:
    d = np.asarray(a, float) - np.asarray(b, float)
    revolute = np.array(arm.joint_types) == "R"
    d = np.where(revolute, np.angle(np.exp(1j * d)), d)
    return float(np.max(np.abs(d)))


def random_configuration(arm: NumericRobot, ref: Reference, rng, sigma_floor: float = 1e-2):
    """A configuration within the limits (revolute joints within ±2.5 rad of the middle) away from the singular sets."""
    lower, upper = np.array(arm.limits).T
    middle, half = (lower + upper) / 2, (upper - lower) / 2
    span = np.where(np.array(arm.joint_types) == "R", np.minimum(half, 2.5), half)
    rows = list(arm.task_rows)
    for _ in range(200):
        q = middle + span * rng.uniform(-0.95, 0.95, arm.n)
        if np.linalg.svd(ref.tool_jacobian(q)[rows], compute_uv=False).min() > sigma_floor:
            return q
    raise AssertionError("no configuration in general position")  # pragma: no cover


def assert_reaches(name: str, ref: Reference, q, T):
    """FK(q) = T to 1e-9 by the textbook DH product (positions only for the planar 2R arms)."""
    reached = ref.frames(q)[-1]
    assert np.all(np.isfinite(q))
    if name in POSITION_ROWS:
        assert np.abs(reached[:2, 3] - T[:2, 3]).max() < 1e-9, (q, reached, T)
    else:
        assert np.abs(reached - T).max() < 1e-9, (q, reached, T)


# -- FK(IK(T)) = T, and the count ----------------------------------------------------------------------
@pytest.mark.parametrize("name", SIX_AXIS + PLANAR)
def test_every_solution_reaches_the_target_and_the_generating_one_is_among_them(name):
    arm, ref, _ = arm_of(name)
    rng = np.random.default_rng(sum(map(ord, name)))
    expected = 8 if name in SIX_AXIS else 2
    for _ in range(8):
        q = random_configuration(arm, ref, rng)
        T = ref.frames(q)[-1]
        result = inverse_kinematics(arm, T)
        assert result.method == "closed-form" and result.degenerate == ()
        assert len(result.solutions) == expected, [s.q for s in result.solutions]
        for solution in result.solutions:
            assert_reaches(name, ref, solution.q, T)
            assert solution.residual < 1e-9
            lower, upper = np.array(arm.limits).T
            assert solution.within_limits == bool(np.all(np.array(solution.q) >= lower - 1e-12) and np.all(np.array(solution.q) <= upper + 1e-12))
        assert min(distance(arm, s.q, q) for s in result.solutions) < 1e-7, "the configuration T came from is a solution"
        pairwise = [distance(arm, a.q, b.q) for i, a in enumerate(result.solutions) for b in result.solutions[i + 1:]]
        assert min(pairwise) > 1e-6, "the solutions are distinct"
        names = {tuple(sorted(s.branch.items())) for s in result.solutions}
        assert len(names) == expected, "each solution has its own branch names"


def test_the_stanford_boom_reversed_solutions_lie_outside_the_limits():
    arm, ref, _ = arm_of("stanford")
    q = np.array([0.4, 0.7, 0.8, 0.3, 0.9, -0.5])
    result = inverse_kinematics(arm, ref.frames(q)[-1])
    for solution in result.solutions:
        assert (solution.branch["boom"] == "forward") == (solution.q[2] > 0)
        if solution.branch["boom"] == "reversed":
            assert solution.q[2] < arm.limits[2][0] and not solution.within_limits  # d3 < 0: the boom cannot go there
    generating = [s for s in result.solutions if distance(arm, s.q, q) < 1e-9]
    assert len(generating) == 1 and generating[0].within_limits and generating[0].branch["boom"] == "forward"


# -- an independent solver ----------------------------------------------------------------------------
def rtb_of(robot):
    """Robotics Toolbox's DHRobot for a built-in robot (oracles.rtb_robot: joint i drives θ_i or d_i with offset)."""
    q = robot.joint_variables
    zero = dict.fromkeys(q, 0)
    values = {symbol(k): sympy.Float(v) for k, v in robot.parameters.items()}

    def number(cell):
        return float(sympy.sympify(cell).xreplace(values).xreplace(zero))

    rows = [j.row for j in robot.joints]
    n = len(rows)
    r = oracles.NumericDHRobot(
        convention=robot.convention, types=[j.type for j in robot.joints],
        a=[number(row.a) for row in rows], alpha=[number(row.alpha) for row in rows],
        d=[number(row.d) for row in rows], theta=[number(row.theta) for row in rows],
        mass=[0.0] * n, com=[[0.0] * 3] * n, inertia=[np.zeros((3, 3))] * n,
    )
    oracle = oracles.rtb_robot(r)
    for link, joint in zip(oracle.links, robot.joints):
        link.qlim = [float(x) for x in joint.limits]  # RTB asks for them with a prismatic joint
    return oracle


def test_the_puma_matches_robotics_toolbox_analytic_solution_with_its_configuration_names():
    import roboticstoolbox as rtb

    puma = rtb.models.DH.Puma560()  # its base sits d1 = 0.67183 m below the shoulder; ours at the shoulder
    lift = np.eye(4)
    lift[2, 3] = puma.links[0].d
    arm, ref, _ = arm_of("puma560")
    names = {"l": ("shoulder", "left"), "r": ("shoulder", "right"), "u": ("elbow", "up"), "d": ("elbow", "down"),
             "n": ("wrist", "noflip"), "f": ("wrist", "flip")}
    rng = np.random.default_rng(560)
    for _ in range(5):
        T = ref.frames(random_configuration(arm, ref, rng))[-1]
        ours = inverse_kinematics(arm, T).solutions
        matched = set()
        for config in ("lun", "luf", "ldn", "ldf", "run", "ruf", "rdn", "rdf"):
            theirs = puma.ikine_a(lift @ T, config=config)
            assert theirs.success
            same = [i for i, s in enumerate(ours) if wrapped(s.q, theirs.q) < 1e-7]
            assert len(same) == 1, (config, theirs.q)
            assert ours[same[0]].branch == dict(names[c] for c in config)
            matched.add(same[0])
        assert len(matched) == 8


@pytest.mark.parametrize("name", ["articulated-6r-spherical-wrist", "stanford", "abb-irb120", "planar-3r"])
def test_robotics_toolbox_ikine_lm_from_near_each_solution_converges_to_it(name):
    arm, ref, robot = arm_of(name)
    oracle = rtb_of(robot)
    rng = np.random.default_rng(7)
    mask = [1, 1, 0, 0, 0, 1] if name == "planar-3r" else [1] * 6
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in range(2):
            T = ref.frames(random_configuration(arm, ref, rng, sigma_floor=0.05))[-1]
            assert np.abs(oracle.fkine(np.zeros(arm.n)).A - ref.frames(np.zeros(arm.n))[-1]).max() < 1e-12  # the same arm
            for solution in inverse_kinematics(arm, T).solutions:
                start = np.array(solution.q) + rng.uniform(-0.03, 0.03, arm.n)
                found = oracle.ikine_LM(T, q0=start, slimit=1, ilimit=200, tol=1e-14, mask=mask, joint_limits=False)
                assert found.success, (solution, found.reason)
                assert distance(arm, found.q, solution.q) < 1e-6, (found.q, solution.q)


# -- the Universal Robots family (axes 2, 3, 4 parallel) ---------------------------------------------------
def rtb_solutions(oracle, T, rng, seeds: int) -> list[np.ndarray]:
    """Distinct solutions RTB's ikine_LM finds from random seeds (its tolerance leaves them ~1e-6 off: 1e-4 apart)."""
    found: list[np.ndarray] = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in range(seeds):
            result = oracle.ikine_LM(T, q0=rng.uniform(-math.pi, math.pi, 6), slimit=1, ilimit=300, tol=1e-14, joint_limits=False)
            if result.success and not any(wrapped(result.q, f) < 1e-4 for f in found):
                found.append(np.array(result.q))
    return found


@pytest.mark.parametrize("name", ["ur5e", "ur20"])
def test_universal_robots_arms_have_every_solution_in_closed_form(name):
    arm, ref, robot = arm_of(name)
    oracle = rtb_of(robot)
    rng = np.random.default_rng(20)
    for _ in range(3):
        q = random_configuration(arm, ref, rng, sigma_floor=0.05)
        T = ref.frames(q)[-1]
        result = inverse_kinematics(arm, T)
        assert result.method == "closed-form" and result.degenerate == ()
        assert len(result.solutions) in (2, 4, 6, 8)  # the planar sub-problem is reachable on 1 to 4 (θ1, θ5) branches
        for solution in result.solutions:
            assert_reaches(name, ref, solution.q, T)
        assert min(distance(arm, s.q, q) for s in result.solutions) < 1e-7
        assert len({tuple(sorted(s.branch.items())) for s in result.solutions}) == len(result.solutions)
        for theirs in rtb_solutions(oracle, T, rng, 30):  # nothing an independent search finds is missing
            assert min(wrapped(theirs, s.q) for s in result.solutions) < 1e-4, theirs


def test_the_ur5e_home_pose_has_eight_solutions_and_rtb_finds_the_same_eight():
    arm, ref, robot = arm_of("ur5e")
    T = ref.frames(np.array([0.3, -1.2, 1.4, -1.8, -1.4, 0.3]))[-1]
    ours = inverse_kinematics(arm, T).solutions
    theirs = rtb_solutions(rtb_of(robot), T, np.random.default_rng(0), 80)
    assert len(ours) == 8 and len(theirs) == 8
    assert all(min(wrapped(t, s.q) for t in theirs) < 1e-4 for s in ours)


def test_ur5e_with_s5_zero_gives_theta6_free():
    result = solve_degenerate("ur5e", [0.3, -1.2, 1.4, -1.8, 0.0, 0.3])
    assert any("s5 = 0" in note and "θ6 is free" in note for note in result.degenerate), result.degenerate
    assert any(s.q[5] == 0.0 for s in result.solutions)


@pytest.mark.parametrize("name", ["ur5e", "ur20"])
@pytest.mark.parametrize("q", [[2.45, 2.0, -0.1, -1.7, math.pi, 2.7], [-0.4, 2.9, 0.0, -0.5, math.pi, 3.1]])
def test_ur_with_s5_zero_where_theta6_zero_is_out_of_reach_still_gives_the_family(name, q):
    # s5 = 0 leaves θ6 free, but θ6 = 0 would put the point of axis 4 beyond the two links: another member is given
    result = solve_degenerate(name, q)  # solutions that reach the pose of q, by the textbook DH product
    assert any("s5 = 0" in note for note in result.degenerate) and not any("unreachable" in note for note in result.degenerate)
    on = [s for s in result.solutions if s.branch["wrist"] == "singular"]
    assert on and all(s.q[5] != 0.0 for s in on)
    assert any(wrapped(s.q[:1], q[:1]) < 1e-9 for s in on)  # the shoulder of q


# -- degenerate targets --------------------------------------------------------------------------------
def solve_degenerate(name: str, q):
    arm, ref, _ = arm_of(name)
    T = ref.frames(np.asarray(q, float))[-1]
    result = inverse_kinematics(arm, T)
    assert result.method == "closed-form" and result.solutions
    for solution in result.solutions:
        assert all(math.isfinite(x) for x in solution.q)
        assert_reaches(name, ref, solution.q, T)
    return result


@pytest.mark.parametrize("name", SIX_AXIS)
def test_s5_zero_gives_one_representative_where_axes_4_and_6_align(name):
    q = {"stanford": [0.4, 0.7, 0.8, 0.3, 0.0, -0.5]}.get(name, [0.4, 0.5, -1.1, 0.3, 0.0, -0.5])
    result = solve_degenerate(name, q)
    assert any("s5 = 0" in note for note in result.degenerate), result.degenerate
    _, ref, _ = arm_of(name)
    arm_branches: dict[tuple, list] = {}
    for solution in result.solutions:
        frames = ref.frames(solution.q)  # standard DH: axis 4 is z3, axis 6 is z5
        aligned = np.linalg.norm(np.cross(frames[2][:3, 2], frames[4][:3, 2])) < 1e-9
        assert aligned == (solution.branch["wrist"] == "singular"), solution
        if aligned:
            assert solution.q[5] == 0.0  # the representative of the family θ4 ± θ6 = const
        arm_branches.setdefault(tuple(v for k, v in sorted(solution.branch.items()) if k != "wrist"), []).append(aligned)
    assert len(arm_branches) == 4  # shoulder × elbow (or boom)
    # an arm branch whose wrist is aligned has one solution (the flip merges), the others keep both
    assert all(flags in ([True], [False, False]) for flags in arm_branches.values()), arm_branches
    assert [True] in arm_branches.values()


def test_stretched_elbow_merges_elbow_up_and_down():
    result = solve_degenerate("articulated-6r-spherical-wrist", [0.4, 0.5, 0.0, 0.3, 0.9, -0.5])
    assert any("D = ±1" in note for note in result.degenerate), result.degenerate
    assert len(result.solutions) == 4  # shoulder × wrist


def test_wrist_centre_on_axis_1_leaves_theta1_free():
    _, _, robot = arm_of("articulated-6r-spherical-wrist")
    a2, a3 = robot.parameters["a2"], robot.parameters["a3"]
    q3 = 1.0
    q2 = math.atan2(a2 + a3 * math.cos(q3), a3 * math.sin(q3))  # a2 c2 + a3 c23 = 0: the wrist centre above the base
    result = solve_degenerate("articulated-6r-spherical-wrist", [0.7, q2, q3, 0.3, 0.9, -0.5])
    assert any("axis 1" in note and "θ1 is free" in note for note in result.degenerate), result.degenerate
    assert {s.q[0] for s in result.solutions} == {0.0}
    assert len(result.solutions) == 4  # elbow × wrist, at the representative θ1 = 0


def test_planar_2r_stretched_has_one_solution():
    result = solve_degenerate("planar-2r", [0.6, 0.0])
    assert len(result.solutions) == 1 and any("D = ±1" in note for note in result.degenerate)


def test_an_unreachable_pose_has_no_solution_and_says_so():
    arm, ref, _ = arm_of("puma560")
    T = ref.frames(np.zeros(6))[-1]
    T[0, 3] += 5.0
    result = inverse_kinematics(arm, T)
    assert result.solutions == () and any("unreachable" in note for note in result.degenerate)


# -- the numeric fallback ------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["panda", "kuka-iiwa14", "kinova-gen3"])  # seven axes: redundant
def test_arms_without_a_closed_form_get_distinct_numeric_solutions(name):
    arm, ref, _ = arm_of(name)
    rng = np.random.default_rng(3)
    q = random_configuration(arm, ref, rng, sigma_floor=0.05)
    T = ref.frames(q)[-1]
    result = inverse_kinematics(arm, T, hint=q + 0.05)
    assert result.method == "numeric" and result.solutions
    rows = list(arm.task_rows)
    for solution in result.solutions:
        reached = ref.frames(solution.q)[-1]
        assert np.abs(reached[:3, 3] - T[:3, 3]).max() < 1e-9
        if len(rows) == 6:
            assert np.abs(reached - T).max() < 1e-9
        assert solution.within_limits and solution.branch == {}
    pairwise = [distance(arm, a.q, b.q) for i, a in enumerate(result.solutions) for b in result.solutions[i + 1:]]
    assert not pairwise or min(pairwise) > 1e-7
    if arm.n == len(rows):  # not redundant: the hint's neighbourhood leads back to q
        assert min(distance(arm, s.q, q) for s in result.solutions) < 1e-6


# -- bad input ------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("T", "message"), [
    (np.eye(3), "4 × 4"),
    ([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]], "last row"),
    (np.diag([1.0, 1.0, -1.0, 1.0]), "not a rotation"),
    ([[float("nan")] * 4] * 4, "finite"),
    ("eye", "4 × 4"),
])
def test_a_bad_target_is_a_clear_error(T, message):
    with pytest.raises(ValueError, match=message):
        check_pose(T)


# -- any table with the structure ----------------------------------------------------------------------
def random_wrist_arm(rng, convention: str) -> dict:
    """A random six-axis table: axes 2 ∥ 3, any other twists and offsets, axes 4, 5, 6 meeting (either convention)."""
    def length():
        return repr(float(rng.uniform(-0.6, 0.6)))

    def twist():
        return repr(float(rng.choice([-1, 1]) * rng.uniform(0.3, 2.8)))

    if convention == "standard":  # row i: a_i, α_i, d_i; axis i+1 = z_i
        cells = [(length(), twist(), length()), (length(), "0", length()), (length(), twist(), length()),
                 ("0", twist(), length()), ("0", twist(), "0"), (length(), twist(), length())]
    else:  # row i: a_{i-1}, α_{i-1}, d_i; axis i = z_i
        cells = [(length(), twist(), length()), (length(), twist(), length()), (length(), "0", length()),
                 (length(), twist(), length()), ("0", twist(), "0"), ("0", twist(), length())]
    joints = [{"type": "R", "q": f"q{i}", "a": a, "alpha": alpha, "d": d,
               "theta": f"q{i} + {float(rng.uniform(-1, 1))!r}", "limits": [-math.pi, math.pi]}
              for i, (a, alpha, d) in enumerate(cells, start=1)]
    return {"name": "random wrist arm", "convention": convention, "joints": joints, "parameters": {}}


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_any_table_with_a_spherical_wrist_after_an_elbow_is_solved_in_closed_form(convention):
    rng = np.random.default_rng(6 if convention == "standard" else 66)
    for _ in range(10):
        robot = load_robot(random_wrist_arm(rng, convention))
        arm, ref = NumericRobot.from_robot(robot), Reference(robot)
        q = random_configuration(arm, ref, rng)
        T = ref.frames(q)[-1]
        result = inverse_kinematics(arm, T)
        assert result.method == "closed-form" and "spherical wrist" in result.structure
        assert len(result.solutions) in (2, 4, 6, 8)
        for solution in result.solutions:
            assert np.abs(ref.frames(solution.q)[-1] - T).max() < 1e-9
        assert min(distance(arm, s.q, q) for s in result.solutions) < 1e-7


def test_random_tables_never_crash_and_every_answer_reaches_the_target():
    """Random 1–6 joint tables (R and P, twists of π/2 or not, offsets, coupled drives θ_i = q_i − q_{i−1}): closed form
    or numeric, every solution reaches T on the task rows and a closed-form answer contains the generating q."""
    rng = np.random.default_rng(2026)
    closed = 0
    for trial in range(40):
        planar = trial % 4 == 0  # every fourth: a planar 2R/3R (offsets, couplings) that has a closed form
        n = int(rng.integers(2, 4)) if planar else int(rng.integers(1, 7))
        joints = []
        for i in range(1, n + 1):
            kind = "R" if planar or rng.random() < 0.8 else "P"
            twist = "0" if planar else str(float(rng.choice([0.0, math.pi / 2, -math.pi / 2, rng.uniform(-3, 3)])))
            a = float(rng.uniform(0.2, 0.8)) if planar else float(rng.choice([0.0, rng.uniform(-0.5, 0.5)]))
            joint = {"type": kind, "q": f"q{i}", "a": str(a), "alpha": twist}
            if kind == "R":
                coupled = i > 1 and rng.random() < 0.2
                joint.update(theta=f"q{i} - q{i - 1}" if coupled else f"q{i} + {float(rng.uniform(-1, 1))!r}",
                             d=str(float(rng.choice([0.0, rng.uniform(-0.5, 0.5)]))), limits=[-math.pi, math.pi])
            else:
                joint.update(d=f"q{i} + 0.1", theta=str(float(rng.choice([0.0, math.pi / 2]))), limits=[0.0, 1.0])
            joints.append(joint)
        convention = "standard" if planar else str(rng.choice(["standard", "modified"]))  # a modified 2R ends at its elbow
        robot = load_robot({"name": "random", "convention": convention, "joints": joints, "parameters": {}})
        arm, ref = NumericRobot.from_robot(robot), Reference(robot)
        lower, upper = np.array(arm.limits).T
        q = rng.uniform(lower, upper)
        T = ref.frames(q)[-1]
        result = inverse_kinematics(arm, T, hint=q)
        assert result.solutions, (trial, joints)
        closed += result.method == "closed-form"
        rows = list(arm.task_rows)
        for solution in result.solutions:
            assert all(math.isfinite(x) for x in solution.q) and math.isfinite(solution.residual)
            reached = ref.frames(solution.q)[-1]
            position = [r for r in rows if r < 3]
            assert np.abs(reached[position, 3] - T[position, 3]).max(initial=0.0) < 1e-9, (trial, joints, solution)
        if result.method == "closed-form":
            assert min(distance(arm, s.q, q) for s in result.solutions) < 1e-7
    assert closed >= 10  # the planar ones (at least)
