"""The dhlab command as a user runs it: real subprocesses, exit codes, one-line errors."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest
import yaml

from app.model import load_robot


def run(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "app.cli", *args], capture_output=True, text=True, timeout=timeout, check=False)


def test_robots_lists_every_builtin():
    result = run("robots")
    assert result.returncode == 0
    for robot_id in ("planar-2r", "puma560", "scara", "five-bar-parallelogram"):
        assert robot_id in result.stdout


def test_derive_text_uses_textbook_shorthand():
    result = run("derive", "articulated-6r-spherical-wrist")
    assert result.returncode == 0, result.stderr
    assert "c234" in result.stdout and "s5" in result.stdout
    assert "wrist singularity" in result.stdout


def test_derive_text_prints_the_decimals_of_the_table():
    """Issue 18: the PUMA typed in metres reads in metres, its det J factors in the user's scale."""
    result = run("derive", "puma560")
    assert result.returncode == 0, result.stderr
    assert "0.15005*s1" in result.stdout and "0.0203*c1*c23" in result.stdout
    factors = next(line for line in result.stdout.splitlines() if line.startswith("factors: "))
    assert all(term in factors for term in ("-0.4318*s23", "0.4318*c2", "0.0203*c23", "0.0203*s3 + 0.4318*c3", "s5"))
    for fraction in ("2159/5000", "203/10000", "3001/20000", "/100000"):
        assert fraction not in result.stdout
    assert not re.search(r"(?<![.\d])4318\*", result.stdout)  # no factor scaled up to integers


def test_derive_json_has_the_contract_shape():
    result = run("derive", "planar-2r", "--dynamics", "--format", "json")
    data = json.loads(result.stdout)
    assert set(data) == {"kinematics", "dynamics"}
    assert {"joint_variables", "A", "T", "jacobian", "singularity", "steps"} <= set(data["kinematics"])
    assert {"D", "christoffel", "C", "V", "phi", "tau", "steps"} <= set(data["dynamics"])


def test_derive_latex_is_one_display_per_step():
    result = run("derive", "planar-2r", "--format", "latex")
    assert result.returncode == 0
    assert result.stdout.count("\\[") == result.stdout.count("\\]") > 5


@pytest.mark.parametrize("form", [["--q=-0.5,1.2"], ["--q", "-0.5,1.2"]])
def test_negative_vectors_work_both_ways(form):
    result = run("evaluate", "planar-2r", *form, "--format", "json")
    assert result.returncode == 0, result.stderr
    T = np.array(json.loads(result.stdout)["T"])
    q1, q2 = -0.5, 1.2
    l1, l2 = 1.0, 0.8  # the contract's planar-2r parameters, restated here
    assert T[0, 3] == pytest.approx(l1 * np.cos(q1) + l2 * np.cos(q1 + q2))
    assert T[1, 3] == pytest.approx(l1 * np.sin(q1) + l2 * np.sin(q1 + q2))


def test_evaluate_accepts_constant_expressions():
    result = run("evaluate", "planar-2r", "--q", "pi/2,0", "--format", "json")
    T = np.array(json.loads(result.stdout)["T"])
    assert T[1, 3] == pytest.approx(1.8)


def test_spec_file_path(tmp_path):
    spec = {"name": "one link", "joints": [{"type": "R", "a": "l"}], "parameters": {"l": 2.0}}
    path = tmp_path / "arm.yaml"
    path.write_text(yaml.safe_dump(spec))
    result = run("evaluate", str(path), "--q", "0", "--format", "json")
    assert json.loads(result.stdout)["T"][0][3] == pytest.approx(2.0)


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["derive", "no-such-robot"], "unknown robot"),
        (["evaluate", "planar-2r", "--q", "1,2,3"], "q must have 2 values"),
        (["evaluate", "planar-2r", "--q", "1,__import__('os')"], "entry 2"),
        (["evaluate", "planar-2r", "--q", "1,nan"], "not a finite number"),
        (["evaluate", "planar-2r"], "--q"),
        (["frobnicate"], "invalid choice"),
        (["derive", "cartesian-3p", "--format", "pdf"], "invalid choice"),
    ],
)
def test_errors_are_one_line_with_exit_status_2(args, fragment):
    result = run(*args)
    assert result.returncode == 2
    assert result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dhlab: ") and fragment in lines[0], result.stderr


