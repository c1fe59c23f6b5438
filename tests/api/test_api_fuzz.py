"""Schema-driven fuzzing: schemathesis over /openapi.json, and random valid robot specs through every endpoint.

* ``test_every_operation_conforms_to_its_schema``: schemathesis generates
  requests from the OpenAPI schema (at most 12 examples per operation) and runs
  every check it has: answers documented, matching their schema and content type,
  schema-violating requests refused, and (``schemathesis_hooks.py``) every
  schema-valid request accepted, or refused only for content JSON Schema cannot
  state (422 ``tag:dhlab,2026:unusable-content``), never a 5xx but the documented
  503/504.
* ``test_random_valid_specs``: Hypothesis builds valid DH specs (1-4 joints,
  R and P, constant and symbolic cells, offsets, couplings, links) and sends
  them to /api/kinematics, /api/dynamics and /api/evaluate as schemathesis
  cases (so the answers are validated against the schema too); the numbers
  are compared with ``app.numeric``.  The derivation limit is 5 s: a 504 is a
  documented answer for a derivation that takes longer.
"""

from __future__ import annotations

import numpy as np
import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from schemathesis.checks import not_a_server_error, positive_data_acceptance

from app.model import robot_from_spec
from app.numeric.evaluate import evaluate
from app.numeric.numeric_robot import NumericRobot

from .schemathesis_hooks import schema_valid_request_accepted
from .support import close, make_app, matrix_function, random_configuration

FUZZ = settings(
    max_examples=12,  # per operation: cells now parse, so most examples reach a derivation
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=list(HealthCheck),
)
SPECS = settings(FUZZ, max_examples=12)
REQUEST_TIMEOUT = 60.0  # seconds; the derivation limit is 2 s (an example over it is a 504, checked like any answer)
# schema_valid_request_accepted stands in for both (schemathesis_hooks.py says why)
EXCLUDED = [positive_data_acceptance, not_a_server_error]
ADDED = [schema_valid_request_accepted]


@pytest.fixture(scope="module")
def api_schema(tmp_path_factory):
    app = make_app(tmp_path_factory.mktemp("fuzz-cache"), derive_timeout=2.0, workers=2, queue_size=16)
    loaded = schemathesis.openapi.from_asgi("/openapi.json", app)
    yield loaded
    # schemathesis started the app's lifespan (the worker pool) for its requests: stop it
    from schemathesis.python import asgi

    asgi.shutdown_lifespans()


schema = schemathesis.pytest.from_fixture("api_schema")
OPERATION_COUNTS: dict[str, int] = {}


def header(response, name: str) -> str:
    """A header of a schemathesis Response (headers map lower-case names to lists of values)."""
    values = {k.lower(): v for k, v in response.headers.items()}.get(name.lower(), [""])
    return values[0] if isinstance(values, list) else values


@schema.parametrize()
@FUZZ
def test_every_operation_conforms_to_its_schema(case):
    response = case.call_and_validate(excluded_checks=EXCLUDED, additional_checks=ADDED, timeout=REQUEST_TIMEOUT)
    OPERATION_COUNTS[case.operation.label] = OPERATION_COUNTS.get(case.operation.label, 0) + 1
    assert response.status_code < 500 or response.status_code in (503, 504), response.text[:500]
    if response.status_code >= 400:
        assert header(response, "content-type").startswith("application/problem+json"), response.headers
        body = response.json()
        assert body["status"] == response.status_code and isinstance(body["errors"], list)


def test_schemathesis_reached_every_operation(api_schema):
    """The parametrized fuzz test above ran (it comes first in this module) and sent requests to every operation."""
    every = {result.ok().label for result in api_schema.get_all_operations()}
    assert len(every) >= 17 and set(OPERATION_COUNTS) == every, (sorted(every - set(OPERATION_COUNTS)), OPERATION_COUNTS)
    assert all(count >= 5 for count in OPERATION_COUNTS.values()), OPERATION_COUNTS


# ---------------------------------------------------------------------------
# random valid specs
# ---------------------------------------------------------------------------

OFFSETS = ["", " + pi/2", " - pi/2", " + pi", " + 0.3", " - 1/4"]
TWISTS = ["0", "pi/2", "-pi/2", "pi", "0.25", "al"]
LENGTHS = ["0", "1", "0.5", "-0.2", "L", "2*L + 1/10"]


