"""Regression tests for bugs found by tests/api and since fixed (commits 3764ef3 and 4607609).

Each was first written as a strict xfail (in a file of known bugs, removed once they were all fixed); the
reproduction is kept in its docstring ("Was: ...").  A bug found later is written here the same way.
"""

from __future__ import annotations

import concurrent.futures
import sqlite3

import pytest

from .support import (
    assert_problem,
    cpu_ticks,
    open_client,
    pool_workers,
    post_json_text,
    read_back,
    two_link_spec,
    wait_for,
)


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    with open_client(tmp_path_factory.mktemp("bugs-cache"), derive_timeout=10.0, workers=2) as c:
        yield c


def result_strings(body) -> list[tuple[str, str]]:
    """(where, text) of every expression string in a derivation answer (matrix entries, expr fields)."""
    found = []

    def walk(value, where):
        if isinstance(value, dict):
            for i, row in enumerate(value.get("entries", [])):
                for j, cell in enumerate(row):
                    found.append((f"{where}[{i}][{j}]", cell))
            if isinstance(value.get("expr"), str):
                found.append((f"{where}.expr", value["expr"]))
            for k, v in value.items():
                if k not in ("entries", "expr", "latex", "steps"):
                    walk(v, f"{where}.{k}")
        elif isinstance(value, list):
            for i, v in enumerate(value):
                walk(v, f"{where}[{i}]")

    walk(body, "")
    return found


# ---------------------------------------------------------------------------
# 500s
# ---------------------------------------------------------------------------


def test_a_stored_cache_value_of_the_wrong_shape_is_recomputed(tmp_path):
    """Was: derive planar-2r kinematics; ``UPDATE derivation SET value='{"x": 1}'`` in
    cache_dir/derivations.sqlite3; restart; POST /api/kinematics {"robot": "planar-2r"} -> 500.
    app/api/cache.py checks only ``isinstance(value, dict)``."""
    cache = tmp_path / "cache"
    with open_client(cache, workers=1) as c:
        assert c.post("/api/kinematics", json={"robot": "planar-2r"}).status_code == 200
    with sqlite3.connect(cache / "derivations.sqlite3") as db:
        db.execute("UPDATE derivation SET value = ?", ('{"x": 1}',))
    with open_client(cache, workers=1) as c:
        response = c.post("/api/kinematics", json={"robot": "planar-2r"})
        assert response.status_code == 200, response.status_code


def test_huge_joint_limits_are_not_a_500(client):
    """Was: POST /api/evaluate {"robot": <planar 2R spec with joints[1].limits = [-1e308, 1e308]>, "q": [0.1, 0.2]}
    -> 500 (the metrics sample random configurations with rng.uniform(lower, upper))."""
    spec = two_link_spec()
    spec["joints"][1]["limits"] = [-1e308, 1e308]
    response = client.post("/api/evaluate", json={"robot": spec, "q": [0.1, 0.2]})
    assert response.status_code in (200, 422), response.status_code


# ---------------------------------------------------------------------------
# one short cell breaks the worker pool
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("cell", ["1e250", "1e-250", 1e250, "10**64*10**64*10**64*10**64"])
def test_a_short_cell_with_a_long_canonical_form_is_derived(client, cell):
    """Was: POST /api/kinematics {"robot": <planar 2R spec with joints[1].a = "1e250">} -> 503
    "the derivation worker stopped unexpectedly" (log: "derivation pool broken; restarting it", twice)."""
    response = client.post("/api/kinematics", json={"robot": two_link_spec(**{"1.a": cell})})
    assert response.status_code in (200, 422), response.status_code
    if response.status_code == 422:
        assert_problem(response, 422, loc=["joints", 1, "a"])


