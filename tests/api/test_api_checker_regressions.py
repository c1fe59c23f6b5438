"""Regression tests for answer-checker bugs found while writing tests/api (each fixed; the reproduction is in
each docstring)."""

from __future__ import annotations

import pytest

from .support import open_client, read_back, two_link_spec


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    with open_client(tmp_path_factory.mktemp("bugs-cache"), derive_timeout=20.0, workers=2) as c:
        yield c


@pytest.mark.parametrize("robot,target,answer", [
    ("planar-2r", "T[1,4]", "l1"),
    ("cartesian-3p", "T[1,4]", "1"),
    ("planar-2r", "tau[2]", "q1_ddot"),
], ids=["answer-is-a-symbol", "expected-is-a-symbol", "answer-is-an-acceleration"])
def test_a_wrong_answer_that_is_a_single_symbol_is_judged(client, robot, target, answer):
    """Repro: POST /api/check {"robot": "cartesian-3p", "target": "T[1,4]", "answer": "1"} -> 422
    "the answer could not be checked: AttributeError: 'float' object has no attribute 'evalf'" (T[1,4] is d3);
    likewise {"robot": "planar-2r", "target": "T[1,4]", "answer": "l1"}."""
    response = client.post("/api/check", json={"robot": robot, "target": target, "answer": answer})
    assert response.status_code == 200, response.text[:300]
    body = response.json()
    assert body["correct"] is False and body["counterexample"] is not None


@pytest.mark.parametrize("answer", ["acos(2*c1)", "atan2(s1, c1)"])
def test_check_expressions_are_in_the_expression_language(client, answer):
    """Repro: POST /api/check {"robot": "planar-2r", "target": "T[1,4]", "answer": "atan2(s1, c1)"} -> 200 with
    difference.expr "-l1*cos(q1) - l2*cos(q1 + q2) + atan2(_s_q1, _c_q1)" and latex "\\mathrm{}_{s,q1}"."""
    response = client.post("/api/check", json={"robot": "planar-2r", "target": "T[1,4]", "answer": answer})
    assert response.status_code == 200
    body = response.json()
    for key in ("expected", "answer", "difference"):
        read_back(body[key]["expr"])
        assert "\\mathrm{}" not in body[key]["latex"], body[key]["latex"]


def test_a_parameter_named_like_shorthand_is_not_read_as_a_cosine(client):
    """Repro: a planar 2R spec with joints[1].a = "c1" and parameters.c1 = 2;
    POST /api/check {"target": "T[1,4]", "answer": "l1*cos(q1) + c1*cos(q1 + q2)"} -> 200 {"correct": false}
    (the answer's c1 became cos(q1)).  Either the spec refuses such names (422) or the checker keeps the parameter."""
    spec = two_link_spec(**{"1.a": "c1"})
    spec["parameters"]["c1"] = 2.0
    response = client.post("/api/check", json={"robot": spec, "target": "T[1,4]", "answer": "l1*cos(q1) + c1*cos(q1 + q2)"})
    if response.status_code == 422:
        return  # refusing the ambiguous name is a fine fix
    assert response.status_code == 200
    assert response.json()["correct"] is True, response.json()


def test_the_hint_for_an_entry_that_is_zero(client):
    """Repro: POST /api/check {"robot": "scara", "target": "phi[2]", "answer": "1"} -> hint
    "one term is wrong: you wrote 1 where the right term 0 has 0" (phi_2 of the SCARA is 0)."""
    response = client.post("/api/check", json={"robot": "scara", "target": "phi[2]", "answer": "1"})
    assert response.status_code == 200
    hint = response.json()["hint"]
    assert "right term 0" not in hint and "has 0" not in hint, hint


def test_a_wrong_answer_to_a_large_entry_is_judged_within_the_default_limit(tmp_path):
    """Repro (default settings, derive_timeout 20 s): POST /api/check {"robot": "puma560", "target": "D[1,1]",
    "answer": "1"} -> 504.  In-process, check_answer takes 450 s, 435 s of it in _hint's simplify; D[1,1] itself
    (expected_value) takes 5 s."""
    with open_client(tmp_path / "cache", derive_timeout=20.0, workers=1) as c:
        response = c.post("/api/check", json={"robot": "puma560", "target": "D[1,1]", "answer": "1"})
        assert response.status_code == 200, response.status_code
        assert response.json()["correct"] is False


def test_identical_checks_give_identical_counterexamples(tmp_path, monkeypatch):
    """Repro: POST /api/check {"robot": "planar-2r", "target": "T[1,4]", "answer": "l1*s1"} to two servers (or two
    workers) answers counterexample q = {"q1": -2.5634, "q2": -0.9918} from one and {"q1": -1.6426, "q2": 2.3970}
    from the other.  The workers' hash seeds are pinned here (PYTHONHASHSEED 1 and 2) so the test is deterministic."""
    body = {"robot": "planar-2r", "target": "T[1,4]", "answer": "l1*s1"}
    examples = []
    for seed in ("1", "2"):
        monkeypatch.setenv("PYTHONHASHSEED", seed)  # inherited by the spawned workers
        with open_client(tmp_path / f"cache-{seed}", workers=1) as c:
            response = c.post("/api/check", json=body)
            assert response.status_code == 200
            examples.append(response.json()["counterexample"])
    assert examples[0] == examples[1], examples
