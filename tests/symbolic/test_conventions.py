"""Standard ↔ modified DH conversion (app.symbolic.conventions): the same arm, the same dynamics.

Random robots come from hypothesis: 1–6 joints, R and P, both directions;
arbitrary numeric twists and offsets (decimals) for up to 3 joints, multiples of
π/2 beyond.  For each: the converted robot's T0^n, times the returned base and
tool transforms, equals the original's, computed by the numeric core
(``NumericRobot``) and by an oracle written here (plain numpy products of
4 × 4 elementary matrices, cells read with sympy); every frame k relates as
stated (original frame k = base · converted frame k · G_k); converting back
gives the same T; and D(q), φ(q) and the Newton–Euler τ of the converted robot
(links re-expressed in the new frames, bodies regrouped) equal the original's.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.model import load_robot, robot_from_spec
from app.numeric.numeric_robot import NumericRobot
from app.symbolic.conventions import convert_convention
from tests.oracles import dh_matrix

from .support import BUILTIN

CONVERSIONS = settings(max_examples=25, deadline=None, derandomize=True, database=None,
                       suppress_health_check=[HealthCheck.too_slow])
TOLERANCE = 1e-9
QUARTER = ["0", "pi/2", "-pi/2", "pi"]


# ---------------------------------------------------------------------------
# the oracle: tests/oracles.py's DH matrices, multiplied here
# ---------------------------------------------------------------------------


def cell_function(text: str, parameters: tuple, variables: tuple):
    """A cell of a (trusted: test-built or dhlab-converted) spec, read with sympy, as a function of q."""
    names = {name: sympy.Symbol(name, real=True) for name in (*dict(parameters), *variables)}
    expr = sympy.sympify(str(text), locals=names).subs({names[k]: v for k, v in parameters})
    return sympy.lambdify([names[v] for v in variables], expr, modules="math")


def oracle_frames(spec: dict, q) -> list[np.ndarray]:
    """T0^1 … T0^n of a spec: A_i = Rz Tz Tx Rx (standard) or Rx Tx Rz Tz (modified), numbers only."""
    parameters = tuple(sorted(spec.get("parameters", {}).items()))
    variables = tuple(j["q"] for j in spec["joints"])
    T, frames = np.eye(4), []
    for joint in spec["joints"]:
        a, alpha, d, theta = (float(cell_function(str(joint[key]), parameters, variables)(*q)) for key in ("a", "alpha", "d", "theta"))
        T = T @ dh_matrix(spec["convention"], a, alpha, d, theta)
        frames.append(T)
    return frames


def matrix_value(matrix, parameters: dict) -> np.ndarray:
    if matrix is None:
        return np.eye(4)
    substitution = {sympy.Symbol(k, real=True): v for k, v in parameters.items()}
    return np.array(matrix.xreplace(substitution).evalf(), dtype=float)


def close(a, b) -> bool:
    return bool(np.allclose(a, b, rtol=TOLERANCE, atol=TOLERANCE))


# ---------------------------------------------------------------------------
# random robots
# ---------------------------------------------------------------------------


def decimal(draw, low, high) -> str:
    return repr(round(draw(st.floats(low, high, allow_nan=False)), 3))


@st.composite
def robot_specs(draw):
    n = draw(st.integers(1, 6))
    convention = draw(st.sampled_from(["standard", "modified"]))
    arbitrary = n <= 3 and draw(st.booleans())  # decimal twists and offsets: the symbolic proof is slower there
    angle = (lambda: decimal(draw, -3.0, 3.0)) if arbitrary else (lambda: draw(st.sampled_from(QUARTER)))
    joints, links, parameters = [], [], {}
    for i in range(1, n + 1):
        kind = draw(st.sampled_from("RP"))
        parameters[f"a{i}"] = round(draw(st.floats(0.0, 1.0)), 3)
        joint = {"type": kind, "q": f"q{i}", "a": f"a{i}", "alpha": angle()}
        if kind == "R":
            joint.update(d=decimal(draw, -0.5, 0.5), theta=f"q{i} + {angle()}")
        else:
            joint.update(d=f"q{i} + {decimal(draw, -0.5, 0.5)}", theta=angle())
        joints.append(joint)
        diagonal = [round(draw(st.floats(0.01, 0.2)), 3) for _ in range(3)]
        off = round(draw(st.floats(-0.005, 0.005)), 4)
        inertia = [[diagonal[0], off, 0], [off, diagonal[1], 0], [0, 0, diagonal[2]]]
        links.append({"mass": repr(round(draw(st.floats(0.1, 3.0)), 3)),
                      "com": [decimal(draw, -0.4, 0.4) for _ in range(3)],
                      "inertia": [[repr(x) for x in row] for row in inertia]})
    gravity = [decimal(draw, -10, 10) for _ in range(3)]
    return {"name": "random", "convention": convention, "joints": joints, "parameters": parameters,
            "links": links, "gravity": gravity}


def configurations(robot, count=3, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield ([rng.uniform(*j.limits) for j in robot.joints], rng.uniform(-2, 2, robot.dof), rng.uniform(-2, 2, robot.dof))


# ---------------------------------------------------------------------------
# checks
# ---------------------------------------------------------------------------


def assert_same_arm(original, conversion) -> None:
    """T0^n, every frame relation, D, φ and τ of the converted robot agree with the original's."""
    converted = conversion.converted
    a, b = NumericRobot.from_robot(original), NumericRobot.from_robot(converted)
    assert conversion.same_T
    for q, qd, qdd in configurations(original):
        values = {**original.parameters, **{v.name: x for v, x in zip(original.joint_variables, q)}}  # G_k may move (coupled a, α)
        base, tool = matrix_value(conversion.base, values), matrix_value(conversion.tool, values)
        G = [matrix_value(g, values) for g in conversion.frame_transforms]
        assert close(a.end_pose(q), base @ b.end_pose(q) @ tool)
        mine = oracle_frames(original.spec, q)
        theirs = oracle_frames(conversion.spec, q)
        assert close(mine[-1], base @ theirs[-1] @ tool)
        for k in range(1, original.dof + 1):
            assert close(a.frames(q)[k - 1], base @ b.frames(q)[k - 1] @ G[k]), k
        if original.has_dynamics:
            assert close(b.inertia_matrix(q), a.inertia_matrix(q))
            assert close(b.gravity_vector(q), a.gravity_vector(q))
            assert close(b.rnea(q, qd, qdd), a.rnea(q, qd, qdd))