def test_one_bad_request_does_not_abort_other_clients_derivations(tmp_path):
    """Was: with 2 workers, POST /api/kinematics {"robot": "articulated-6r-spherical-wrist"} (about 5 s), and
    1 s later POST /api/kinematics with a spec whose joints[1].a is "1e250": both answer 503."""
    with open_client(tmp_path / "cache", derive_timeout=60.0, workers=2) as c:
        assert c.post("/api/kinematics", json={"robot": "planar-2r"}).status_code == 200
        workers = wait_for(lambda: len(pool_workers(c.app)) == 2 and pool_workers(c.app), 30, what="2 workers")
        before = {pid: cpu_ticks(pid) for pid in workers}
        with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
            victim = pool.submit(c.post, "/api/kinematics", json={"robot": "articulated-6r-spherical-wrist"})
            wait_for(lambda: any(cpu_ticks(p) - before[p] >= 5 for p in workers), 30, interval=0.02, what="a busy worker")
            bad = c.post("/api/kinematics", json={"robot": two_link_spec(**{"1.a": "1e250"})})
            assert bad.status_code != 500
            response = victim.result(timeout=120)
        assert response.status_code == 200, (response.status_code, response.text[:200])


# ---------------------------------------------------------------------------
# results outside the expression language, derivations that fail or hang
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["kinematics", "dynamics"])
def test_results_with_abs_of_a_joint_variable_parse_back(client, kind):
    """Was: POST /api/kinematics {"robot": <planar 2R spec with joints[1].a = "Abs(q1)">}: jacobian[0][0] is
    "-l1*sin(q1) - sin(q1 + q2)*Abs(q1) + cos(q1 + q2)*sign(q1)"; parse_expression refuses 'sign'."""
    response = client.post(f"/api/{kind}", json={"robot": two_link_spec(**{"1.a": "Abs(q1)"})})
    assert response.status_code == 200
    for _where, text in result_strings(response.json()):
        read_back(text)


def test_kinematics_of_a_cell_with_acos_of_a_joint_variable(client):
    """Was: POST /api/kinematics {"robot": <planar 2R spec with joints[1].a = "acos(q1/4)">} -> 422
    {"detail": "math domain error", "errors": []}; /api/dynamics and /api/evaluate of the same spec answer 200
    (acos(q1/4) is defined on the whole joint range [-pi, pi])."""
    spec = two_link_spec(**{"1.a": "acos(q1/4)"})
    assert client.post("/api/evaluate", json={"robot": spec, "q": [0.5, 0.2]}).status_code == 200
    response = client.post("/api/kinematics", json={"robot": spec})
    assert response.status_code == 200, response.text[:300]


def test_a_fully_symbolic_2r_arm_is_derived_within_the_time_limit(client):
    """Was: POST /api/kinematics {"robot": {"joints": [{"a": "a1", "alpha": "al1", "d": "d1"},
    {"a": "a2", "alpha": "al2", "d": "d2"}]}} -> 504 at the limit (the core alone ran over 300 s)."""
    spec = {"joints": [{"type": "R", "a": f"a{i}", "alpha": f"al{i}", "d": f"d{i}", "theta": f"q{i}"} for i in (1, 2)]}
    response = client.post("/api/kinematics", json={"robot": spec})
    assert response.status_code == 200, response.status_code


# ---------------------------------------------------------------------------
# specs that should be refused, and are not
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("where,cell,loc", [
    ("mass", "m2 + q1", ["links", 1, "mass"]),
    ("com", "q2", ["links", 1, "com", 0]),
    ("inertia", "q1**2", ["links", 1, "inertia", 2, 2]),
])
def test_link_inertials_that_depend_on_q_are_refused(client, where, cell, loc):
    """Was: POST /api/dynamics {"robot": <planar 2R spec with links[1].mass = "m2 + q1">} -> 200 with q1 in D;
    POST /api/evaluate with the same spec -> 422 "the mass of link 2 must not depend on the joint variables"."""
    spec = two_link_spec()
    if where == "mass":
        spec["links"][1]["mass"] = cell
    elif where == "com":
        spec["links"][1]["com"][0] = cell
    else:
        spec["links"][1]["inertia"][2][2] = cell
    assert_problem(client.post("/api/dynamics", json={"robot": spec}), 422, loc_prefix=loc[:2])


