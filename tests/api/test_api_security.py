"""Security defaults: secure headers on every answer, no CORS unless configured, docs that work offline,
no internals in answers; and warming of the built-in robots' derivations at start-up."""

from __future__ import annotations

import re
import shutil
import time
from pathlib import Path

import pytest

from .support import assert_secure_headers, open_client, wait_for

EXTERNAL_URL = re.compile(r"""(?:https?:)?//[A-Za-z0-9.-]+\.[A-Za-z]{2,}""")
REFERENCE = re.compile(r"""(?:src|href)\s*=\s*["']([^"']+)["']""", re.IGNORECASE)
URL_IN_SCRIPT = re.compile(r"""(?:url|src|href)\s*[:=]\s*["']([^"']+)["']""", re.IGNORECASE)


@pytest.fixture(scope="module")
def app_client(tmp_path_factory):
    with open_client(tmp_path_factory.mktemp("security-cache"), workers=1) as client:
        yield client


@pytest.mark.parametrize("method,path,body,headers", [
    ("GET", "/healthz", None, {}),
    ("GET", "/api/robots", None, {}),
    ("GET", "/api/robots/planar-2r", None, {}),
    ("GET", "/api/robots/nope", None, {}),
    ("GET", "/openapi.json", None, {}),
    ("GET", "/docs", None, {}),
    ("GET", "/redoc", None, {}),
    ("GET", "/", None, {}),
    ("GET", "/nope", None, {}),
    ("DELETE", "/api/robots", None, {}),
    ("POST", "/api/evaluate", b'{"robot": "planar-2r", "q": [0, 0]}', {"content-type": "application/json"}),
    ("POST", "/api/evaluate", b'{"robot": "planar-2r", "q": [0]}', {"content-type": "application/json"}),
    ("POST", "/api/evaluate", b'{"robot": ', {"content-type": "application/json"}),
    ("POST", "/api/evaluate", b" " * 70_000, {"content-type": "application/json"}),
    ("POST", "/api/kinematics", b'{"robot": "planar-2r"}', {"content-type": "application/json"}),
    ("POST", "/api/check", b'{"robot": "planar-2r", "target": "T[1,4]", "answer": "l1*c1"}', {"content-type": "application/json"}),
])
def test_secure_headers_on_every_kind_of_answer(app_client, method, path, body, headers):
    response = app_client.request(method, path, content=body, headers=headers)
    assert response.status_code != 500
    assert_secure_headers(response)
    assert "server" not in {k.lower() for k in response.headers} or "python" not in response.headers.get("server", "").lower()


def test_no_cors_headers_unless_configured(app_client):
    origin = {"Origin": "https://evil.example"}
    for response in (
        app_client.get("/api/robots", headers=origin),
        app_client.post("/api/evaluate", json={"robot": "planar-2r", "q": [0, 0]}, headers=origin),
        app_client.options("/api/evaluate", headers={**origin, "Access-Control-Request-Method": "POST",
                                                       "Access-Control-Request-Headers": "content-type"}),
    ):
        assert not [h for h in response.headers if h.lower().startswith("access-control-")], dict(response.headers)
    preflight = app_client.options("/api/evaluate", headers={**origin, "Access-Control-Request-Method": "POST"})
    assert preflight.status_code in (404, 405)
    assert preflight.headers["content-type"].startswith("application/problem+json")


def test_cors_when_configured(tmp_path):
    allowed = "https://class.example"
    with open_client(tmp_path / "cache", workers=1, cors_origins=[allowed]) as client:
        response = client.get("/api/robots", headers={"Origin": allowed})
        assert response.headers.get("access-control-allow-origin") == allowed
        assert_secure_headers(response)
        preflight = client.options("/api/evaluate", headers={"Origin": allowed, "Access-Control-Request-Method": "POST",
                                                              "Access-Control-Request-Headers": "content-type"})
        assert preflight.status_code == 200
        assert preflight.headers.get("access-control-allow-origin") == allowed
        assert "POST" in preflight.headers.get("access-control-allow-methods", "")
        other = client.get("/api/robots", headers={"Origin": "https://evil.example"})
        assert other.headers.get("access-control-allow-origin") not in ("*", "https://evil.example")
        refused = client.options("/api/evaluate", headers={"Origin": "https://evil.example", "Access-Control-Request-Method": "POST"})
        assert refused.headers.get("access-control-allow-origin") not in ("*", "https://evil.example")


