"""POST /api/ik: every inverse-kinematics solution, checked by an independent forward kinematics (the textbook DH
product of tests/numeric/numeric_support.Reference), and its problems for bad input."""

from __future__ import annotations

import numpy as np
import pytest

from app.model import load_robot
from tests.numeric.numeric_support import Reference

from .support import assert_problem, open_client, two_link_spec


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    with open_client(tmp_path_factory.mktemp("ik-cache"), workers=1) as c:
        yield c


def test_the_puma_has_eight_solutions_each_reaching_the_pose_of_q(client):
    q = [0.3, -0.4, 0.5, 0.6, 0.7, 0.8]
    response = client.post("/api/ik", json={"robot": "puma560", "q": q})
    assert response.status_code == 200, response.text
    answer = response.json()
    reference = Reference(load_robot("puma560"))
    T = reference.frames(q)[-1]
    assert np.abs(np.array(answer["T"]) - T).max() < 1e-12
    assert answer["method"] == "closed-form" and answer["degenerate"] == [] and len(answer["solutions"]) == 8
    for solution in answer["solutions"]:
        assert np.abs(reference.frames(solution["q"])[-1] - T).max() < 1e-9
        assert set(solution["branch"]) == {"shoulder", "elbow", "wrist"} and solution["residual"] < 1e-9
    assert len({tuple(sorted(s["branch"].items())) for s in answer["solutions"]}) == 8


def test_a_target_pose_and_a_robot_spec(client):
    spec = two_link_spec()
    T = [[1, 0, 0, 1.2], [0, 1, 0, 0.5], [0, 0, 1, 0], [0, 0, 0, 1]]
    answer = client.post("/api/ik", json={"robot": spec, "T": T}).json()
    reference = Reference(load_robot(spec))
    assert answer["method"] == "closed-form" and sorted(s["branch"]["elbow"] for s in answer["solutions"]) == ["down", "up"]
    for solution in answer["solutions"]:
        assert np.abs(reference.frames(solution["q"])[-1][:2, 3] - [1.2, 0.5]).max() < 1e-9


def test_an_arm_without_a_closed_form_is_solved_numerically_from_q(client):
    q = [0.3, -0.5, 0.2, -2.0, 0.1, 1.6, 0.7]
    answer = client.post("/api/ik", json={"robot": "panda", "q": q}).json()
    assert answer["method"] == "numeric" and answer["solutions"]
    reference = Reference(load_robot("panda"))
    T = reference.frames(q)[-1]
    for solution in answer["solutions"]:
        assert np.abs(reference.frames(solution["q"])[-1] - T).max() < 1e-9
        assert solution["branch"] == {} and solution["within_limits"]