@st.composite
def valid_specs(draw, with_links: bool = False, max_joints: int = 4):
    n = draw(st.integers(1, max_joints))
    joints = []
    for i in range(1, n + 1):
        kind = draw(st.sampled_from("RRP"))
        q = f"q{i}"
        joint = {"type": kind, "q": q, "a": draw(st.sampled_from(LENGTHS)), "alpha": draw(st.sampled_from(TWISTS))}
        variable = q + draw(st.sampled_from(OFFSETS if kind == "R" else ["", " + 0.1", " + L"]))
        if kind == "R" and i > 1 and draw(st.booleans()):
            variable = f"{q} - q{i - 1}"  # a coupled drive
        if kind == "R":
            joint["theta"] = variable
            joint["d"] = draw(st.sampled_from(LENGTHS))
        else:
            joint["d"] = variable
            joint["theta"] = draw(st.sampled_from(["0", "pi/2", "-pi/2"]))
            joint["limits"] = [0.0, 1.0]
        joints.append(joint)
    spec = {"name": "random", "convention": draw(st.sampled_from(["standard", "modified"])), "joints": joints,
            "parameters": {"L": draw(st.sampled_from([0.3, 1.0, 0.75])), "al": 0.4, "m": 1.5}}
    if with_links:
        spec["links"] = [
            {"mass": draw(st.sampled_from(["1", "m", "0.5"])),
             "com": [draw(st.sampled_from(["0", "-L/2", "0.1"])), "0", draw(st.sampled_from(["0", "L"]))],
             "inertia": [["0.01", "0", "0"], ["0", draw(st.sampled_from(["0.02", "m/10"])), "0"], ["0", "0", "0.03"]]}
            for _ in joints
        ]
        spec["gravity"] = draw(st.sampled_from([["0", "0", "-g"], ["0", "-g", "0"]]))
    return spec


def _call(api_schema, path: str, body: dict):
    case = api_schema[path]["POST"].Case(body=body, media_type="application/json")
    response = case.call_and_validate(excluded_checks=EXCLUDED, additional_checks=ADDED, timeout=REQUEST_TIMEOUT)
    assert response.status_code < 500 or response.status_code in (503, 504), response.text[:500]
    return response


def _configuration(robot, seed: int) -> list[float]:
    model = NumericRobot.from_robot(robot)
    return random_configuration(np.random.default_rng(seed), model.limits)


@SPECS
@given(spec=valid_specs())
def test_random_valid_specs_kinematics(api_schema, spec):
    robot = robot_from_spec(spec)
    response = _call(api_schema, "/api/kinematics", {"robot": spec})
    assert response.status_code in (200, 504), (spec, response.status_code, response.text[:500])
    if response.status_code == 200:
        model = NumericRobot.from_robot(robot)
        body = response.json()
        T = matrix_function(body["T"], list(model.joint_names), model.parameters)
        J = matrix_function(body["jacobian"], list(model.joint_names), model.parameters)
        for seed in range(2):
            q = _configuration(robot, seed)
            assert close(T(*q), model.end_pose(q)), (spec, q)
            assert close(J(*q), model.jacobian(q)), (spec, q)


@settings(SPECS, max_examples=10)
@given(spec=valid_specs(with_links=True, max_joints=3))
def test_random_valid_specs_dynamics(api_schema, spec):
    robot = robot_from_spec(spec)
    response = _call(api_schema, "/api/dynamics", {"robot": spec})
    assert response.status_code in (200, 504), (spec, response.status_code, response.text[:500])
    if response.status_code == 200:
        model = NumericRobot.from_robot(robot)
        D = matrix_function(response.json()["D"], list(model.joint_names), model.parameters)
        q = _configuration(robot, 0)
        assert close(D(*q), model.inertia_matrix(q)), (spec, q)


@FUZZ
@given(spec=valid_specs(with_links=True, max_joints=8), seed=st.integers(0, 1000), with_rates=st.booleans())
def test_random_valid_specs_evaluate(api_schema, spec, seed, with_rates):
    robot = robot_from_spec(spec)
    q = _configuration(robot, seed)
    body = {"robot": spec, "q": q}
    if with_rates:
        body["qd"] = [0.5] * len(q)
        body["qdd"] = [-0.25] * len(q)
    response = _call(api_schema, "/api/evaluate", body)
    assert response.status_code == 200, (spec, response.status_code, response.text[:500])
    expected = evaluate(robot, q, body.get("qd"), body.get("qdd"))
    answer = response.json()
    assert set(answer) == set(expected)
    for key_, value in expected.items():
        if key_ in ("warnings", "rank", "near_singular"):
            assert answer[key_] == value
        else:
            assert close(answer[key_], value, rtol=1e-12, atol=1e-12), key_


def test_the_published_spec_schema_has_every_key_the_loader_takes():
    """The robot spec's JSON Schema (additionalProperties false) names exactly the keys app.model.spec accepts."""
    from app.api.spec_schema import BODY, JOINT, LINK, ROBOT_SPEC_SCHEMA
    from app.model import spec as loader

    assert set(ROBOT_SPEC_SCHEMA["properties"]) == loader.TOP_LEVEL_KEYS
    assert set(JOINT["properties"]) == loader.JOINT_KEYS
    assert set(LINK["properties"]) == loader.INERTIAL_KEYS
    assert set(BODY["properties"]) == loader.BODY_KEYS
