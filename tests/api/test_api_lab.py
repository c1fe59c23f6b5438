"""POST /api/simulate, /api/sweep, /api/workspace, and /api/check reusing cached derivations.

One app for the module (2 workers, a 60 s limit, a fresh cache), plus a small one for the time limit.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from app.api.cache import cache_key
from app.model import load_robot
from app.model.spec import spec_key
from app.numeric.numeric_robot import NumericRobot
from app.numeric.plots import joint_sweep, workspace_sample
from app.numeric.simulation import simulate_motion
from tests.polling import wait_for

from .support import assert_problem, open_client, two_link_spec
from .test_api_staged import PANDA

SIX_R = "articulated-6r-spherical-wrist"


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    with open_client(tmp_path_factory.mktemp("lab-cache"), derive_timeout=60.0, workers=2) as c:
        yield c


def service(client):
    return client.app.state.workers


# --------------------------------------------------------------------------- /api/simulate


def test_simulate_answers_direct_first_then_generated(client):
    body = {"robot": "planar-2r", "q": [0.3, 1.2], "qd": [0.5, 0.0], "mode": "pd", "target": [0.8, -0.4], "duration": 0.5}
    first = client.post("/api/simulate", json=body)
    assert first.status_code == 200, first.text[:500]
    cold = first.json()
    assert cold["path"] == "direct" and cold["compile_seconds"] == 0.0  # the dynamics derivation was not cached yet
    assert len(cold["t"]) == 31 and cold["t"][-1] == pytest.approx(0.5) and cold["sample_rate"] == pytest.approx(60.0)
    for key in ("q", "qd", "tau"):
        assert np.array(cold[key]).shape == (31, 2)
    assert set(cold["energy"]) == {"kinetic", "potential", "total"}
    np.testing.assert_allclose(cold["energy"]["total"], np.add(cold["energy"]["kinetic"], cold["energy"]["potential"]))
    assert cold["dt"] <= 1e-3 and cold["steps"] == 30 * round(1 / 60 / cold["dt"]) and cold["compute_seconds"] > 0 and cold["cpu_seconds"] > 0
    assert cold["gains"]["omega_n"] == 5.0 and cold["warnings"] == []
    # the first request started the derivation in the background; this one joins it (or finds it cached)
    assert client.post("/api/dynamics", json={"robot": "planar-2r"}).status_code == 200
    assert service(client).runs["dynamics"] == 1
    warm = client.post("/api/simulate", json=body).json()
    assert warm["path"] == "generated"
    for key in ("q", "qd", "tau"):
        np.testing.assert_allclose(warm[key], cold[key], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(warm["energy"]["total"], cold["energy"]["total"], rtol=1e-9)


def test_simulate_is_the_numeric_core(client):
    body = {"robot": "five-bar-parallelogram", "q": [0.6, -0.5], "mode": "computed_torque", "target": [0.0, 0.3],
            "duration": 0.4, "dt": 2e-3, "sample_rate": 25, "omega_n": 8.0}
    answer = client.post("/api/simulate", json=body).json()
    motion = simulate_motion(NumericRobot.from_robot(load_robot("five-bar-parallelogram")), body["q"], None, "computed_torque",
                             body["target"], 0.4, 2e-3, 25, 8.0)
    np.testing.assert_allclose(answer["t"], motion.t)
    np.testing.assert_allclose(answer["q"], motion.q, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(answer["tau"], motion.tau, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(answer["gains"]["kp"], [64.0, 64.0])


def test_simulate_free_fall_reports_limits_it_leaves(client):
    answer = client.post("/api/simulate", json={"robot": "planar-2r", "q": [3.0, 0.0], "qd": [3.0, 0.0], "duration": 0.3}).json()
    assert not any(any(row) for row in answer["tau"]) and answer["gains"] is None
    assert any("q1 is outside its limits" in w for w in answer["warnings"])


# a 7-axis arm with full inertia tensors: its D(q) alone takes ~9 s of CPU, so its dynamics cannot be derived in 1 s
HEAVY_7R = {**PANDA, "name": "7-axis arm with full inertia tensors", "links": [
    {"mass": f"{3 - 0.3 * i:.1f}", "com": ["0.01", "-0.02", "0.05"],
     "inertia": [["0.03", "0.001", "0.002"], ["0.001", "0.025", "0.003"], ["0.002", "0.003", "0.01"]]} for i in range(7)]}
NO_LINKS = {"name": "no links", "joints": [{"type": "R", "a": "1", "theta": "q1"}]}


@pytest.mark.parametrize("change, loc", [
    ({"q": [0.1]}, ["q"]),
    ({"qd": [0.1, 0.2, 0.3]}, ["qd"]),
    ({"mode": "pd"}, ["target"]),
    ({"mode": "computed_torque", "target": [0.1]}, ["target"]),
    ({"mode": "pd", "target": [0.0, 4.0]}, ["target", 1]),
    ({"mode": "hover"}, ["mode"]),
    ({"duration": 10.5}, ["duration"]),
    ({"duration": 0}, ["duration"]),
    ({"dt": 5e-5}, ["dt"]),
    ({"dt": 0.02}, ["dt"]),
    ({"sample_rate": 241}, ["sample_rate"]),
    ({"omega_n": 0}, ["omega_n"]),
    ({"robot": NO_LINKS, "q": [0.0]}, ["robot"]),
    ({"extra": 1}, ["extra"]),
])
def test_simulate_refuses_unusable_requests(client, change, loc):
    body = {"robot": "planar-2r", "q": [0.1, 0.2], **change}
    assert_problem(client.post("/api/simulate", json=body), 422, loc=loc)


def test_simulate_unknown_robot_is_404(client):
    assert_problem(client.post("/api/simulate", json={"robot": "r2d2", "q": [0.0]}), 404, loc=["robot"])


def test_a_simulation_over_its_time_limit_is_504_and_the_worker_stays(tmp_path):
    with open_client(tmp_path / "cache", derive_timeout=1.0, workers=1) as c:
        slow = c.post("/api/simulate", json={"robot": "planar-2r", "q": [0.1, 0.2], "duration": 10, "dt": 1e-4})
        problem = assert_problem(slow, 504)
        assert "simulation" in problem["detail"] and "limit of 1 s" in problem["detail"]
        quick = c.post("/api/simulate", json={"robot": "planar-2r", "q": [0.1, 0.2], "duration": 0.05})
        assert quick.status_code == 200, quick.text[:300]
        # a robot spec's background derivation has the usual limit (1 s here; HEAVY_7R's D(q) takes ~9 s): it
        # fails once, is remembered, and is not started again; the simulations stay on the direct path
        body = {"robot": HEAVY_7R, "q": [0.1, 0.2, 0.5, 0.1, 0.2, 0.3, 0.4], "duration": 0.02}
        derivations = service(c)
        wait_for(lambda: not derivations._background, 120)  # planar-2r's, started above (a built-in: a long limit)
        done = derivations.runs["dynamics"]
        assert c.post("/api/simulate", json=body).json()["path"] == "direct"
        wait_for(lambda: not derivations._background and derivations._failed, 120)
        assert c.post("/api/simulate", json=body).json()["path"] == "direct"
        assert not derivations._background and derivations.runs["dynamics"] == done


# --------------------------------------------------------------------------- /api/sweep, /api/workspace


def test_sweep_is_the_batch_numerics(client):
    q = [0.1, -0.5, 1.2, 0.3, 0.4, 0.2]
    answer = client.post("/api/sweep", json={"robot": "puma560", "q": q, "joint": 5, "steps": 41}).json()
    expected = joint_sweep(NumericRobot.from_robot(load_robot("puma560")), q, 5, 41)
    assert answer["joint"] == 5 and answer["variable"] == "q5" and answer["limits"] == [-1.745329, 1.745329]
    for key in ("values", "manipulability", "smallest_singular_value", "condition_number", "singular_values"):
        np.testing.assert_allclose(answer[key], getattr(expected, key), rtol=1e-12, atol=1e-15)
    assert max(answer["condition_number"]) <= 1e12 and np.array(answer["singular_values"]).shape == (41, 6)


def test_sweep_says_when_it_is_singular_throughout(client):
    """The spherical wrist at q5 = 0 (z3 and z5 in line) is singular whatever q1 is; at q5 = 0.3 it never is."""
    body = {"robot": "articulated-6r-spherical-wrist", "q": [0.1, 0.2, 0.3, 0.4, 0.0, 0.5], "joint": 1, "steps": 50}
    answer = client.post("/api/sweep", json=body).json()
    assert answer["singular_throughout"] is True and answer["singular"] == [True] * 50
    assert answer["smallest_singular_value"] == [0.0] * 50  # round-off reads 0, as /api/evaluate prints it
    body["q"][4] = 0.3
    answer = client.post("/api/sweep", json=body).json()
    assert answer["singular_throughout"] is False and not any(answer["singular"])


def test_workspace_is_seeded(client):
    body = {"robot": "scara", "samples": 3000, "seed": 11}
    a, b = client.post("/api/workspace", json=body).json(), client.post("/api/workspace", json=body).json()
    assert a == b and a["samples"] == 3000 and a["seed"] == 11
    expected = workspace_sample(NumericRobot.from_robot(load_robot("scara")), 3000, 11)
    np.testing.assert_allclose(a["positions"], expected.positions, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(a["manipulability"], expected.manipulability, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(a["bounds"]["min"], expected.positions.min(axis=0))
    assert client.post("/api/workspace", json={"robot": "puma560", "samples": 20000}).status_code == 200


@pytest.mark.parametrize("path, body, loc", [
    ("/api/sweep", {"robot": "planar-2r", "q": [0, 0], "joint": 3}, ["joint"]),
    ("/api/sweep", {"robot": "planar-2r", "q": [0, 0], "joint": 0}, ["joint"]),
    ("/api/sweep", {"robot": "planar-2r", "q": [0, 0], "joint": 1, "steps": 1}, ["steps"]),
    ("/api/sweep", {"robot": "planar-2r", "q": [0, 0], "joint": 1, "steps": 2001}, ["steps"]),
    ("/api/sweep", {"robot": "planar-2r", "q": [0], "joint": 1}, ["q"]),
    ("/api/sweep", {"robot": "planar-2r", "q": [0, 0], "joint": 1.5}, ["joint"]),
    ("/api/workspace", {"robot": "planar-2r", "samples": 20001}, ["samples"]),
    ("/api/workspace", {"robot": "planar-2r", "samples": 0}, ["samples"]),
    ("/api/workspace", {"robot": "planar-2r", "seed": -1}, ["seed"]),
])
def test_plot_limits_are_422(client, path, body, loc):
    assert_problem(client.post(path, json=body), 422, loc=loc)


def test_the_endpoints_are_documented(client):
    paths = client.get("/openapi.json").json()["paths"]
    assert {"/api/simulate", "/api/sweep", "/api/workspace"} <= set(paths)


# --------------------------------------------------------------------------- /api/check on cached derivations

RIGHT = {"T[1,1]": "c1*c5*c6*c234 - c1*s6*s234 - s1*s5*c6", "T[3,4]": "d1 + a2*s2 + a3*s23 + d6*s5*s234",
         "T[1,3]": "cos(q1)*sin(q5)*cos(q2+q3+q4) + sin(q1)*cos(q5)"}
PRINTED = {"T[1,3]": "c1*s5*c23 + s1*c5", "T[2,2]": "-s1*c5*c6*c234 - s1*c6*s234 - c1*s5*s6"}


def test_a_check_after_a_cached_derivation_derives_nothing(client):
    assert client.post("/api/kinematics", json={"robot": SIX_R}).status_code == 200
    runs = service(client).runs
    before = runs["kinematics"], runs["dynamics"], runs["check"]
    for target, answer in RIGHT.items():
        body = client.post("/api/check", json={"robot": SIX_R, "target": target, "answer": answer}).json()
        assert body["correct"] is True, (target, body)
    for target, answer in PRINTED.items():
        body = client.post("/api/check", json={"robot": SIX_R, "target": target, "answer": answer}).json()
        assert body["correct"] is False and body["counterexample"] is not None
    assert (runs["kinematics"], runs["dynamics"], runs["check"]) == (before[0], before[1], before[2] + len(RIGHT) + len(PRINTED))


def test_the_check_takes_its_value_from_the_cache(client):
    """A cached answer whose T[1,4] was replaced decides the verdict: the value came from the cache."""
    spec = two_link_spec()
    spec["name"] = "poisoned cache"
    robot_answer = client.post("/api/kinematics", json={"robot": spec})
    assert robot_answer.status_code == 200
    from app.api.robot_input import robot_from_request

    key = cache_key("kinematics", spec_key(robot_from_request(spec)))
    # the job writes its answer to the cache after the response went out: poison only once it has
    wait_for(lambda: key not in service(client)._inflight, 60, what="the derivation job to end")
    poisoned = copy.deepcopy(robot_answer.json())
    poisoned["T"]["entries"][0][3] = "42*l1"
    service(client).cache.put(key, poisoned)
    assert client.post("/api/check", json={"robot": spec, "target": "T[1,4]", "answer": "42*l1"}).json()["correct"] is True
    assert client.post("/api/check", json={"robot": spec, "target": "T[1,1]", "answer": "c12"}).json()["correct"] is True


def test_a_check_without_a_cached_derivation_starts_it(client):
    spec = two_link_spec()
    spec["name"] = "never derived"
    counts = service(client).runs
    before = counts["kinematics"]
    body = client.post("/api/check", json={"robot": spec, "target": "T[2,4]", "answer": "l1*s1 + l2*s12"}).json()
    assert body["correct"] is True  # derived in the check, as before
    wait_for(lambda: counts["kinematics"] == before + 1, 120)  # and the derivation ran in the background, once
    assert client.post("/api/check", json={"robot": spec, "target": "T[2,4]", "answer": "l1*s1"}).json()["correct"] is False
    assert counts["kinematics"] == before + 1


def test_check_errors_are_unchanged_with_a_cached_derivation(client):
    assert client.post("/api/kinematics", json={"robot": "planar-2r"}).status_code == 200
    assert_problem(client.post("/api/check", json={"robot": "planar-2r", "target": "T[5,1]", "answer": "1"}), 422, loc=["target"])
    assert_problem(client.post("/api/check", json={"robot": "planar-2r", "target": "T[1,1]", "answer": "x + 1"}), 422, loc=["answer"])
    assert_problem(client.post("/api/check", json={"robot": "planar-2r", "target": "c[1,2]", "answer": "1"}), 422, loc=["target"])
    # T0^1 is not in the cached answer (only T0^n is): derived in the check, the same verdict
    assert client.post("/api/check", json={"robot": "planar-2r", "target": "T0_1[1,4]", "answer": "l1*c1"}).json()["correct"] is True
