"""A client generated from /openapi.json by openapi-python-client builds and talks to a live server.

The generator reads nothing but the published schema, so a wrong or unresolvable schema shows up here as a client
that does not build, does not import, or cannot send or read the contract's shapes.
"""

from __future__ import annotations

import importlib
import math
import shutil
import subprocess
import sys

import pytest
from page.support import live_server

GENERATOR = shutil.which("openapi-python-client") or str(__import__("pathlib").Path(sys.executable).with_name("openapi-python-client"))


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with live_server(tmp_path_factory.mktemp("client") / "cache", warm=False) as url:
        yield url


@pytest.fixture(scope="module")
def generated(server, tmp_path_factory):
    out = tmp_path_factory.mktemp("generated")
    result = subprocess.run([GENERATOR, "generate", "--url", server + "/openapi.json", "--output-path", str(out / "dhlab_client"),
                             "--meta", "none"], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    # the one part it leaves out: the room's QR code, an SVG image (not JSON)
    assert "Unable" not in result.stdout and result.stdout.count("WARNING") <= 1, result.stdout
    sys.path.insert(0, str(out))
    try:
        yield importlib.import_module("dhlab_client")
    finally:
        sys.path.remove(str(out))


def test_the_generated_client_evaluates_a_builtin_and_a_spec(server, generated):
    from dhlab_client.api.evaluate import evaluate_api_evaluate_post
    from dhlab_client.models import EvaluateRequest, EvaluateResponse, RobotSpec, RobotSpecJointsItem, RobotSpecJointsItemType, RobotSpecParametersType0

    client = generated.Client(base_url=server, timeout=__import__("httpx").Timeout(60.0))
    # openapi-python-client 0.29.1 cannot parse a model with a property named d or D back (its from_dict names its
    # input dict `d`, and the DH offset or the inertia matrix overwrites it): read the spec as JSON, build the model
    # with its constructors
    raw = client.get_httpx_client().get("/api/robots/planar-2r").json()
    l1, l2 = raw["parameters"]["l1"], raw["parameters"]["l2"]  # the robot file's numbers; the closed form below
    parameters = RobotSpecParametersType0()
    parameters.additional_properties = {"l1": l1, "l2": l2}
    spec = RobotSpec(joints=[RobotSpecJointsItem(type_=RobotSpecJointsItemType("R"), a=f"l{i}", alpha="0", d="0", theta=f"q{i}")
                             for i in (1, 2)], parameters=parameters)
    q1, q2 = 0.3, 1.2
    expected = (l1 * math.cos(q1) + l2 * math.cos(q1 + q2), l1 * math.sin(q1) + l2 * math.sin(q1 + q2))
    for robot in ("planar-2r", spec):
        # the same bug makes the EvaluateResponse model unreadable (its D becomes `d`): the request is the generated
        # client's own (model, serialisation, route), the answer is read as the JSON it is
        request = evaluate_api_evaluate_post._get_kwargs(body=EvaluateRequest(robot=robot, q=[q1, q2]))
        answer = client.get_httpx_client().request(**request)
        assert answer.status_code == 200, answer.text
        body = answer.json()
        assert math.isclose(body["T"][0][3], expected[0], abs_tol=1e-12) and math.isclose(body["T"][1][3], expected[1], abs_tol=1e-12)
        assert body["rank"] == 2 and len(body["jacobian"]) == 6
        assert set(body) <= set(EvaluateResponse.__annotations__) | {"T", "D", "C"}  # every key is one the schema names


def test_the_generated_client_reads_a_problem_document(server, generated):
    from dhlab_client.api.evaluate import evaluate_api_evaluate_post
    from dhlab_client.models import EvaluateRequest, ProblemDocument

    client = generated.Client(base_url=server)
    answer = evaluate_api_evaluate_post.sync(client=client, body=EvaluateRequest(robot="planar-2r", q=[0.1, 0.2, 0.3]))
    assert isinstance(answer, ProblemDocument) and answer.status == 422
    assert answer.type_ == "tag:dhlab,2026:unusable-content" and answer.errors[0].loc == ["q"]