def test_invalid_spec_file_reports_the_location(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"joints": [{"type": "R", "a": "1"}, {"type": "R", "theta": "q1"}]}))
    result = run("derive", str(path))
    assert result.returncode == 2
    assert "joints[1].theta: theta of revolute joint 2 must contain its joint variable q2" in result.stderr


def test_dynamics_without_links_is_a_clear_error(tmp_path):
    path = tmp_path / "kin.yaml"
    path.write_text(yaml.safe_dump({"joints": [{"type": "R", "a": "1"}]}))
    result = run("derive", str(path), "--dynamics")
    assert result.returncode == 2 and "no links" in result.stderr


def test_evaluate_text_shows_dynamics_for_a_robot_with_links():
    result = run("evaluate", "puma560", "--q", "0,0,0,0,0,0")
    assert result.returncode == 0
    assert "D =" in result.stdout and "tau:" in result.stdout
    assert load_robot("puma560").has_dynamics


@pytest.mark.parametrize("variable, value, accepts", [
    ("DHLAB_WORKERS", "two", "a whole number ≥ 1"),
    ("DHLAB_DERIVE_TIMEOUT", "-3", "a number ≥ 0.1"),
    ("DHLAB_WARM", "maybe", "1 or 0"),
    ("DHLAB_REDIS_URL", "localhost:6379", "a Redis URL"),
])
def test_a_bad_setting_is_one_line_naming_the_variable(variable, value, accepts):
    import os

    env = {**os.environ, variable: value}
    result = subprocess.run([sys.executable, "-m", "app.cli", "serve", "--port", "0"], capture_output=True, text=True, timeout=60, env=env,
                            check=False)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"dhlab: {variable}={value!r}") and accepts in lines[0], result.stderr


def test_ik_lists_every_solution_of_the_pose_of_q():
    result = run("ik", "puma560", "--q", "0.3,-0.4,0.5,0.6,0.7,0.8", "--format", "json")
    assert result.returncode == 0, result.stderr
    answer = json.loads(result.stdout)
    assert answer["method"] == "closed-form" and len(answer["solutions"]) == 8
    assert any(np.allclose(s["q"], [0.3, -0.4, 0.5, 0.6, 0.7, 0.8], atol=1e-9) for s in answer["solutions"])


def test_ik_takes_a_target_matrix_of_twelve_numbers_with_negative_entries():
    result = run("ik", "planar-2r", "--T", "-1,0,0,-1.2,0,-1,0,0.5,0,0,1,0")
    assert result.returncode == 0, result.stderr
    assert "2 solutions" in result.stdout and "elbow up" in result.stdout and "elbow down" in result.stdout


@pytest.mark.parametrize("args, message", [
    (["ik", "planar-2r"], "give --T (the target pose), --q"),
    (["ik", "planar-2r", "--T", "1,0,0"], "--T needs 16 numbers"),
    (["ik", "planar-2r", "--T", "1,0,0,0,0,1,0,0,0,0,2,0"], "not a rotation"),
    (["ik", "planar-2r", "--q", "1,2,3"], "q must have 2 values"),
])
def test_ik_mistakes_are_one_line_and_exit_2(args, message):
    result = run(*args)
    assert result.returncode == 2 and message in result.stderr and len(result.stderr.strip().splitlines()) == 1, result.stderr


def test_ik_names_the_singular_set_of_a_degenerate_target():
    result = run("ik", "planar-2r", "--q", "0.4,0")  # stretched: one solution, on the elbow singularity s2 = 0
    assert result.returncode == 0, result.stderr
    assert "1 solution " in result.stdout and "degenerate: D = ±1" in result.stdout
    assert "this is the elbow singularity s_{2} = 0" in result.stdout and "of the kinematics derivation" in result.stdout


def test_ik_steps_print_the_derivation_in_the_robots_symbols():
    result = run("ik", "articulated-6r-spherical-wrist", "--steps")
    assert result.returncode == 0, result.stderr
    assert "Kinematic decoupling: the wrist centre" in result.stdout and "2 a_{2} a_{3}" in result.stdout
    assert "this is the }\\text{wrist singularity}\\; s_{5} = 0\\text{ found in the kinematics derivation" in result.stdout
    both = json.loads(run("ik", "puma560", "--q", "0.3,-0.4,0.5,0.6,0.7,0.8", "--steps", "--format", "json").stdout)
    assert len(both["solutions"]) == 8 and both["steps"][0]["title"] == "Kinematic decoupling: the wrist centre"