@pytest.mark.parametrize("page", ["/docs", "/redoc", "/"])
def test_pages_work_offline(app_client, page):
    """The HTML references no http(s) URL outside the app; every asset it names is served by the app itself."""
    response = app_client.get(page)
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/html")
    html = response.text
    assert not EXTERNAL_URL.findall(html), EXTERNAL_URL.findall(html)
    references = set(REFERENCE.findall(html)) | {u for u in URL_IN_SCRIPT.findall(html) if u.startswith("/")}
    assert references or page == "/", html[:500]
    for reference in sorted(references):
        if reference.startswith(("#", "data:", "mailto:")):
            continue
        assert not reference.startswith(("http:", "https:", "//")), reference
        asset = app_client.get(reference if reference.startswith("/") else f"/{reference}")
        assert asset.status_code == 200, (page, reference, asset.status_code)
        assert asset.content, reference


def test_the_docs_load_the_schema_from_the_app(app_client):
    html = app_client.get("/docs").text
    assert "/openapi.json" in html
    schema = app_client.get("/openapi.json").json()
    paths = set(schema["paths"])
    assert {"/healthz", "/api/robots", "/api/robots/{robot_id}", "/api/kinematics", "/api/dynamics",
            "/api/evaluate", "/api/check"} <= paths, paths
    for path, operations in schema["paths"].items():
        for method, operation in operations.items():
            if method == "post":
                assert {"400", "413", "422"} <= set(operation["responses"]), (path, operation["responses"].keys())


def test_problem_documents_reveal_no_internals(app_client):
    responses = [
        app_client.post("/api/kinematics", json={"robot": {"joints": [{"type": "R", "a": "__import__('os')"}]}}),
        app_client.post("/api/evaluate", json={"robot": "nope", "q": [0]}),
        app_client.get("/api/robots/../../etc/passwd"),
        app_client.post("/api/evaluate", content=b'{"robot": ', headers={"content-type": "application/json"}),
    ]
    for response in responses:
        assert 400 <= response.status_code < 500
        text = response.text
        assert "Traceback" not in text and "/work/" not in text and "site-packages" not in text and ".py" not in text


def test_the_cache_holds_json_text_only(tmp_path):
    """Results are stored as JSON (never pickle), so a cache file can never run code."""
    import json
    import sqlite3

    cache = tmp_path / "cache"
    with open_client(cache, workers=1) as client:
        assert client.post("/api/kinematics", json={"robot": "planar-2r"}).status_code == 200
        assert client.post("/api/dynamics", json={"robot": "planar-2r"}).status_code == 200
    with sqlite3.connect(cache / "derivations.sqlite3") as db:
        rows = db.execute("SELECT key, value, typeof(value) FROM derivation").fetchall()
    assert len(rows) == 2
    for key, value, kind in rows:
        assert re.fullmatch(r"[0-9a-f]{64}", key)
        assert kind == "text"
        assert isinstance(json.loads(value), dict)


# ---------------------------------------------------------------------------
# warming
# ---------------------------------------------------------------------------


def test_warming_derives_the_builtin_robots_in_the_background(tmp_path, monkeypatch):
    """With warm_builtins (the default), start-up is not blocked and the built-in robots' derivations are cached;
    a small robots directory (DHLAB_ROBOTS_DIR) keeps the test short."""
    robots = tmp_path / "robots"
    robots.mkdir()
    source = Path(__file__).resolve().parents[2] / "robots"
    for robot_id in ("planar-2r", "cartesian-3p"):
        shutil.copy(source / f"{robot_id}.yaml", robots / f"{robot_id}.yaml")
    monkeypatch.setenv("DHLAB_ROBOTS_DIR", str(robots))
    started = time.monotonic()
    with open_client(tmp_path / "cache", workers=1, warm_builtins=True) as client:
        assert time.monotonic() - started < 30  # the lifespan did not wait for the derivations
        assert client.get("/healthz").status_code == 200
        service = client.app.state.workers
        wait_for(lambda: service.computed >= 4, 120, interval=0.1, what="warming of 2 robots x 2 derivations")
        for robot_id in ("planar-2r", "cartesian-3p"):
            for kind in ("kinematics", "dynamics"):
                assert client.post(f"/api/{kind}", json={"robot": robot_id}).status_code == 200
        assert service.computed == 4  # all four answers came from the warmed cache
    with open_client(tmp_path / "cache", workers=1, warm_builtins=True) as client:
        time.sleep(1.0)
        assert client.app.state.workers.computed == 0  # already cached on disk: warming computes nothing


def test_stopping_while_warming_is_prompt(tmp_path):
    """Shut down while the (real, slow) built-in robots are being warmed: the lifespan ends in a bounded time."""
    with open_client(tmp_path / "cache", workers=1, warm_builtins=True) as client:
        assert client.get("/healthz").status_code == 200
        time.sleep(0.5)
        stopping = time.monotonic()
    assert time.monotonic() - stopping < 30
