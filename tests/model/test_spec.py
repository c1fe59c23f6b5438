"""Spec validation: every problem located and explained; defaults as documented in docs/spec.md."""

import copy
import math

import pytest

from app.model import SpecError, builtin_robot_ids, load_robot, robot_from_spec
from app.model.spec import MAX_JOINTS, spec_key

PLANAR_2R = {
    "name": "Planar 2R",
    "convention": "standard",
    "joints": [
        {"type": "R", "q": "q1", "a": "l1", "alpha": "0", "d": "0", "theta": "q1", "limits": [-3.14159, 3.14159]},
        {"type": "R", "q": "q2", "a": "l2", "alpha": "0", "d": "0", "theta": "q2"},
    ],
    "parameters": {"l1": 1.0, "l2": 0.8, "m1": 1.0, "m2": 1.0, "lc1": 0.5, "lc2": 0.4, "I1": 0.1, "I2": 0.05, "g": 9.81},
    "links": [
        {"mass": "m1", "com": ["lc1 - l1", "0", "0"], "inertia": [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "I1"]]},
        {"mass": "m2", "com": ["lc2 - l2", "0", "0"], "inertia": [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "I2"]]},
    ],
    "bodies": [],
    "gravity": ["0", "-g", "0"],
}


def problems_of(spec):
    with pytest.raises(SpecError) as error:
        robot_from_spec(spec)
    return [(p.loc, p.msg) for p in error.value.problems]


def test_contract_example_loads():
    robot = robot_from_spec(PLANAR_2R)
    assert robot.dof == 2 and robot.has_dynamics
    assert [q.name for q in robot.joint_variables] == ["q1", "q2"]
    assert robot.joints[1].limits == (-math.pi, math.pi)


@pytest.mark.parametrize("robot_id", builtin_robot_ids())
def test_every_builtin_robot_loads_with_all_parameters(robot_id):
    robot = load_robot(robot_id)
    missing = [s.name for s in robot.parameter_symbols() if s.name not in robot.parameters]
    assert missing == []
    # arms whose maker publishes no inertial data (KUKA, Kinova in DH frames, ABB) have kinematics only
    assert robot.has_dynamics == (robot_id not in {"kuka-iiwa14", "kinova-gen3", "abb-irb120"})


@pytest.mark.parametrize("robot_id", builtin_robot_ids())
def test_every_builtin_home_is_inside_the_limits_and_not_near_a_singularity(robot_id):
    from app.numeric.compile import compile_robot
    from app.numeric.metrics import home_configuration, jacobian_metrics

    model = compile_robot(load_robot(robot_id))
    q = home_configuration(model)
    assert all(lower <= value <= upper for value, (lower, upper) in zip(q, model.limits))
    assert not jacobian_metrics(model, q).near_singular


def test_home_is_one_number_per_joint_inside_its_limits():
    spec = copy.deepcopy(PLANAR_2R)
    assert robot_from_spec({**spec, "home": [0.5, -0.25]}).home == (0.5, -0.25)
    assert robot_from_spec({**spec, "home": [0.5, -0.25]}).spec["home"] == [0.5, -0.25]
    assert "home" not in robot_from_spec(spec).spec  # no home: the canonical spec (a cache key) is unchanged
    assert problems_of({**spec, "home": [0.5]}) == [(("home",), "home must be a list of 2 numbers, one per joint")]
    assert problems_of({**spec, "home": [0.5, 4.0]}) == [
        (("home", 1), "home value 4 of joint 2 is outside its limits [-3.14159, 3.14159]")]
    assert problems_of({**spec, "home": [0.5, "x"]}) == [(("home", 1), "must be a number")]


def test_revolute_joint_without_its_variable_is_located_and_explained():
    spec = copy.deepcopy(PLANAR_2R)
    spec["joints"][1]["theta"] = "q1"
    assert problems_of(spec) == [(("joints", 1, "theta"), "theta of revolute joint 2 must contain its joint variable q2")]


def test_prismatic_joint_needs_its_variable_in_d():
    spec = {"joints": [{"type": "P", "d": "1", "theta": "0"}]}
    assert problems_of(spec) == [(("joints", 0, "d"), "d of prismatic joint 1 must contain its joint variable q1")]


def test_all_problems_are_reported_at_once():
    spec = copy.deepcopy(PLANAR_2R)
    spec["joints"][0]["a"] = "__import__('os')"
    spec["joints"][1]["alpha"] = "foo(1)"
    spec["parameters"]["l1"] = float("nan")
    locations = [loc for loc, _ in problems_of(spec)]
    assert ("joints", 0, "a") in locations and ("joints", 1, "alpha") in locations and ("parameters", "l1") in locations


def test_coupled_drive_is_accepted():
    spec = copy.deepcopy(PLANAR_2R)
    spec["joints"][1]["theta"] = "q2 - q1"
    assert robot_from_spec(spec).joints[1].row.theta.free_symbols == {
        robot_from_spec(PLANAR_2R).joint_variables[0],
        robot_from_spec(PLANAR_2R).joint_variables[1],
    }


