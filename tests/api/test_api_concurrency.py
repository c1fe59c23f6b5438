"""A live uvicorn server on 127.0.0.1: 200 concurrent mixed requests (evaluate, kinematics and dynamics of small
robots, checks, robot lists and specs, health), none lost and none wrong; a streamed
oversize body; a client that gives up does not cancel the derivation for the others.

The expected answers come from a separate app (its own cache) asked one request
at a time; the live server starts cold, so identical concurrent derivations
meet in flight (single-flight) and each distinct one is computed exactly once.
"""

from __future__ import annotations

import asyncio
import json
import time

import httpx
import numpy as np
import pytest

from .support import HTTP_TIMEOUT, LiveServer, assert_same_answer, assert_secure_headers, make_app, open_client

TOTAL = 200
KINEMATICS = ["planar-2r", "planar-2r-remote", "planar-3r", "cartesian-3p", "five-bar-parallelogram", "scara"]
DYNAMICS = ["planar-2r", "planar-2r-remote", "cartesian-3p", "five-bar-parallelogram", "scara"]
EVALUATE = ["planar-2r", "planar-3r", "scara", "puma560", "stanford", "articulated-6r-spherical-wrist", "five-bar-parallelogram"]
DOF = {"planar-2r": 2, "planar-2r-remote": 2, "planar-3r": 3, "cartesian-3p": 3, "five-bar-parallelogram": 2, "scara": 4,
       "puma560": 6, "stanford": 6, "articulated-6r-spherical-wrist": 6}


def mixed_requests() -> list[tuple[str, str, dict | None]]:
    """TOTAL (method, path, body) tuples, a deterministic mix of every endpoint."""
    rng = np.random.default_rng(20240601)
    requests: list[tuple[str, str, dict | None]] = []
    for i in range(TOTAL):
        kind = i % 5
        if kind == 0:
            robot = EVALUATE[int(rng.integers(len(EVALUATE)))]
            n = DOF[robot]
            q = [round(float(x), 3) for x in rng.uniform(-1.0, 1.0, n)]
            q = [abs(x) * 0.5 if robot in ("scara",) and j == 2 else x for j, x in enumerate(q)]
            if robot == "stanford":
                q[2] = 0.5 + abs(q[2]) * 0.3
            requests.append(("POST", "/api/evaluate", {"robot": robot, "q": q, "qd": [0.1] * n}))
        elif kind == 1:
            requests.append(("POST", "/api/kinematics", {"robot": KINEMATICS[int(rng.integers(len(KINEMATICS)))]}))
        elif kind == 2:
            requests.append(("POST", "/api/dynamics", {"robot": DYNAMICS[int(rng.integers(len(DYNAMICS)))]}))
        elif kind == 3:
            requests.append(("GET", "/api/robots", None))
        else:
            choice = int(rng.integers(4))
            if choice == 0:
                requests.append(("GET", "/healthz", None))
            elif choice == 1:
                requests.append(("GET", f"/api/robots/{KINEMATICS[int(rng.integers(len(KINEMATICS)))]}", None))
            elif choice == 2:
                requests.append(("POST", "/api/evaluate", {"robot": "planar-2r", "q": [0.0]}))  # a 422, also an answer
            else:
                answer = ["l1*c1 + l2*c12", "l1*c1 + l2*c2", "l1*s1"][int(rng.integers(3))]
                requests.append(("POST", "/api/check", {"robot": "planar-2r", "target": "T[1,4]", "answer": answer}))
    return requests


def key(request: tuple[str, str, dict | None]) -> str:
    return json.dumps(request, sort_keys=True)


@pytest.fixture(scope="module")
def expected(tmp_path_factory):
    """The answer to each distinct request, asked one at a time of a separate app."""
    answers = {}
    with open_client(tmp_path_factory.mktemp("sequential-cache"), derive_timeout=120.0) as client:
        for request in mixed_requests():
            if key(request) in answers:
                continue
            method, path, body = request
            response = client.request(method, path, json=body)
            assert response.status_code in (200, 422), (request, response.status_code, response.text[:300])
            answers[key(request)] = (response.status_code, response.json())
    return answers


def _planar_2r_value(text: str, point: dict[str, float]) -> float:
    import sympy

    from .support import read_back

    names = {"c1": "cos(q1)", "c12": "cos(q1 + q2)", "s1": "sin(q1)", "c2": "cos(q2)"}
    for short, full in sorted(names.items(), key=lambda item: -len(item[0])):
        text = text.replace(short, full)
    expr = read_back(text).xreplace({sympy.Symbol(k, real=True): sympy.Float(v) for k, v in point.items()})
    return float(expr)


def _without_cache_detail(health: dict) -> dict:
    return {**health, "derivation_cache": {k: v for k, v in health.get("derivation_cache", {}).items() if k != "detail"}}


