"""Generated Python and C give the numbers of the numeric core (app.numeric) to 1e-9, for built-in and random robots.

The Python module is written to a temporary directory and imported; the C
sources are compiled with the machine's gcc (``-O2 -shared -fPIC -std=c99
-Wall -Wextra -Werror``) and called through ctypes.  FK (every T0^k), J, D, C,
φ and τ are compared with ``NumericRobot`` (direct algorithms, Newton–Euler
for τ) at random states.
"""

from __future__ import annotations

import pytest

from app import __version__
from app.export import export_derivation
from app.numeric.numeric_robot import NumericRobot

from .support import CLibrary, assert_close, have_gcc, import_module, random_spec, random_states

DYNAMICS = ["planar-2r", "planar-3r", "scara", "stanford", "five-bar-parallelogram"]
KINEMATICS_ONLY = ["articulated-6r-spherical-wrist"]  # its full dynamics take ~30 s to derive
# random robots the symbolic dynamics derives in seconds (constant angle offsets and off-diagonal inertia terms
# make it take minutes: those go in the kinematics-only case)
RANDOM = [(random_spec(11, 2, "standard", twists="float"), True), (random_spec(12, 3, "modified"), True),
          (random_spec(15, 4, "modified", offsets=True, full_inertia=True), False)]
CASES = [(r, True) for r in DYNAMICS] + [(r, False) for r in KINEMATICS_ONLY] + RANDOM
IDS = DYNAMICS + KINEMATICS_ONLY + [spec["name"].replace(" ", "-") for spec, _ in RANDOM]
STATES = 4
needs_gcc = pytest.mark.skipif(not have_gcc(), reason="no gcc on PATH: the generated C cannot be compiled here")


def _robot_id(source) -> str:
    return source if isinstance(source, str) else source["name"]


def expected(direct: NumericRobot, q, qd, qdd, dynamics: bool) -> dict:
    values = {"forward_kinematics": direct.frames(q), "jacobian": direct.jacobian(q)}
    if dynamics:
        values.update(inertia_matrix=direct.inertia_matrix(q), coriolis_matrix=direct.coriolis_matrix(q, qd),
                      gravity_vector=direct.gravity_vector(q), joint_torques=direct.rnea(q, qd, qdd))
    return values


@pytest.mark.parametrize("source, dynamics", CASES, ids=IDS)
def test_generated_python_matches_the_numeric_core(source, dynamics, answers, tmp_path):
    robot, kinematics, dynamics_answer = answers(source, dynamics)
    export = export_derivation(robot, "python", kinematics, dynamics_answer, _robot_id(source))
    (name, text), = export.files.items()
    assert "import sympy" not in text and text.count("\nimport ") == 2  # math and numpy only
    (tmp_path / name).write_text(text)
    module = import_module(tmp_path / name)
    assert module.DOF == robot.dof and module.CONVENTION == robot.convention
    assert set(module.DEFAULT_PARAMETERS) <= set(module.PARAMETERS)
    direct = NumericRobot.from_robot(robot)
    for q, qd, qdd in random_states(robot, STATES, seed=3):
        arguments = {"forward_kinematics": (q,), "jacobian": (q,), "inertia_matrix": (q,), "coriolis_matrix": (q, qd),
                     "gravity_vector": (q,), "joint_torques": (q, qd, qdd)}
        for function, value in expected(direct, q, qd, qdd, dynamics_answer is not None).items():
            assert_close(getattr(module, function)(*arguments[function]), value, function)
    if dynamics_answer is None:
        assert not hasattr(module, "inertia_matrix")


@needs_gcc
@pytest.mark.parametrize("source, dynamics", CASES, ids=IDS)
def test_generated_c_matches_the_numeric_core(source, dynamics, answers, tmp_path):
    robot, kinematics, dynamics_answer = answers(source, dynamics)
    export = export_derivation(robot, "c", kinematics, dynamics_answer, _robot_id(source))
    library = CLibrary(tmp_path, export.files, robot.dof)
    n = robot.dof
    direct = NumericRobot.from_robot(robot)
    for q, qd, qdd in random_states(robot, STATES, seed=4):
        want = expected(direct, q, qd, qdd, dynamics_answer is not None)
        assert_close(library.call("forward_kinematics", 16 * n, q).reshape(n, 4, 4), want["forward_kinematics"], "T")
        assert_close(library.call("jacobian", 6 * n, q).reshape(6, n), want["jacobian"], "J")
        if dynamics_answer is None:
            assert not library.has("inertia_matrix")
            continue
        assert_close(library.call("inertia_matrix", n * n, q).reshape(n, n), want["inertia_matrix"], "D")
        assert_close(library.call("coriolis_matrix", n * n, q, qd).reshape(n, n), want["coriolis_matrix"], "C")
        assert_close(library.call("gravity_vector", n, q), want["gravity_vector"], "phi")
        assert_close(library.call("joint_torques", n, q, qd, qdd), want["joint_torques"], "tau")