def test_an_unreachable_target_has_no_solution(client):
    T = [[1, 0, 0, 3.0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    answer = client.post("/api/ik", json={"robot": "planar-2r", "T": T}).json()
    assert answer["solutions"] == [] and any("unreachable" in note for note in answer["degenerate"])


@pytest.mark.parametrize(("body", "loc"), [
    ({"robot": "puma560"}, ["body"]),
    ({"robot": "puma560", "q": [0.1] * 6, "T": np.eye(4).tolist()}, ["body"]),
    ({"robot": "puma560", "q": [0.1, 0.2]}, ["q"]),
    ({"robot": "puma560", "T": np.diag([1.0, 1.0, 2.0, 1.0]).tolist()}, ["T"]),
    ({"robot": "puma560", "T": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [1, 0, 0, 1]]}, ["T"]),
    ({"robot": "puma560", "T": [[1, 0, 0, 1e9], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}, ["T"]),
    ({"robot": "planar-2r", "q": [0.1, 0.2], "parameters": {"nope": 1.0}}, ["body"]),
])
def test_bad_content_is_a_422_problem(client, body, loc):
    assert_problem(client.post("/api/ik", json=body), 422, loc=loc)


def test_bad_shapes_are_refused_by_the_schema(client):
    assert_problem(client.post("/api/ik", json={"robot": "puma560", "T": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}), 422)
    assert_problem(client.post("/api/ik", json={"robot": "puma560", "q": ["a"] * 6}), 422)
    assert_problem(client.post("/api/ik", json={"robot": "no-such-robot", "q": [0.0]}), 404, loc=["robot"])


def test_steps_come_from_the_worker_pool_in_the_robots_symbols(client):
    answer = client.post("/api/ik", json={"robot": "articulated-6r-spherical-wrist", "q": [0.3, 0.5, -1.0, 0.2, 0.8, 0.1], "steps": True}).json()
    assert len(answer["solutions"]) == 8
    titles = [step["title"] for step in answer["steps"]]
    assert titles[0] == "Kinematic decoupling: the wrist centre" and "Elbow: θ3 by the law of cosines" in titles
    assert "2 a_{2} a_{3}" in " ".join(step["latex"] for step in answer["steps"])
    assert "steps" not in client.post("/api/ik", json={"robot": "planar-2r", "q": [0.1, 0.2]}).json()


def test_a_degenerate_target_names_the_singular_set_of_the_kinematics_derivation(client):
    # q5 = 0 (axes 4 and 6 aligned): the wrist case is the set /api/kinematics calls the wrist singularity
    kinematics = client.post("/api/kinematics", json={"robot": "puma560"}).json()["singularity"]
    wrist = next(c for f, c in zip(kinematics["factors"], kinematics["conditions"]) if f["expr"] == "sin(q5)")
    q = [0.3, -0.4, 0.5, 0.6, 0.0, 0.8]
    answer = client.post("/api/ik", json={"robot": "puma560", "q": q}).json()
    reference = Reference(load_robot("puma560"))
    T = reference.frames(q)[-1]
    assert len(answer["solutions"]) == 7 and all(np.abs(reference.frames(s["q"])[-1] - T).max() < 1e-9 for s in answer["solutions"])
    (entry,) = answer["degenerate_sets"]
    assert entry["note"] == answer["degenerate"][0] and entry["case"] == "wrist" and entry["status"] == "named"
    (named,) = entry["singular_sets"]
    assert named["title"] == wrist["description"].split(": ")[0] == "wrist singularity"
    assert named["condition_latex"] == wrist["latex"] and named["description"] == wrist["description"].split(": ", 1)[1]
    assert [answer["solutions"][i]["branch"]["wrist"] for i in entry["solutions"]] == ["singular"]
    assert client.post("/api/ik", json={"robot": "puma560", "q": [0.3, -0.4, 0.5, 0.6, 0.7, 0.8]}).json()["degenerate_sets"] == []


def test_a_parameter_override_is_tied_with_its_own_values(client):
    answer = client.post("/api/ik", json={"robot": "planar-2r", "q": [0.2, 0.0], "parameters": {"l2": 0.3}}).json()
    (entry,) = answer["degenerate_sets"]
    assert len(answer["solutions"]) == 1 and entry["case"] == "elbow"
    assert [s["title"] for s in entry["singular_sets"]] == ["elbow singularity"]


def test_the_steps_name_the_singular_set_of_each_degenerate_case(client):
    steps = client.post("/api/ik", json={"robot": "puma560", "q": [0.3, -0.4, 0.5, 0.6, 0.7, 0.8], "steps": True}).json()["steps"]
    wrist = next(step for step in steps if step["title"].startswith("θ5, θ4, θ6"))["latex"]
    assert "this is the }\\text{wrist singularity}\\; s_{5} = 0\\text{ found in the kinematics derivation" in wrist
    elbow = next(step for step in steps if step["title"].startswith("Elbow"))["latex"]
    assert "elbow singularity}\\; 0.0203 s_{3} + 0.4318 c_{3} = 0" in elbow


def joint_distance(a, b) -> float:
    """max_k |a_k − b_k|, every PUMA joint revolute: angles modulo 2π (written out here, not the app's)."""
    d = np.array(a) - np.array(b)
    return float(np.abs((d + np.pi) % (2 * np.pi) - np.pi).max())


def test_solutions_say_they_merge_as_the_target_nears_the_elbow_singular_set(client):
    # the PUMA 560's elbow is stretched where a3 s3 + d4 c3 = 0 (0.0203 s3 + 0.4318 c3 with its DH table, the
    # elbow factor of its det J): approaching that q3, elbow up and elbow down close in on each other
    stretched = float(-np.arctan(0.4318 / 0.0203))
    far = {"robot": "puma560", "q": [0.3, -0.4, 0.5, 0.6, 0.7, 0.8]}
    answers = [client.post("/api/ik", json=far).json()]
    for gap in (0.05, 0.01):
        answers.append(client.post("/api/ik", json={"robot": "puma560", "q": [0.3, -0.4, stretched + gap, 0.6, 0.7, 0.8]}).json())
    closest = []  # each answer's smallest distance between two of its solutions
    for answer in answers:
        solutions = answer["solutions"]
        for i, solution in enumerate(solutions):
            others = [(joint_distance(solution["q"], other["q"]), j) for j, other in enumerate(solutions) if j != i]
            distance, j = min(others)
            assert solution["nearest"]["solution"] == j and abs(solution["nearest"]["distance"] - distance) < 1e-12
            assert solution["nearest"]["merging"] == (distance < 0.2)
        closest.append(min(s["nearest"]["distance"] for s in solutions))
    assert not any(s["nearest"]["merging"] for s in answers[0]["solutions"])  # general position: eight distinct arms
    near = answers[2]["solutions"]
    merging = [s for s in near if s["nearest"]["merging"]]
    assert merging, "solutions 0.01 rad from the stretched elbow should be merging"
    for s in merging:  # the pairs that merge are elbow up and elbow down of one shoulder and wrist
        partner = near[s["nearest"]["solution"]]
        assert {s["branch"]["elbow"], partner["branch"]["elbow"]} == {"up", "down"}
        assert s["branch"]["shoulder"] == partner["branch"]["shoulder"]
    assert closest[0] > closest[1] > closest[2]  # closer to the set, closer together


@pytest.mark.parametrize("name", ["ur20", "scara"])
def test_after_its_first_targets_a_model_gets_a_compiled_solver_from_a_worker_and_answers_the_same(client, name):
    """The float solver answers a model's first WARM_UP targets; the next asks the server's builder for the compiled
    solver, which a worker process compiles (LLVM holds the GIL) and hands over; the answers do not change."""
    import time

    from app.numeric import ik_closed
    from app.numeric.evaluate import compiled_robot

    gravity = {"g": 9.75}  # a model of its own (kinematics do not depend on g): no other test has asked it anything
    robot = load_robot(name)
    arm = compiled_robot(robot, gravity)  # the model /api/ik uses (cached by spec and parameters)
    entry = ik_closed._entry(arm)
    assert entry.kernel is None and not entry.requested
    runs = client.app.state.workers.runs["ik-solver"]
    rng = np.random.default_rng(5)
    lower, upper = np.array(arm.limits).T
    bodies = [{"robot": name, "q": rng.uniform(np.maximum(lower, -2.5), np.minimum(upper, 2.5)).tolist(), "parameters": gravity}
              for _ in range(ik_closed.WARM_UP + 2)]
    before = [client.post("/api/ik", json=body).json() for body in bodies]
    assert entry.requested
    deadline = time.monotonic() + 120.0
    while entry.kernel is None:
        assert time.monotonic() < deadline, "no compiled solver within the wait"
        time.sleep(0.2)
    assert client.app.state.workers.runs["ik-solver"] == runs + 1  # built once, in a worker
    reference = Reference(robot)
    answered = [ik_closed.compiled_solutions(arm, entry.kernel, ik_closed.check_pose(old["T"])) is not None
                for old in before]
    assert sum(answered) >= len(bodies) // 2  # random targets: most are in general position
    for body, old in zip(bodies, before):
        new = client.post("/api/ik", json=body).json()
        assert new["degenerate"] == old["degenerate"] and len(new["solutions"]) == len(old["solutions"])
        for a, b in zip(new["solutions"], old["solutions"]):
            assert a["branch"] == b["branch"] and a["within_limits"] == b["within_limits"]
            assert np.abs(np.subtract(a["q"], b["q"])).max() < 1e-9 and a["residual"] < 1e-9
            assert np.abs(reference.frames(a["q"])[-1] - np.array(new["T"])).max() < 1e-9
