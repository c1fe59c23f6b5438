"""Helpers for the REST API tests (tests/api): apps, clients, a live server, problem documents, numeric read-back.

* :func:`settings` builds the service settings every test uses: no warming,
  a temporary cache directory, an explicit derivation time limit;
* :func:`open_client` is ``with TestClient(create_app(...)) as client`` (the
  lifespan starts and stops the worker pool), never re-raising server errors,
  so a bug shows as its 500 answer;
* :class:`LiveServer` runs uvicorn on 127.0.0.1 on a free port in a thread;
* :func:`assert_problem` checks an RFC 9457 problem document (docs/contract.md, "Errors");
* :func:`matrix_function` / :func:`expression_function` parse result strings
  back (``parse_expression`` with a large length cap) and lambdify them with
  the robot's parameter values, for comparison with ``app.numeric``;
* :func:`pool_workers` lists the pebble worker processes of this test process
  (children whose command line is multiprocessing's ``spawn_main``), from /proc.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import sympy

from app.model.expressions import parse_expression
from tests.polling import wait_for as wait_for

try:  # the answer comparison of the numeric tests (to round-off: compiled kernels and direct algorithms agree so)
    from numeric_support import assert_same_answer  # noqa: F401
except ModuleNotFoundError:  # pragma: no cover - tests/numeric not on sys.path yet
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "numeric"))
    from numeric_support import assert_same_answer  # noqa: F401

READ_BACK_LENGTH = 10_000_000
PROBLEM_KEYS = {"type", "title", "status", "detail", "errors"}
SECURE_HEADERS = {
    "x-content-type-options": "nosniff",
    "referrer-policy": "no-referrer",
    "x-frame-options": "SAMEORIGIN",
    "cross-origin-opener-policy": "same-origin",
}
HTTP_TIMEOUT = 120.0  # seconds, for every request to a live server


def settings(cache_dir: Path | str | None, **overrides: Any) -> dict[str, Any]:
    """Service settings for a test: no warming, the given cache directory, 2 workers, a 60 s limit."""
    values: dict[str, Any] = {
        "derive_timeout": 60.0,
        "cache_dir": Path(cache_dir) if cache_dir is not None else None,
        "workers": 2,
        "queue_size": 16,
        "worker_memory_mb": 3072,
        "max_body_bytes": 64 * 1024,
        "cors_origins": [],
        "warm_builtins": False,
    }
    values.update(overrides)
    return values


def make_app(cache_dir: Path | str | None, **overrides: Any):
    from app.main import create_app

    return create_app(settings(cache_dir, **overrides))


@contextlib.contextmanager
def open_client(cache_dir: Path | str | None, **overrides: Any) -> Iterator[Any]:
    """A TestClient over a fresh app whose lifespan (worker pool) runs for the ``with`` block."""
    from fastapi.testclient import TestClient

    app = make_app(cache_dir, **overrides)
    with TestClient(app, raise_server_exceptions=False) as client:
        yield client


def post_json_text(client, path: str, text: str | bytes, **kwargs):
    """POST a raw JSON text (for NaN literals, malformed or deeply nested JSON)."""
    content = text.encode() if isinstance(text, str) else text
    return client.post(path, content=content, headers={"content-type": "application/json"}, **kwargs)


# ---------------------------------------------------------------------------
# live server
# ---------------------------------------------------------------------------


class LiveServer:
    """uvicorn serving ``app`` on 127.0.0.1 (a free port) in a background thread, lifespan included."""

    def __init__(self, app, start_timeout: float = 60.0, **options):
        """``options``: more of uvicorn.Config's settings (``ws_per_message_deflate=False``, as ``dhlab serve``)."""
        import uvicorn

        self.app = app
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._socket.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._socket.bind(("127.0.0.1", 0))
        self.port = self._socket.getsockname()[1]
        self.url = f"http://127.0.0.1:{self.port}"
        config = uvicorn.Config(app, log_level="warning", lifespan="on", timeout_keep_alive=30, backlog=2048, **options)
        self.server = uvicorn.Server(config)
        self._thread = threading.Thread(target=self.server.run, kwargs={"sockets": [self._socket]}, daemon=True)
        self._start_timeout = start_timeout

    def __enter__(self) -> LiveServer:
        self._thread.start()
        deadline = time.monotonic() + self._start_timeout
        while not self.server.started:
            if not self._thread.is_alive() or time.monotonic() > deadline:
                raise RuntimeError("the live server did not start")
            time.sleep(0.05)
        return self

    def __exit__(self, *exc) -> None:
        self.server.should_exit = True
        self._thread.join(timeout=30)
        with contextlib.suppress(OSError):
            self._socket.close()