@CONVERSIONS
@given(spec=robot_specs())
def test_random_robots_convert_to_the_same_arm_and_back(spec):
    original = robot_from_spec(spec)
    to = "modified" if original.convention == "standard" else "standard"
    there = convert_convention(original, to)
    assert there.converted.convention == to and there.symbolic_proof
    assert (there.tool is None) or to == "modified"
    assert (there.base is None) or to == "standard"
    assert_same_arm(original, there)
    back = convert_convention(there.converted, original.convention)
    assert_same_arm(there.converted, back)
    p = original.parameters
    outer = matrix_value(there.base, p) @ matrix_value(back.base, p)
    inner = matrix_value(back.tool, p) @ matrix_value(there.tool, p)
    for q, _, _ in configurations(original, 2, seed=1):  # original = base · base' · T(round trip) · tool' · tool
        assert close(oracle_frames(spec, q)[-1], outer @ oracle_frames(back.spec, q)[-1] @ inner)
    # the rows come back, but for the twist and offset the table could not hold (now in the tool or base)
    for k, (row, returned) in enumerate(zip(original.joints, back.converted.joints)):
        assert (row.row.d, row.row.theta) == (returned.row.d, returned.row.theta)
        moved = (k == original.dof - 1) if to == "modified" else (k == 0)
        if not moved:
            assert sympy.simplify(row.row.a - returned.row.a) == 0 and sympy.simplify(row.row.alpha - returned.row.alpha) == 0


@pytest.mark.parametrize("robot_id", BUILTIN)
@pytest.mark.parametrize("to", ["standard", "modified"])
def test_every_builtin_robot_converts_to_the_same_arm(robot_id, to):
    robot = load_robot(robot_id)
    conversion = convert_convention(robot, to)
    assert conversion.symbolic_proof and conversion.numeric_error < TOLERANCE
    assert_same_arm(robot, conversion)
    if robot.convention == to:
        assert conversion.spec["joints"] == robot.spec["joints"] and conversion.tool is None and conversion.base is None