def test_parameters_can_be_overridden_in_python_and_c(answers, tmp_path):
    robot, kinematics, dynamics = answers("planar-2r")
    changed = {"l1": 1.7, "m2": 2.5, "lc2": 0.3}
    direct = NumericRobot.from_robot(robot, changed)
    module_text = export_derivation(robot, "python", kinematics, dynamics, "planar-2r").files["planar_2r.py"]
    (tmp_path / "planar_2r.py").write_text(module_text)
    module = import_module(tmp_path / "planar_2r.py")
    q, qd, qdd = [0.3, -1.1], [0.5, 0.2], [-0.4, 1.0]
    assert_close(module.forward_kinematics(q, changed), direct.frames(q))
    assert_close(module.joint_torques(q, qd, qdd, changed), direct.rnea(q, qd, qdd))
    with pytest.raises(ValueError, match="unknown parameter"):
        module.jacobian(q, {"nope": 1.0})
    with pytest.raises(ValueError, match="must have 2 values"):
        module.jacobian([0.1])
    if not have_gcc():
        pytest.skip("no gcc on PATH: the C half of this test needs it")
    library = CLibrary(tmp_path, export_derivation(robot, "c", kinematics, dynamics, "planar-2r").files, 2)
    params = library.defaults()
    assert params.l1 == robot.parameters["l1"] and params.g == pytest.approx(9.81)
    for name, value in changed.items():
        setattr(params, name, value)
    assert_close(library.call("joint_torques", 2, q, qd, qdd, params=params), direct.rnea(q, qd, qdd))
    assert_close(library.call("forward_kinematics", 32, q, params=params).reshape(2, 4, 4), direct.frames(q))


def test_names_that_clash_with_the_generated_code_are_renamed(answers, tmp_path):
    """Symbols called like the code's own names (p, math, np, x0, pow, abs, int, q) still give the right numbers."""
    spec = {
        "name": "clash",
        "joints": [{"type": "R", "q": "p", "a": "math", "d": "x0"}, {"type": "P", "q": "np", "a": "pow", "alpha": "pi/2", "theta": "int"}],
        "parameters": {"math": 0.7, "x0": 0.2, "pow": 0.4, "int": 0.3, "abs": 2.0, "q": 1.5, "M_PI": 0.25},
        "links": [
            {"mass": "abs", "com": ["-math/2", "0", "M_PI"], "inertia": [["0.01", "0", "0"], ["0", "0.02", "0"], ["0", "0", "q"]]},
            {"mass": "1", "com": ["0", "0", "-0.1"], "inertia": [["0.01", "0", "0"], ["0", "0.01", "0"], ["0", "0", "0.01"]]},
        ],
    }
    robot, kinematics, dynamics = answers(spec)
    direct = NumericRobot.from_robot(robot)
    files = export_derivation(robot, "python", kinematics, dynamics, "clash").files
    (tmp_path / "clash.py").write_text(files["clash.py"])
    module = import_module(tmp_path / "clash.py")
    q, qd, qdd = [0.4, 0.3], [0.1, -0.2], [0.3, 0.5]
    assert_close(module.jacobian(q), direct.jacobian(q))
    assert_close(module.joint_torques(q, qd, qdd), direct.rnea(q, qd, qdd))
    assert_close(module.joint_torques(q, qd, qdd, {"abs": 3.0}), NumericRobot.from_robot(robot, {"abs": 3.0}).rnea(q, qd, qdd))
    if have_gcc():
        library = CLibrary(tmp_path, export_derivation(robot, "c", kinematics, dynamics, "clash").files, 2)
        assert_close(library.call("joint_torques", 2, q, qd, qdd), direct.rnea(q, qd, qdd))
        assert_close(library.call("jacobian", 12, q).reshape(6, 2), direct.jacobian(q))


def test_a_robot_without_links_exports_kinematics_only(answers, tmp_path):
    robot, kinematics, dynamics = answers({"name": "one link", "joints": [{"type": "R", "a": "l"}], "parameters": {"l": 2.0}})
    assert dynamics is None
    text = export_derivation(robot, "python", kinematics, None).files["one_link.py"]
    assert "def jacobian(" in text and "def inertia_matrix(" not in text and "no links" in text
    header = export_derivation(robot, "c", kinematics, None).files["one-link.h"]
    assert "dhlab_one_link_jacobian(" in header and "inertia_matrix" not in header


def test_generated_code_says_what_made_it(answers):
    robot, kinematics, dynamics = answers("scara")
    text = export_derivation(robot, "python", kinematics, dynamics, "scara").files["scara.py"]
    header = text.split('"""')[1]
    assert "SCARA" in header and "modified DH convention" in header and f"dhlab {__version__}" in header
    files = export_derivation(robot, "c", kinematics, dynamics, "scara").files
    assert list(files) == ["scara.h", "scara.c"]
    assert "#include <math.h>" in files["scara.c"] and '#include "scara.h"' in files["scara.c"]
    assert "void dhlab_scara_jacobian(const double q[4], const dhlab_scara_params *p, double J[24]);" in files["scara.h"]
    assert "modified DH convention" in files["scara.h"]
