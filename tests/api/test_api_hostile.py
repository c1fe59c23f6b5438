"""Hostile and malformed requests: each answers a 4xx RFC 9457 problem document, fast, never a 500 or a hang.

Spec problems carry their location relative to the spec (``["joints", 1, "a"]``,
0-based like the JSON document), as docs/contract.md, "Errors" says.
"""

from __future__ import annotations

import json
import time

import pytest

from .support import assert_4xx_problem, assert_problem, assert_secure_headers, open_client, post_json_text, two_link_spec

DERIVATIONS = ("/api/kinematics", "/api/dynamics")
SPEC_ENDPOINTS = ("/api/kinematics", "/api/dynamics", "/api/evaluate", "/api/check")
HOSTILE_CELLS = {
    "import": "__import__('os')",
    "import-system": "__import__('os').system('touch /tmp/dhlab-pwned')",
    "attribute": "q1.__class__",
    "dunder-chain": "().__class__.__bases__[0].__subclasses__()",
    "lambda": "lambda: 1",
    "tower": "9**9**9**9",
    "fullwidth": "ｑ1",
    "fullwidth-call": "ｓｉｎ(q1)",
    "exponent-65": "l1**65",
    "caret-exponent-65": "l1^65",
    "unknown-function": "exp(l1)",
    "eval": "eval('1')",
    "string": "'abc'",
    "comparison": "l1 < 2",
    "subscript": "l1[0]",
    "keyword-argument": "sin(x=1)",
    "walrus": "(x := 1)",
    "floor-division": "l1 // 2",
    "bitwise": "l1 | 2",
    "nan-name": "nan",
    "oo-name": "oo",
    "underscore-name": "_l1",
    "division-by-zero": "1/0",
    "complex": "sqrt(-1)",
    "empty": "",
    "blank": "   ",
    "nul": "l1\x00",
    "newline-statement": "l1\nimport os",
    "semicolon": "l1; 2",
    "huge-power": "2**64**2",
    "deep-parentheses": "(" * 60 + "l1" + ")" * 60,
    "long-1000": "l1 + " + "+".join(["1"] * 498),
    "cell-201": "l1+" + "1" * 198,
}


def spec_with_cell(cell, where: str = "1.a") -> dict:
    return two_link_spec(**{where: cell})


def request_body(endpoint: str, spec) -> dict:
    """The body of a request to ``endpoint`` about the robot ``spec`` (a spec or an id), otherwise valid."""
    body: dict = {"robot": spec}
    if endpoint == "/api/evaluate":
        body["q"] = [0.1, 0.2]
    if endpoint == "/api/check":
        body.update(target="T[1,4]", answer="l1*c1")
    return body


def extra_fields_text(endpoint: str) -> str:
    """The JSON text of the fields after ``robot`` in a request to ``endpoint`` (for raw JSON bodies)."""
    if endpoint == "/api/evaluate":
        return ', "q": [0.0, 0.0]'
    if endpoint == "/api/check":
        return ', "target": "T[1,4]", "answer": "l1*c1"'
    return ""


@pytest.fixture(scope="module")
def hostile_client(tmp_path_factory):
    with open_client(tmp_path_factory.mktemp("hostile-cache"), derive_timeout=10.0) as client:
        yield client


@pytest.mark.parametrize("endpoint", SPEC_ENDPOINTS)
@pytest.mark.parametrize("name", sorted(HOSTILE_CELLS))
def test_hostile_cell_is_a_422_at_its_location(hostile_client, endpoint, name):
    cell = HOSTILE_CELLS[name]
    assert len(json.dumps(cell)) < 2000
    started = time.monotonic()
    response = hostile_client.post(endpoint, json=request_body(endpoint, spec_with_cell(cell)))
    assert time.monotonic() - started < 5.0
    body = assert_problem(response, 422, loc=["joints", 1, "a"])
    assert_secure_headers(response)
    assert "Traceback" not in body["detail"]


@pytest.mark.parametrize("name", ["import", "attribute", "lambda", "tower", "fullwidth", "exponent-65", "cell-201"])
@pytest.mark.parametrize("where", ["links.0.mass", "links.1.com.0", "links.1.inertia.2.2", "gravity.1", "theta"])
def test_hostile_cell_elsewhere_in_the_spec(hostile_client, name, where):
    spec = two_link_spec()
    cell = HOSTILE_CELLS[name]
    if where == "theta":
        spec["joints"][0]["theta"] = cell
        loc = ["joints", 0, "theta"]
    else:
        parts = [int(p) if p.isdigit() else p for p in where.split(".")]
        target = spec
        for part in parts[:-1]:
            target = target[part]
        target[parts[-1]] = cell
        loc = parts
    response = hostile_client.post("/api/dynamics", json={"robot": spec})
    assert_problem(response, 422, loc=loc)