# ---------------------------------------------------------------------------
# problem documents
# ---------------------------------------------------------------------------


def assert_problem(response, status: int, loc: list | None = None, loc_prefix: list | None = None) -> dict:
    """``response`` is an RFC 9457 problem document with ``status``; optionally one error has ``loc``
    (exactly) or a loc starting with ``loc_prefix``.  Returns the document."""
    assert response.status_code == status, (response.status_code, response.text[:2000])
    assert response.headers["content-type"].split(";")[0].strip() == "application/problem+json", response.headers
    body = response.json()
    assert set(body) >= PROBLEM_KEYS, body
    assert isinstance(body["type"], str) and body["type"]
    assert isinstance(body["title"], str) and body["title"]
    assert body["status"] == status
    assert isinstance(body["detail"], str) and body["detail"]
    assert isinstance(body["errors"], list)
    for item in body["errors"]:
        assert set(item) >= {"loc", "msg"}, item
        assert isinstance(item["loc"], list) and all(isinstance(p, (str, int)) for p in item["loc"]), item
        assert isinstance(item["msg"], str) and item["msg"], item
    assert "Traceback" not in response.text and 'File "' not in response.text
    locs = [item["loc"] for item in body["errors"]]
    if loc is not None:
        assert loc in locs, (loc, locs, body["detail"])
    if loc_prefix is not None:
        assert any(found[: len(loc_prefix)] == loc_prefix for found in locs), (loc_prefix, locs)
    return body


def assert_4xx_problem(response) -> dict:
    assert 400 <= response.status_code < 500, (response.status_code, response.text[:2000])
    return assert_problem(response, response.status_code)


def assert_secure_headers(response) -> None:
    for name, value in SECURE_HEADERS.items():
        assert response.headers.get(name) == value, (name, dict(response.headers))


# ---------------------------------------------------------------------------
# reading results back into numbers
# ---------------------------------------------------------------------------


def read_back(text: str) -> sympy.Expr:
    """A result string parsed with the cell language's parser (results are longer than a spec cell)."""
    return parse_expression(text, max_length=READ_BACK_LENGTH)


def _lambdify(variables: list[sympy.Symbol], expressions: list[sympy.Expr], parameters: dict[str, float]):
    values = {sympy.Symbol(name, real=True): sympy.Float(value) for name, value in parameters.items()}
    substituted = [sympy.sympify(e).xreplace(values) for e in expressions]
    leftover = set().union(*(e.free_symbols for e in substituted)) - set(variables) if substituted else set()
    assert not leftover, f"symbols without a value in a result: {sorted(map(str, leftover))}"
    return sympy.lambdify(variables, substituted, modules="math")


def matrix_function(matrix: dict, variables: list[str], parameters: dict[str, float]):
    """f(*values) -> numpy array of a Matrix answer ``{"rows", "cols", "entries"}``."""
    rows, cols = matrix["rows"], matrix["cols"]
    flat = [read_back(cell) for row in matrix["entries"] for cell in row]
    symbols = [sympy.Symbol(v, real=True) for v in variables]
    f = _lambdify(symbols, flat, parameters)
    return lambda *values: np.array(f(*values), dtype=float).reshape(rows, cols)


def expressions_function(texts: list[str], variables: list[str], parameters: dict[str, float]):
    """f(*values) -> numpy vector of expression strings."""
    symbols = [sympy.Symbol(v, real=True) for v in variables]
    f = _lambdify(symbols, [read_back(t) for t in texts], parameters)
    return lambda *values: np.array(f(*values), dtype=float)


def random_configuration(rng: np.random.Generator, limits, margin: float = 0.05) -> list[float]:
    """A random q strictly inside the joint limits."""
    q = []
    for lower, upper in limits:
        span = upper - lower
        q.append(float(rng.uniform(lower + margin * span, upper - margin * span)))
    return q