@pytest.mark.parametrize(
    "mutate, location, fragment",
    [
        (lambda s: s.update(joints=[PLANAR_2R["joints"][0]] * (MAX_JOINTS + 1)), ("joints",), "at most 8 joints"),
        (lambda s: s.update(joints=[]), ("joints",), "at least one joint"),
        (lambda s: s.update(convention="craig"), ("convention",), "'standard' or 'modified'"),
        (lambda s: s["joints"][0].update(type="X"), ("joints", 0, "type"), "'R' (revolute) or 'P'"),
        (lambda s: s["joints"][0].update(a="x" * 201), ("joints", 0, "a"), "at most 200 characters"),
        (lambda s: s["joints"][0].update(a="q1**65"), ("joints", 0, "a"), "at most 64"),
        (lambda s: s["joints"][0].update(limits=[1, -1]), ("joints", 0, "limits"), "below the upper limit"),
        (lambda s: s["joints"][0].update(limits=[0, float("inf")]), ("joints", 0, "limits", 1), "finite"),
        (lambda s: s["joints"][1].update(q="q1"), ("joints", 1, "q"), "already used by joint 1"),
        (lambda s: s["joints"][0].update(q="q1_dot"), ("joints", 0, "q"), "time derivatives"),
        (lambda s: s["joints"][0].update(jiont=1), ("joints", 0, "jiont"), "unknown key"),
        (lambda s: s.update(gravity=["0", "q1", "0"]), ("gravity",), "must not depend on the joint variables"),
        (lambda s: s.update(gravity=["0", "-g"]), ("gravity",), "list of 3"),
        (lambda s: s.update(links=[PLANAR_2R["links"][0]]), ("links",), "one entry per joint"),
        (lambda s: s["links"][0].update(inertia=[["1", "2", "0"], ["0", "1", "0"], ["0", "0", "1"]]), ("links", 0, "inertia"), "symmetric"),
        (lambda s: s["links"][0].update(mass="-1"), ("links", 0, "mass"), "negative"),
        (lambda s: s["parameters"].update(q1=1.0), ("parameters", "q1"), "joint variable"),
        (lambda s: s["parameters"].update(l1="1.0"), ("parameters", "l1"), "must be a number"),
        (lambda s: s.update(bodies=[{"name": "b", "frame": 5, "mass": "1"}]), ("bodies", 0, "frame"), "from 0 (the base) to 2"),
    ],
)
def test_bad_specs_are_located(mutate, location, fragment):
    spec = copy.deepcopy(PLANAR_2R)
    mutate(spec)
    problems = problems_of(spec)
    assert any(loc == location and fragment in msg for loc, msg in problems), problems


@pytest.mark.parametrize("bad", [None, [], "robot", 3])
def test_non_object_spec(bad):
    assert problems_of(bad)[0][0] == ()


def test_canonical_spec_is_a_stable_content_address():
    a = robot_from_spec(PLANAR_2R)
    reordered = copy.deepcopy(PLANAR_2R)
    reordered["parameters"] = dict(reversed(list(reordered["parameters"].items())))
    reordered["joints"][0]["a"] = " l1 "
    assert spec_key(a) == spec_key(robot_from_spec(reordered))
    changed = copy.deepcopy(PLANAR_2R)
    changed["parameters"]["l1"] = 1.5
    assert spec_key(a) != spec_key(robot_from_spec(changed))


def test_defaults():
    robot = robot_from_spec({"joints": [{"type": "R", "a": "1"}, {"type": "P"}]})
    assert [str(j.variable) for j in robot.joints] == ["q1", "q2"]
    assert str(robot.joints[0].row.theta) == "q1" and str(robot.joints[1].row.d) == "q2"
    assert robot.joints[1].limits == (0.0, 1.0)
    assert [str(g) for g in robot.gravity] == ["0", "0", "-g"] and robot.parameters["g"] == 9.81
    assert robot.links is None and robot.bodies == ()


YAML_NUMBERS = """\
name: YAML 1.2 numbers
joints:
  - {type: R, a: l1, theta: q1, limits: [-1e0, 1e0]}
  - {type: P, d: q2, theta: 0, limits: [.5, 0x10]}
parameters: {l1: 5e-1, k: -1.5E+3}
"""


def test_every_yaml_number_form_reads_as_a_number(tmp_path):
    """YAML 1.2: 5e-1, 1e0, .5 and -1.5E+3 are floats, 0x10 is 16 (PyYAML's YAML 1.1 read the first two as strings)."""
    from app.model.spec import read_spec_file

    path = tmp_path / "numbers.yaml"
    path.write_text(YAML_NUMBERS)
    robot = load_robot(path)
    assert (robot.parameters["l1"], robot.parameters["k"]) == (0.5, -1500.0)
    assert [joint.limits for joint in robot.joints] == [(-1.0, 1.0), (0.5, 16.0)]
    assert read_spec_file(path)["joints"][1]["limits"] == [0.5, 16]


def test_yaml_words_stay_words_and_bad_yaml_is_one_located_line(tmp_path):
    path = tmp_path / "words.yaml"
    path.write_text("joints:\n  - {type: R, a: yes, theta: q1}\nparameters: {yes: 1.0}\n")
    assert str(load_robot(path).joints[0].row.a) == "yes"  # YAML 1.2: only true/false are booleans
    broken = tmp_path / "broken.yaml"
    broken.write_text("joints: [\n")
    with pytest.raises(SpecError) as error:
        load_robot(broken)
    assert "is not valid YAML" in str(error.value) and "\n" not in str(error.value)