def test_no_code_ran(tmp_path):
    """The cell ``__import__('os').system('touch …')`` was refused above; nothing was created."""
    import os

    assert not os.path.exists("/tmp/dhlab-pwned")


def test_a_1000_character_cell_is_422_and_a_100000_character_cell_is_413(hostile_client):
    body = assert_problem(hostile_client.post("/api/kinematics", json={"robot": spec_with_cell("l1+" + "1" * 997)}), 422,
                          loc=["joints", 1, "a"])
    assert "200" in body["detail"]
    big = hostile_client.post("/api/kinematics", json={"robot": spec_with_cell("l1+" + "1" * 99_997)})
    assert_problem(big, 413)
    assert_secure_headers(big)


@pytest.mark.parametrize("name", sorted(HOSTILE_CELLS))
def test_hostile_answer_to_check_is_a_422_at_the_answer(hostile_client, name):
    body = {"robot": "planar-2r", "target": "T[1,4]", "answer": HOSTILE_CELLS[name]}
    started = time.monotonic()
    response = hostile_client.post("/api/check", json=body)
    assert time.monotonic() - started < 10.0
    assert_problem(response, 422, loc=["answer"])


@pytest.mark.parametrize("target", ["__import__('os')", "T[1,4]; import os", "T[9,9]", "T[0,1]", "T[-1,1]", "T[1]",
                                    "A9[1,1]", "A0[1,1]", "T0_9[1,1]", "J[7,1]", "J[1,3]", "c[1,1]", "c[1,1,3]",
                                    "phi[3]", "tau[0]", "D[1,2,3]", "det(J)", "ｔ[1,1]", "", "x" * 41, "T[1,4]\x00"])
def test_hostile_or_impossible_targets_are_a_422_at_the_target(hostile_client, target):
    response = hostile_client.post("/api/check", json={"robot": "planar-2r", "target": target, "answer": "1"})
    assert_problem(response, 422, loc=["target"])


def test_dynamics_targets_of_a_robot_without_links(hostile_client):
    spec = {"joints": [{"type": "R", "a": "1"}]}
    for target in ("D[1,1]", "c[1,1,1]", "V", "phi[1]", "tau[1]"):
        response = hostile_client.post("/api/check", json={"robot": spec, "target": target, "answer": "1"})
        assert_problem(response, 422, loc=["target"])


def test_more_than_8_joints(hostile_client):
    spec = {"joints": [{"type": "R", "a": "1"} for _ in range(9)]}
    for endpoint in DERIVATIONS:
        assert_problem(hostile_client.post(endpoint, json={"robot": spec}), 422, loc=["joints"])
    assert_problem(hostile_client.post("/api/evaluate", json={"robot": spec, "q": [0.0] * 8}), 422, loc=["joints"])
    assert_problem(hostile_client.post("/api/check", json={"robot": spec, "target": "T[1,4]", "answer": "1"}), 422, loc=["joints"])
    # q itself is capped at 8 values by the schema
    assert_problem(hostile_client.post("/api/evaluate", json={"robot": "planar-2r", "q": [0.0] * 9}), 422, loc=["q"])


def test_eight_joints_are_accepted_by_evaluate(hostile_client):
    spec = {"joints": [{"type": "R", "a": "0.1"} for _ in range(8)]}
    response = hostile_client.post("/api/evaluate", json={"robot": spec, "q": [0.1] * 8})
    assert response.status_code == 200, response.text[:500]


@pytest.mark.parametrize("text,where", [
    ('{"robot": "planar-2r", "q": [NaN, 0.0]}', "q"),
    ('{"robot": "planar-2r", "q": [0.0, Infinity]}', "q"),
    ('{"robot": "planar-2r", "q": [0.0, -Infinity]}', "q"),
    ('{"robot": "planar-2r", "q": [0.0, 1e999]}', "q"),
    ('{"robot": "planar-2r", "q": [0.0, 0.0], "qd": [NaN, 0.0]}', "qd"),
    ('{"robot": "planar-2r", "q": [0.0, 0.0], "qdd": [0.0, NaN]}', "qdd"),
    ('{"robot": "planar-2r", "q": [0.0, 0.0], "parameters": {"l1": NaN}}', "parameters"),
    ('{"robot": "planar-2r", "q": [0.0, 0.0], "parameters": {"l1": Infinity}}', "parameters"),
])
def test_nan_and_infinity_in_request_values(hostile_client, text, where):
    response = post_json_text(hostile_client, "/api/evaluate", text)
    body = assert_problem(response, 422)
    assert "finite" in body["detail"] or "finite" in json.dumps(body["errors"]), body


