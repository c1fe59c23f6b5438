"""URDF export read back by independent parsers (yourdfpy, Pinocchio), and import ∘ export on shipped arms.

* built-in robots, both conventions: yourdfpy's pose of ``flange`` in ``base_link`` is T0^n (app.numeric), and
  Pinocchio's D and τ (gravity along the URDF root's −z) are the robot's;
* an imported shipped arm, exported and imported again, gives back the same table;
* what URDF cannot hold (coupled drives, extra bodies) is refused with its location.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.export.urdf import urdf_document
from app.model import SpecError, load_robot, parse_expression, robot_from_spec, symbol
from app.numeric.numeric_robot import NumericRobot
from app.symbolic.conventions import convert_convention
from app.symbolic.frames import import_urdf

from .support import ARMS_WITH_INERTIALS, load_yourdfpy, pinocchio_dynamics, random_q, shipped_urdf, urdf_fk

BUILTINS = ["planar-2r", "planar-3r", "cartesian-3p", "articulated-6r-spherical-wrist", "puma560", "stanford", "scara"]


def robots():
    for robot_id in BUILTINS:
        robot = load_robot(robot_id)
        yield pytest.param(robot, id=f"{robot_id}-{robot.convention}")
        other = "modified" if robot.convention == "standard" else "standard"
        yield pytest.param(convert_convention(robot, other).converted, id=f"{robot_id}-{other}")


def limits(robot):
    return [(max(lo, -3.0), min(hi, 3.0)) for lo, hi in (j.limits for j in robot.joints)]


@pytest.mark.parametrize("robot", list(robots()))
def test_exported_urdf_has_the_robots_kinematics_and_dynamics(robot):
    text = urdf_document(robot)
    model = load_yourdfpy(text)
    numeric = NumericRobot.from_robot(robot)
    names = [f"joint_{i}" for i in range(1, robot.dof + 1)]
    for seed in range(4):
        q = random_q(robot.dof, seed, limits(robot))
        base = urdf_fk(model, {}, "base_link")
        pose = np.linalg.inv(base) @ urdf_fk(model, dict(zip(names, q)), "flange")
        np.testing.assert_allclose(pose, numeric.end_pose(q), atol=1e-9, rtol=0)
        if robot.has_dynamics:
            qd, qdd = random_q(robot.dof, seed + 50), random_q(robot.dof, seed + 90)
            D, tau = pinocchio_dynamics(text, names, q, qd, qdd)
            np.testing.assert_allclose(numeric.inertia_matrix(q), D, atol=1e-9, rtol=0)
            np.testing.assert_allclose(numeric.rnea(q, qd, qdd), tau, atol=1e-9, rtol=0)


def _numbers(cells, parameters) -> np.ndarray:
    values = {symbol(k): v for k, v in parameters.items()}
    return np.array([float(parse_expression(str(c)).subs(values)) for c in np.ravel(cells)])


def _table(spec):
    return spec["convention"], spec["joints"], spec["parameters"], spec["gravity"], spec.get("links")


@pytest.mark.parametrize("convention", ["standard", "modified"])
@pytest.mark.parametrize("path, tip", ARMS_WITH_INERTIALS[:5], ids=lambda v: getattr(v, "stem", v))
def test_import_of_an_exported_import_gives_back_the_same_table(path, tip, convention):
    text = shipped_urdf(path)
    first = import_urdf(text, tip, convention)
    exported = urdf_document(robot_from_spec(first["robot"]))
    # the exported file is the same arm as the shipped one: flange in base_link (yourdfpy) = the import's T0^n
    original, written = load_yourdfpy(text), load_yourdfpy(exported)
    base, tool = (np.eye(4) if first[k] is None else np.array([[float(e) for e in row] for row in first[k]["entries"]])
                  for k in ("base", "tool"))
    for seed in range(3):
        q = random_q(len(first["joints"]), seed, [(-3.0, 3.0)] * len(first["joints"]))
        pose = np.linalg.inv(urdf_fk(written, {}, "base_link")) @ urdf_fk(written, {f"joint_{i}": v for i, v in enumerate(q, start=1)}, "flange")
        np.testing.assert_allclose(base @ pose @ tool, urdf_fk(original, dict(zip(first["joints"], q)), first["tip"]), atol=1e-9)
    again = import_urdf(exported, None, convention)
    assert again["tip"] == "flange" and again["same_T"]
    a, b = _table(first["robot"]), _table(again["robot"])
    assert a[0] == b[0] and [{k: j[k] for k in ("type", "a", "alpha", "d", "theta")} for j in a[1]] == \
        [{k: j[k] for k in ("type", "a", "alpha", "d", "theta")} for j in b[1]]
    assert a[2].keys() == b[2].keys() and all(abs(a[2][k] - b[2][k]) < 1e-9 for k in a[2])
    for link_a, link_b in zip(a[4], b[4]):
        for key in ("mass", "com", "inertia"):
            np.testing.assert_allclose(_numbers(link_a[key], a[2]), _numbers(link_b[key], b[2]), atol=1e-9)


@pytest.mark.parametrize("robot_id, where", [("planar-2r-remote", ["joints", 1, "theta"]), ("five-bar-parallelogram", ["bodies"])])
def test_what_urdf_cannot_hold_is_refused_with_its_location(robot_id, where):
    with pytest.raises(SpecError) as caught:
        urdf_document(load_robot(robot_id))
    assert list(caught.value.problems[0].loc) == where