def test_a_symbol_named_like_a_joint_velocity_is_refused(client):
    """Was: POST /api/dynamics {"robot": <planar 2R spec with joints[1].a = "q1_dot", parameters.q1_dot = 1>} -> 200
    with D[0][0] = "... + 2*l1*q1_dot*cos(q2) + ..." (q1_dot also names the velocity in C and tau)."""
    spec = two_link_spec(**{"1.a": "q1_dot"})
    spec["parameters"]["q1_dot"] = 1.0
    response = client.post("/api/dynamics", json={"robot": spec})
    body = assert_problem(response, 422)
    assert any(item["loc"][:1] in (["joints"], ["parameters"]) for item in body["errors"])


@pytest.mark.parametrize("body", [
    {"robot": "planar-2r", "q": [True, 0.0]},
    {"robot": "planar-2r", "q": ["0.5", 0.0]},
    {"robot": "planar-2r", "q": [0.0, 0.0], "parameters": {"l1": True}},
], ids=["bool-in-q", "string-in-q", "bool-parameter"])
def test_values_of_the_wrong_json_type_are_refused(client, body):
    """Was: POST /api/evaluate {"robot": "planar-2r", "q": [true, 0]} -> 200, computed at q1 = 1.0."""
    assert_problem(client.post("/api/evaluate", json=body), 422)


# ---------------------------------------------------------------------------
# problem documents: status and location
# ---------------------------------------------------------------------------


def test_a_streamed_body_over_the_cap_is_413(client):
    """Was: POST /api/evaluate with Transfer-Encoding: chunked (no Content-Length) and 200 KiB of body -> 400,
    errors [{"loc": ["path"], ...}]."""

    def chunks():
        for _ in range(200):
            yield b" " * 1024

    response = client.post("/api/evaluate", content=chunks(), headers={"content-type": "application/json"})
    assert_problem(response, 413, loc=["body"])


@pytest.mark.parametrize("content", [
    b'{"robot": ' + b"[" * 10_000 + b"]" * 10_000 + b"}",
    b'{"robot": "\xff\xfe"}',
    b'{"robot": "planar-2r", "q": [' + b"9" * 5000 + b", 0]}",
], ids=["10000-nested-lists", "invalid-utf8", "5000-digit-integer"])
def test_body_parse_failures_are_located_at_the_body(client, content):
    """Was: POST /api/kinematics with the body {"robot": [[[[…10,000 levels…]]]]} -> 400 with
    errors [{"loc": ["path"], "msg": "There was an error parsing the body"}]."""
    response = post_json_text(client, "/api/kinematics", content)
    assert_problem(response, 400, loc=["body"])


@pytest.mark.parametrize("text,loc", [
    ('{"robot": "planar-2r", "q": [0.0]}', ["q"]),
    ('{"robot": "planar-2r", "q": [0.0, NaN]}', ["q", 1]),
    ('{"robot": "planar-2r", "q": [0.0, 0.0], "qd": [1.0]}', ["qd"]),
    ('{"robot": "planar-2r", "q": [0.0, 0.0], "parameters": {"l1": NaN}}', ["parameters", "l1"]),
    ('{"robot": "planar-2r", "q": [0.0, 0.0], "parameters": {"zz": 1.0}}', ["parameters", "zz"]),
], ids=["q-length", "nan-in-q", "qd-length", "nan-parameter", "unknown-parameter"])
def test_evaluate_value_problems_are_located(client, text, loc):
    """Was: POST /api/evaluate {"robot": "planar-2r", "q": [0.0]} -> 422 with errors [{"loc": ["body"], ...}]."""
    assert_problem(post_json_text(client, "/api/evaluate", text), 422, loc=loc)


# ---------------------------------------------------------------------------
# the REST table
# ---------------------------------------------------------------------------


def test_the_answer_checker_is_served(client):
    """Was: POST /api/check {"robot": "planar-2r", "target": "T[1,4]", "answer": "l1*c1 + l2*c12"} -> 404."""
    assert "/api/check" in client.get("/openapi.json").json()["paths"]
    response = client.post("/api/check", json={"robot": "planar-2r", "target": "T[1,4]", "answer": "l1*c1 + l2*c12"})
    assert response.status_code == 200
    body = response.json()
    assert body["correct"] is True and body["counterexample"] is None
    wrong = client.post("/api/check", json={"robot": "planar-2r", "target": "T[1,4]", "answer": "l1*c1 + l2*c2"}).json()
    assert wrong["correct"] is False and wrong["counterexample"] is not None