@pytest.mark.parametrize("endpoint", SPEC_ENDPOINTS)
def test_nan_in_the_spec(hostile_client, endpoint):
    spec = json.dumps(two_link_spec())
    cases = {
        "parameter": (spec.replace('"l1": 1.0', '"l1": NaN'), ["parameters", "l1"]),
        "cell": (spec.replace('"a": "l2"', '"a": NaN'), ["joints", 1, "a"]),
        "limit": (spec.replace('"theta": "q2"}', '"theta": "q2", "limits": [NaN, 1.0]}'), ["joints", 1, "limits", 0]),
        "gravity": (spec.replace('"-g"', "Infinity"), ["gravity", 1]),
    }
    for label, (text, loc) in cases.items():
        assert "NaN" in text or "Infinity" in text, label
        text = '{"robot": ' + text + extra_fields_text(endpoint) + "}"
        response = post_json_text(hostile_client, endpoint, text)
        assert_problem(response, 422, loc=loc)


@pytest.mark.parametrize("depth", [50, 500, 10_000, 100_000])
@pytest.mark.parametrize("endpoint", SPEC_ENDPOINTS)
def test_deeply_nested_json(hostile_client, endpoint, depth):
    """Nested lists where the robot, a cell or q should be: 4xx (400 or 422), fast."""
    nested = "[" * depth + "]" * depth
    if len(nested) > 60_000:
        nested = "[" * 30_000 + "]" * 30_000
    texts = [
        '{"robot": ' + nested + ', "q": [0.0, 0.0]}',
        '{"robot": {"joints": [{"type": "R", "a": ' + nested + '}]}, "q": [0.0]}',
        '{"robot": "planar-2r", "q": ' + nested + "}",
    ]
    for text in texts:
        if endpoint != "/api/evaluate":
            text = text.replace(', "q": [0.0, 0.0]}', "}").replace(', "q": [0.0]}', "}")
        started = time.monotonic()
        response = post_json_text(hostile_client, endpoint, text)
        assert time.monotonic() - started < 10.0
        assert_4xx_problem(response)
        assert response.status_code in (400, 422), response.status_code


def test_deeply_nested_objects(hostile_client):
    nested = '{"a": ' * 8_000 + "1" + "}" * 8_000
    response = post_json_text(hostile_client, "/api/kinematics", '{"robot": ' + nested + "}")
    assert response.status_code in (400, 422)
    assert_4xx_problem(response)


def test_a_10_mb_body_is_413_before_parsing(hostile_client):
    started = time.monotonic()
    response = post_json_text(hostile_client, "/api/evaluate", b"{" * 10_000_000)
    assert time.monotonic() - started < 10.0
    body = assert_problem(response, 413, loc=["body"])
    assert "65536" in body["detail"]
    assert_secure_headers(response)
    # a valid JSON document just over the cap is refused too; just under it is parsed
    padding = "x" * (64 * 1024)
    assert_problem(hostile_client.post("/api/evaluate", json={"robot": "planar-2r", "q": [0, 0], "pad": padding}), 413)
    under = hostile_client.post("/api/evaluate", json={"robot": "planar-2r", "q": [0, 0], "pad": "x" * 60_000})
    assert_problem(under, 422, loc=["pad"])  # extra keys are refused by the schema


