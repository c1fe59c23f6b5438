"""POST /api/convert: the robot in the other DH convention, its fixed tool/base transform, the steps, the proof.

The converted spec goes back through /api/evaluate: its T0^n (times the
returned base and tool transforms) and D equal the original's.
"""

from __future__ import annotations

import numpy as np
import pytest

from .support import assert_problem, close, matrix_function, open_client, two_link_spec

KEYS = {"robot", "tool", "base", "steps", "same_T"}


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    """One app (and worker pool) for the module: conversions are quick, starting workers is not."""
    with open_client(tmp_path_factory.mktemp("convert-cache")) as c:
        yield c


def evaluate(client, robot, q) -> dict:
    response = client.post("/api/evaluate", json={"robot": robot, "q": q})
    assert response.status_code == 200, response.text[:2000]
    return response.json()


def fixed(matrix: dict | None, parameters: dict) -> np.ndarray:
    return np.eye(4) if matrix is None else matrix_function(matrix, [], parameters)()


@pytest.mark.parametrize("robot_id, to, q", [
    ("planar-2r", "modified", [0.4, -1.1]),
    ("scara", "standard", [0.3, -0.7, 0.1, 1.2]),
    ("stanford", "modified", [0.2, 0.5, 0.6, -0.3, 0.4, 1.0]),
])
def test_converted_robot_is_the_same_arm(client, robot_id, to, q):
    response = client.post("/api/convert", json={"robot": robot_id, "to": to})
    assert response.status_code == 200, response.text[:2000]
    body = response.json()
    assert set(body) == KEYS and body["same_T"] is True
    assert body["robot"]["convention"] == to
    assert body["steps"] and all(set(step) == {"title", "latex"} for step in body["steps"])
    parameters = body["robot"]["parameters"]
    original, converted = evaluate(client, robot_id, q), evaluate(client, body["robot"], q)
    T = fixed(body["base"], parameters) @ np.array(converted["T"]) @ fixed(body["tool"], parameters)
    assert close(T, original["T"])
    assert close(converted["D"], original["D"]) and close(converted["gravity"], original["gravity"])


def test_planar_2r_needs_a_tool_transform(client):
    body = client.post("/api/convert", json={"robot": "planar-2r", "to": "modified"}).json()
    assert body["base"] is None and body["tool"]["entries"][0][3] == "l2" and body["tool"]["rows"] == 4
    assert [j["a"] for j in body["robot"]["joints"]] == ["0", "l1"]
    assert any("moves the twist and offset of row i to the next row" in step["title"] for step in body["steps"])


def test_a_spec_already_in_the_convention_comes_back_unchanged(client):
    spec = two_link_spec()
    body = client.post("/api/convert", json={"robot": spec, "to": "standard"}).json()
    assert body["tool"] is None and body["base"] is None and body["same_T"] is True
    assert [j["a"] for j in body["robot"]["joints"]] == ["l1", "l2"]


@pytest.mark.parametrize("payload, status, loc", [
    ({"robot": "planar-2r", "to": "craig"}, 422, ["to"]),
    ({"robot": "planar-2r"}, 422, ["to"]),
    ({"robot": "no-such-robot", "to": "modified"}, 404, ["robot"]),
    ({"robot": {"joints": [{"type": "R", "a": "l1"}, {"type": "R", "theta": "q1"}]}, "to": "modified"}, 422, ["joints", 1, "theta"]),
    ({"robot": "planar-2r", "to": "modified", "extra": 1}, 422, ["extra"]),
])
def test_convert_problems(client, payload, status, loc):
    assert_problem(client.post("/api/convert", json=payload), status, loc=loc)