def same_answer(request, actual: dict, expected: dict) -> bool:
    """Equal answers; for /api/check, the counterexample may be another valid one (which one depends on the worker
    process that searched for it): it must be there exactly when expected, and its numbers right."""
    _, path, body = request
    if path == "/healthz" and isinstance(actual, dict) and isinstance(expected, dict):  # each app names its own cache directory
        return _without_cache_detail(actual) == _without_cache_detail(expected)
    if path == "/api/evaluate" and isinstance(actual, dict) and "frames" in actual and isinstance(expected, dict):
        try:  # to round-off: the robot's compiled kernel may answer one and the direct algorithms the other
            assert_same_answer(actual, expected)
        except AssertionError:
            return False
        return True
    if path != "/api/check" or not isinstance(actual, dict) or "counterexample" not in actual:
        return actual == expected
    if {k: v for k, v in actual.items() if k != "counterexample"} != {k: v for k, v in expected.items() if k != "counterexample"}:
        return False
    example, reference = actual["counterexample"], expected["counterexample"]
    if (example is None) != (reference is None):
        return False
    if example is None:
        return True
    point = {**example["q"], **example["parameters"]}
    right = _planar_2r_value("l1*c1 + l2*c12", point)
    given = _planar_2r_value(body["answer"], point)
    return abs(example["expected"] - right) < 1e-9 and abs(example["answer"] - given) < 1e-9 and abs(right - given) > 1e-9


async def _fire(url: str, requests) -> list:
    limits = httpx.Limits(max_connections=TOTAL, max_keepalive_connections=TOTAL)
    timeout = httpx.Timeout(HTTP_TIMEOUT, connect=30.0)
    async with httpx.AsyncClient(base_url=url, limits=limits, timeout=timeout) as client:
        async def one(request):
            method, path, body = request
            return await client.request(method, path, json=body)

        return await asyncio.gather(*(one(r) for r in requests), return_exceptions=True)


def test_200_concurrent_mixed_requests_none_lost_none_wrong(tmp_path, expected):
    requests = mixed_requests()
    distinct_derivations = {(path, body["robot"]) for _, path, body in requests if path in ("/api/kinematics", "/api/dynamics")}
    checks = sum(1 for _, path, _ in requests if path == "/api/check")  # run in the workers too, not cached
    assert checks >= 5
    app = make_app(tmp_path / "cache", derive_timeout=120.0, workers=2, queue_size=32)
    with LiveServer(app) as server:
        started = time.monotonic()
        responses = asyncio.run(asyncio.wait_for(_fire(server.url, requests), timeout=600))
        elapsed = time.monotonic() - started
        computed = app.state.workers.computed
    errors = [r for r in responses if isinstance(r, BaseException)]
    assert not errors, errors[:3]
    assert len(responses) == TOTAL
    wrong = []
    for request, response in zip(requests, responses):
        status, body = expected[key(request)]
        if response.status_code != status or not same_answer(request, response.json(), body):
            wrong.append((request, response.status_code, response.text[:200]))
        assert_secure_headers(response)
    assert not wrong, wrong[:3]
    assert computed == len(distinct_derivations) + checks, (computed, len(distinct_derivations), checks)
    assert elapsed < 300, elapsed


def test_a_streamed_oversize_body_is_413(tmp_path):
    """A chunked body (no Content-Length) over the 64 KiB cap is refused with a problem document."""
    app = make_app(tmp_path / "cache", workers=1)
    sent = 0

    def chunks():
        nonlocal sent
        for _ in range(10_000):  # at most 10 MB
            sent += 1024
            yield b" " * 1024

    with LiveServer(app) as server, httpx.Client(base_url=server.url, timeout=HTTP_TIMEOUT) as client:
        try:
            response = client.post("/api/evaluate", content=chunks(), headers={"content-type": "application/json"})
        except httpx.HTTPError:  # the server may close the connection after answering; then ask again below
            response = None
        if response is not None:
            assert response.status_code == 413, response.text[:300]
            assert response.headers["content-type"].startswith("application/problem+json")
        # the server is fine afterwards
        assert client.get("/healthz").status_code == 200


def test_a_client_that_gives_up_does_not_cancel_the_derivation(tmp_path):
    app = make_app(tmp_path / "cache", derive_timeout=120.0, workers=1)
    with LiveServer(app) as server:
        with httpx.Client(base_url=server.url, timeout=HTTP_TIMEOUT) as client:
            assert client.post("/api/kinematics", json={"robot": "planar-2r"}).status_code == 200
        with httpx.Client(base_url=server.url, timeout=0.3) as impatient:
            with pytest.raises(httpx.TimeoutException):
                impatient.post("/api/kinematics", json={"robot": "puma560"})  # about 2 s of work
        with httpx.Client(base_url=server.url, timeout=HTTP_TIMEOUT) as client:
            response = client.post("/api/kinematics", json={"robot": "puma560"})
            assert response.status_code == 200
        assert app.state.workers.computed == 2  # planar-2r, and puma560 once


def test_keep_alive_and_problem_documents_over_http(tmp_path):
    app = make_app(tmp_path / "cache", workers=1)
    with LiveServer(app) as server, httpx.Client(base_url=server.url, timeout=HTTP_TIMEOUT) as client:
        for _ in range(3):
            response = client.post("/api/evaluate", content=b'{"robot": ', headers={"content-type": "application/json"})
            assert response.status_code == 400
            assert response.headers["content-type"].startswith("application/problem+json")
            response = client.post("/api/evaluate", content=b"x" * 100_000, headers={"content-type": "application/json"})
            assert response.status_code == 413
            assert client.get("/healthz").json()["status"] == "ok"