@pytest.mark.parametrize("endpoint,body,loc", [
    ("/api/evaluate", {"robot": 5, "q": [0, 0]}, None),
    ("/api/evaluate", {"robot": None, "q": [0, 0]}, None),
    ("/api/evaluate", {"robot": ["planar-2r"], "q": [0, 0]}, None),
    ("/api/evaluate", {"robot": "planar-2r", "q": "0, 0"}, ["q"]),
    ("/api/evaluate", {"robot": "planar-2r", "q": [[0], 0]}, None),
    ("/api/evaluate", {"robot": "planar-2r", "q": {"q1": 0}}, ["q"]),
    ("/api/evaluate", {"robot": "planar-2r", "q": [0, 0], "qd": "fast"}, None),
    ("/api/evaluate", {"robot": "planar-2r", "q": [0, 0], "parameters": [1, 2]}, None),
    ("/api/evaluate", {"robot": "planar-2r", "q": [0, 0], "parameters": {"l1": "long"}}, None),
    ("/api/evaluate", {"robot": "planar-2r"}, ["q"]),
    ("/api/evaluate", {"q": [0, 0]}, ["robot"]),
    ("/api/evaluate", {"robot": "planar-2r", "q": [0, 0], "extra": 1}, ["extra"]),
    ("/api/kinematics", {"robot": 3.5}, None),
    ("/api/kinematics", {}, ["robot"]),
    ("/api/kinematics", {"robot": "planar-2r", "extra": 1}, ["extra"]),
    ("/api/kinematics", {"robot": {"joints": "RRR"}}, ["joints"]),
    ("/api/kinematics", {"robot": {"joints": []}}, ["joints"]),
    ("/api/kinematics", {"robot": {"joints": [1, 2]}}, ["joints", 0]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "X"}]}}, ["joints", 0, "type"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R", "a": True}]}}, ["joints", 0, "a"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R", "a": {"x": 1}}]}}, ["joints", 0, "a"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R", "a": [1]}]}}, ["joints", 0, "a"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R", "theta": "1"}]}}, ["joints", 0, "theta"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "P", "d": "2"}]}}, ["joints", 0, "d"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R", "q": "__x"}]}}, ["joints", 0, "q"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R", "q": "q1_dot"}]}}, ["joints", 0, "q"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R", "q": 7}]}}, ["joints", 0, "q"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R"}, {"type": "R", "q": "q1"}]}}, ["joints", 1, "q"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R", "limits": "wide"}]}}, ["joints", 0, "limits"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R", "limits": [1, -1]}]}}, ["joints", 0, "limits"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R", "colour": "red"}]}}, ["joints", 0, "colour"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R"}], "convention": "weird"}}, ["convention"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R"}], "name": 5}}, ["name"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R"}], "parameters": [1]}}, ["parameters"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R"}], "parameters": {"q1": 1.0}}}, ["parameters", "q1"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R"}], "parameters": {"sin": 1.0}}}, ["parameters", "sin"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R"}], "parameters": {"l": "1"}}}, ["parameters", "l"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R"}], "gravity": ["0", "0"]}}, ["gravity"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R"}], "gravity": ["0", "0", "q1"]}}, ["gravity"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R"}], "bodies": {"x": 1}}}, ["bodies"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R"}], "bodies": [{"mass": "1", "frame": 5}]}}, ["bodies", 0, "frame"]),
    ("/api/kinematics", {"robot": {"joints": [{"type": "R"}], "unknown": 1}}, ["unknown"]),
    ("/api/dynamics", {"robot": {"joints": [{"type": "R"}], "links": []}}, ["links"]),
    ("/api/dynamics", {"robot": {"joints": [{"type": "R"}], "links": [{"mass": "-1"}]}}, ["links", 0, "mass"]),
    ("/api/dynamics", {"robot": {"joints": [{"type": "R"}], "links": [{"mass": "1", "com": [0, 0]}]}}, ["links", 0, "com"]),
    ("/api/dynamics", {"robot": {"joints": [{"type": "R"}], "links": [{"mass": "1", "inertia": [[1, 2, 0], [0, 1, 0], [0, 0, 1]]}]}},
     ["links", 0, "inertia"]),
    ("/api/dynamics", {"robot": {"joints": [{"type": "R"}]}}, ["links"]),
])
def test_wrong_types_and_invalid_specs(hostile_client, endpoint, body, loc):
    response = hostile_client.post(endpoint, json=body)
    if loc is None:
        assert_problem(response, 422)
    else:
        assert_problem(response, 422, loc_prefix=loc)


@pytest.mark.parametrize("text", ['{"robot": ', "{'robot': 'planar-2r'}", '{"robot": "planar-2r",}', "nul\x00l", "[1, 2",
                                  '{"robot": "planar-2r" "q": [0, 0]}', "\ufeff{"])
@pytest.mark.parametrize("endpoint", SPEC_ENDPOINTS)
def test_malformed_json_is_400(hostile_client, endpoint, text):
    response = post_json_text(hostile_client, endpoint, text)
    assert_problem(response, 400, loc=["body"])