def close(actual, expected, rtol: float = 1e-7, atol: float = 1e-8) -> bool:
    actual = np.asarray(actual, dtype=float)
    expected = np.asarray(expected, dtype=float)
    scale = max(1.0, float(np.max(np.abs(expected)))) if expected.size else 1.0
    return actual.shape == expected.shape and bool(np.allclose(actual, expected, rtol=rtol, atol=atol * scale))


# ---------------------------------------------------------------------------
# specs used by several tests
# ---------------------------------------------------------------------------

ZERO_INERTIA = [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "0"]]


def two_link_spec(**cell_overrides: Any) -> dict[str, Any]:
    """A valid planar 2R spec with links; ``cell_overrides`` maps (joint index, key) strings like "1.a"."""
    spec: dict[str, Any] = {
        "name": "test 2R",
        "convention": "standard",
        "joints": [
            {"type": "R", "q": "q1", "a": "l1", "alpha": "0", "d": "0", "theta": "q1"},
            {"type": "R", "q": "q2", "a": "l2", "alpha": "0", "d": "0", "theta": "q2"},
        ],
        "parameters": {"l1": 1.0, "l2": 0.8, "m1": 1.0, "m2": 1.0, "g": 9.81},
        "links": [
            {"mass": "m1", "com": ["-l1/2", "0", "0"], "inertia": [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "1/10"]]},
            {"mass": "m2", "com": ["-l2/2", "0", "0"], "inertia": [["0", "0", "0"], ["0", "0", "0"], ["0", "0", "1/20"]]},
        ],
        "gravity": ["0", "-g", "0"],
    }
    for where, value in cell_overrides.items():
        index, key = where.split(".")
        spec["joints"][int(index)][key] = value
    return spec


def slow_spec(joints: int = 6) -> dict[str, Any]:
    """A robot whose kinematics derivation takes far longer than a few seconds: every DH cell but θ symbolic,
    symbolic twists included (they break the core's angle grouping)."""
    n = joints
    return {
        "name": f"slow {n}R",
        "joints": [
            {"type": "R", "q": f"q{i}", "a": f"a{i}", "alpha": f"al{i}", "d": f"d{i}", "theta": f"q{i}"}
            for i in range(1, n + 1)
        ],
        "parameters": {
            **{f"a{i}": 0.1 * i for i in range(1, n + 1)},
            **{f"al{i}": 0.3 + 0.1 * i for i in range(1, n + 1)},
            **{f"d{i}": 0.05 * i for i in range(1, n + 1)},
        },
    }


# ---------------------------------------------------------------------------
# worker processes
# ---------------------------------------------------------------------------


def _children_of(pid: int) -> list[int]:
    children = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", "rb") as handle:
                stat = handle.read().decode(errors="replace")
        except OSError:
            continue
        # the command name (field 2) is in parentheses and may contain spaces: split after the last ')'
        fields = stat[stat.rfind(")") + 2 :].split()
        if fields and fields[0] != "Z" and int(fields[1]) == pid:
            children.append(int(entry))
    return children


def _command_line(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as handle:
            return handle.read().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def pool_workers(app=None) -> set[int]:
    """PIDs of the live worker processes of ``app``'s derivation pool (children of this process running
    multiprocessing's ``spawn_main``, not the resource tracker); without ``app``, of every pool in this process.

    Several apps may be alive at once (module-scoped fixtures), so a test that kills a worker names its app: its
    pool's worker PIDs come from pebble's bookkeeping, checked against /proc."""
    alive = {pid for pid in _children_of(os.getpid()) if "spawn_main" in _command_line(pid)}
    if app is None:
        return alive
    service = getattr(app.state, "workers", None)
    pool = getattr(service, "_pool", None)
    try:
        known = set(pool._pool_manager.worker_manager.workers)  # pebble 5 internals
    except AttributeError:
        return alive
    return known & alive


def cpu_ticks(pid: int) -> int:
    """utime + stime of a process, in clock ticks (0 if it is gone)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as handle:
            stat = handle.read().decode(errors="replace")
    except OSError:
        return 0
    fields = stat[stat.rfind(")") + 2 :].split()
    return int(fields[11]) + int(fields[12])


def canonical_json(value: Any) -> str:
    return json.dumps(value, sort_keys=True, allow_nan=True)


def finite_tree(value: Any) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, list):
        return all(finite_tree(v) for v in value)
    if isinstance(value, dict):
        return all(finite_tree(v) for v in value.values())
    return True