def test_standard_to_modified_moves_the_twist_and_offset_to_the_next_row():
    conversion = convert_convention(load_robot("stanford"), "modified")
    rows = [(j["a"], j["alpha"], j["d"], j["theta"]) for j in conversion.spec["joints"]]
    assert rows[0] == ("0", "0", "0", "q1") and rows[1] == ("0", "-pi/2", "d2", "q2") and rows[2] == ("0", "pi/2", "q3", "0")
    assert conversion.tool is None  # a6 = alpha6 = 0: no tool transform is needed
    planar = convert_convention(load_robot("planar-2r"), "modified")
    assert planar.tool == sympy.Matrix([[1, 0, 0, sympy.Symbol("l2", real=True)], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    assert "Craig's A_i moves the twist and offset of row i to the next row" in conversion.explanation
    titles = [step["title"] for step in conversion.steps]
    assert titles[0] == "DH table (standard convention)" and "DH table (modified convention)" in titles
    assert "Which frame is which" in titles and titles[-1] == "The same arm"


def test_modified_to_standard_gives_a_base_transform():
    spec = {"convention": "modified", "joints": [{"type": "R", "a": "l0", "alpha": "pi/2"}, {"type": "R", "a": "l1"}],
            "parameters": {"l0": 0.3, "l1": 0.5}}
    robot = robot_from_spec(spec)
    conversion = convert_convention(robot, "standard")
    assert conversion.base is not None and conversion.tool is None
    assert conversion.base[0, 3] == sympy.Symbol("l0", real=True) and conversion.base[2, 1] == 1  # Rx(pi/2) Tx(l0)
    assert [j["a"] for j in conversion.spec["joints"]] == ["l1", "0"]
    assert_same_arm(robot, conversion)


def test_gravity_turns_with_a_base_transform():
    spec = {"convention": "modified",
            "joints": [{"type": "R", "alpha": "pi/2", "d": "0.2"}, {"type": "P", "a": "0.4", "alpha": "-pi/2", "theta": "0.3"}],
            "links": [{"mass": "2", "com": ["0.1", "0", "0.05"], "inertia": [["0.1", "0", "0"], ["0", "0.2", "0"], ["0", "0", "0.3"]]},
                      {"mass": "1", "com": ["0", "0.1", "-0.2"], "inertia": [["0.05", "0", "0"], ["0", "0.05", "0"], ["0", "0", "0.01"]]}]}
    robot = robot_from_spec(spec)
    conversion = convert_convention(robot, "standard")
    assert conversion.spec["gravity"] != robot.spec["gravity"]  # g in the turned base frame
    assert_same_arm(robot, conversion)


def test_a_twist_that_moves_with_a_joint_puts_the_link_on_a_body():
    """a_1 depends on q2 (a coupled cell): G_1 is not fixed, so link 1's inertial data ride on an extra body."""
    spec = {"joints": [{"type": "R", "a": "0.5 + 0.1*q2", "alpha": "pi/2"}, {"type": "R", "a": "0.4"}],
            "links": [{"mass": "2", "com": ["-0.2", "0.05", "0"], "inertia": [["0.01", "0", "0"], ["0", "0.02", "0"], ["0", "0", "0.03"]]},
                      {"mass": "1", "com": ["-0.2", "0", "0"], "inertia": [["0.01", "0", "0"], ["0", "0.01", "0"], ["0", "0", "0.01"]]}],
            "bodies": [{"name": "motor", "frame": 1, "chain": [{"a": "0.1", "theta": "q2"}], "mass": "0.5"}]}
    robot = robot_from_spec(spec)
    conversion = convert_convention(robot, "modified")
    bodies = conversion.spec["bodies"]
    assert [b["name"] for b in bodies] == ["link 1", "motor"] and bodies[0]["frame"] == 1
    assert conversion.spec["links"][0]["mass"] == "0"
    assert_same_arm(robot, conversion)