@pytest.mark.parametrize("content,headers", [
    (b"\xff\xfe\x00{", {"content-type": "application/json"}),
    ('{"robot": "planar-2r", "q": [' + "9" * 5000 + ", 0]}", {"content-type": "application/json"}),
])
def test_undecodable_json_is_a_400_problem(hostile_client, content, headers):
    response = hostile_client.post("/api/evaluate", content=content, headers=headers)
    assert_problem(response, 400)


@pytest.mark.parametrize("content,headers", [
    (b"", {"content-type": "application/json"}),
    (b"null", {"content-type": "application/json"}),
    (b"[1, 2]", {"content-type": "application/json"}),
    (b'"planar-2r"', {"content-type": "application/json"}),
    (b'{"robot": "planar-2r", "q": [0, 0]}', {"content-type": "text/plain"}),
    (b'{"robot": "planar-2r", "q": [0, 0]}', {}),
    (b"robot=planar-2r", {"content-type": "application/x-www-form-urlencoded"}),
])
def test_bodies_that_are_not_a_request_object(hostile_client, content, headers):
    response = hostile_client.post("/api/evaluate", content=content, headers=headers)
    assert_4xx_problem(response)
    assert response.status_code in (400, 415, 422)


@pytest.mark.parametrize("method,path,status", [
    ("GET", "/nope", 404),
    ("GET", "/api", 404),
    ("GET", "/api/robots/planar-2r/extra", 404),
    ("POST", "/api/check-this", 404),
    ("GET", "/../../etc/passwd", 404),
    ("GET", "/api/kinematics", 405),
    ("GET", "/api/dynamics", 405),
    ("GET", "/api/evaluate", 405),
    ("PUT", "/api/robots", 405),
    ("DELETE", "/api/robots/planar-2r", 405),
    ("POST", "/healthz", 405),
    ("PATCH", "/api/kinematics", 405),
])
def test_unknown_routes_and_wrong_methods(hostile_client, method, path, status):
    response = hostile_client.request(method, path)
    body = assert_problem(response, status)
    assert_secure_headers(response)
    if status == 405:
        assert body["detail"].startswith(method)


@pytest.mark.parametrize("robot_id", ["nope", "PLANAR-2R", "../robots/planar-2r", "/etc/passwd", "planar-2r.yaml", "robots/puma560.yaml"])
def test_unknown_robot_ids_are_404(hostile_client, robot_id):
    for endpoint in SPEC_ENDPOINTS:
        assert_problem(hostile_client.post(endpoint, json=request_body(endpoint, robot_id)), 404, loc=["robot"])


@pytest.mark.parametrize("robot_id", ["nope", "PLANAR-2R", "..%2Frobots%2Fplanar-2r", "planar-2r.yaml", "%2Fetc%2Fpasswd"])
def test_unknown_robot_spec_is_404(hostile_client, robot_id):
    response = hostile_client.get(f"/api/robots/{robot_id}")
    assert_problem(response, 404)


def test_values_that_cannot_be_used_at_evaluation(hostile_client):
    cases = [
        {"robot": "planar-2r", "q": [0.0]},
        {"robot": "planar-2r", "q": [0.0, 0.0, 0.0]},
        {"robot": "planar-2r", "q": [0.0, 0.0], "qd": [1.0]},
        {"robot": "planar-2r", "q": [0.0, 0.0], "qdd": [1.0, 2.0, 3.0]},
        {"robot": "planar-2r", "q": [0.0, 0.0], "parameters": {"unknown": 1.0}},
        {"robot": "planar-2r", "q": [0.0, 0.0], "parameters": {"q1": 1.0}},
        {"robot": "planar-2r", "q": [0.0, 0.0], "parameters": {"__class__": 1.0}},
        {"robot": "planar-2r", "q": [0.0, 0.0], "parameters": {"l1": 1e308, "l2": 1e308}},
        {"robot": {"joints": [{"type": "R", "a": "l1"}]}, "q": [0.0]},  # no value for l1
    ]
    for body in cases:
        response = hostile_client.post("/api/evaluate", json=body)
        assert_problem(response, 422)


def test_the_service_still_answers_after_all_that(hostile_client):
    response = hostile_client.post("/api/kinematics", json={"robot": "planar-2r"})
    assert response.status_code == 200
    assert response.json()["T"]["entries"][0][3] == "l1*cos(q1) + l2*cos(q1 + q2)"
