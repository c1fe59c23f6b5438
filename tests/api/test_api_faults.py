"""Faults: time limits, killed workers, back-pressure, single-flight, corrupt and unusable caches.

Each scenario has its own app (``open_client``) with the worker count and time
limit it needs; every wait is bounded.
"""

from __future__ import annotations

import concurrent.futures
import json
import os
import signal
import sqlite3
import threading
import time

import pytest

from app.model import load_robot
from app.numeric.numeric_robot import NumericRobot

from .support import (
    assert_problem,
    close,
    cpu_ticks,
    matrix_function,
    open_client,
    pool_workers,
    slow_spec,
    wait_for,
)

CACHE_FILE = "derivations.sqlite3"


def planar_2r_T_is_right(body: dict) -> None:
    """The /api/kinematics answer of planar-2r has the right T0^2 at a few configurations."""
    model = NumericRobot.from_robot(load_robot("planar-2r"))
    T = matrix_function(body["T"], ["q1", "q2"], model.parameters)
    for q in ([0.3, -1.1], [2.0, 0.4]):
        assert close(T(*q), model.end_pose(q))


def in_thread(function, *args, **kwargs) -> concurrent.futures.Future:
    pool = concurrent.futures.ThreadPoolExecutor(max_workers=1)
    future = pool.submit(function, *args, **kwargs)
    pool.shutdown(wait=False)
    return future


# ---------------------------------------------------------------------------
# time limits
# ---------------------------------------------------------------------------


def test_a_derivation_over_its_limit_is_504_while_evaluate_still_answers(tmp_path):
    with open_client(tmp_path / "cache", derive_timeout=2.0, workers=2) as client:
        assert client.post("/api/kinematics", json={"robot": "planar-2r"}).status_code == 200  # workers are up
        assert client.post("/api/evaluate", json={"robot": "planar-2r", "q": [0.1, 0.2]}).status_code == 200
        started = time.monotonic()
        slow = in_thread(client.post, "/api/kinematics", json={"robot": slow_spec(6)})
        latencies = []
        for i in range(400):  # bounded: the derivation ends at its 2 s limit
            if slow.done():
                break
            t0 = time.monotonic()
            response = client.post("/api/evaluate", json={"robot": "puma560", "q": [0.1 * i % 3, 0.2, 0.3, 0.4, 0.5, 0.6]})
            latencies.append(time.monotonic() - t0)
            assert response.status_code == 200, response.text[:300]
            time.sleep(0.02)
        response = slow.result(timeout=60)
        elapsed = time.monotonic() - started
        body = assert_problem(response, 504)
        assert "2 s" in body["detail"]
        assert 1.5 < elapsed < 20.0, elapsed
        assert len(latencies) >= 5, latencies
        assert max(latencies) < 1.0 or sorted(latencies)[-2] < 0.5, latencies  # evaluate never waits for the derivation
        # the worker that ran over was replaced: the service derives again
        response = client.post("/api/kinematics", json={"robot": "planar-3r"})
        assert response.status_code == 200, response.text[:300]
        assert len(wait_for(lambda: len(pool_workers(client.app)) == 2 and pool_workers(client.app), 30, what="2 workers")) == 2


def _with_links(spec: dict) -> dict:
    """``spec`` with a point mass at the middle of each link and gravity along -z."""
    n = len(spec["joints"])
    links = [{"mass": f"m{i}", "com": [f"-a{i}/2", "0", "0"], "inertia": [["0"] * 3] * 3} for i in range(1, n + 1)]
    masses = {f"m{i}": 1.0 for i in range(1, n + 1)}
    return {**spec, "links": links, "parameters": {**spec["parameters"], **masses, "g": 9.81},
            "gravity": ["0", "0", "-g"]}


def test_dynamics_over_its_limit_is_504(tmp_path):
    # the first part, D(q), of the slow 6R needs its kinematics (far more than 2 s); the planar 2R's takes ~20 ms
    # on a quiet machine, so a loaded one cannot push it over the limit (the later parts are budgeted, not a 504)
    with open_client(tmp_path / "cache", derive_timeout=2.0, workers=1) as client:
        response = client.post("/api/dynamics", json={"robot": _with_links(slow_spec(6))})
        assert "2 s" in assert_problem(response, 504)["detail"]
        assert client.post("/api/dynamics", json={"robot": "planar-2r"}).status_code == 200
        assert client.app.state.workers.computed == 1


# ---------------------------------------------------------------------------
# killed workers
# ---------------------------------------------------------------------------


def _busy_worker(app, before: dict[int, int]) -> int | None:
    now = {pid: cpu_ticks(pid) for pid in pool_workers(app)}
    busy = [pid for pid, ticks in now.items() if pid in before and ticks - before[pid] >= 3]
    return busy[0] if busy else None


def test_a_worker_killed_mid_task_is_replaced_and_the_task_retried(tmp_path):
    with open_client(tmp_path / "cache", derive_timeout=120.0, workers=1) as client:
        assert client.post("/api/kinematics", json={"robot": "planar-2r"}).status_code == 200
        (worker,) = wait_for(lambda: pool_workers(client.app), 30, what="the worker")
        before = {worker: cpu_ticks(worker)}
        task = in_thread(client.post, "/api/kinematics", json={"robot": "puma560"})  # about 2 s of work
        busy = wait_for(lambda: _busy_worker(client.app, before), 30, interval=0.02, what="the worker to start the task")
        assert busy == worker and not task.done()
        os.kill(worker, signal.SIGKILL)
        response = task.result(timeout=180)
        assert response.status_code == 200, response.text[:500]  # the service retried on the new worker
        workers = wait_for(lambda: pool_workers(client.app), 30, what="a new worker")
        assert worker not in workers and len(workers) == 1
        model = NumericRobot.from_robot(load_robot("puma560"))
        T = matrix_function(response.json()["T"], list(model.joint_names), model.parameters)
        q = [0.1, -0.4, 0.3, 0.9, -0.5, 0.2]
        assert close(T(*q), model.end_pose(q))
        assert client.app.state.workers.computed == 2  # planar-2r and puma560: the killed attempt is not counted
        response = client.post("/api/dynamics", json={"robot": "planar-2r"})
        assert response.status_code == 200


def test_a_worker_killed_in_a_long_task_answers_a_documented_problem_then_recovers(tmp_path):
    with open_client(tmp_path / "cache", derive_timeout=4.0, workers=1) as client:
        assert client.post("/api/kinematics", json={"robot": "planar-2r"}).status_code == 200
        (worker,) = wait_for(lambda: pool_workers(client.app), 30, what="the worker")
        before = {worker: cpu_ticks(worker)}
        started = time.monotonic()
        task = in_thread(client.post, "/api/kinematics", json={"robot": slow_spec(6)})
        wait_for(lambda: _busy_worker(client.app, before), 30, interval=0.02, what="the worker to start the task")
        os.kill(worker, signal.SIGKILL)
        response = task.result(timeout=120)
        # the retry runs into the 4 s limit (504), or the pool reports the lost worker (503 with Retry-After)
        body = assert_problem(response, response.status_code)
        assert response.status_code in (503, 504), body
        if response.status_code == 503:
            assert response.headers.get("retry-after")
        assert time.monotonic() - started < 60
        response = client.post("/api/kinematics", json={"robot": "planar-3r"})
        assert response.status_code == 200, response.text[:300]
        assert worker not in pool_workers(client.app)


def test_idle_workers_killed_are_replaced(tmp_path):
    with open_client(tmp_path / "cache", derive_timeout=60.0, workers=2) as client:
        assert client.post("/api/kinematics", json={"robot": "planar-2r"}).status_code == 200
        workers = wait_for(lambda: len(pool_workers(client.app)) == 2 and pool_workers(client.app), 30, what="2 workers")
        for pid in workers:
            os.kill(pid, signal.SIGKILL)
        response = client.post("/api/kinematics", json={"robot": "scara"})
        assert response.status_code == 200, response.text[:300]
        replaced = wait_for(lambda: len(pool_workers(client.app)) == 2 and pool_workers(client.app), 30, what="2 new workers")
        assert not (replaced & workers)


# ---------------------------------------------------------------------------
# back-pressure and single-flight
# ---------------------------------------------------------------------------


def test_too_many_waiting_derivations_is_503_with_retry_after(tmp_path):
    with open_client(tmp_path / "cache", derive_timeout=3.0, workers=1, queue_size=1) as client:
        service = client.app.state.workers
        slow = in_thread(client.post, "/api/kinematics", json={"robot": slow_spec(6)})
        wait_for(lambda: len(service._inflight) == 1, 30, what="the slow derivation to be in flight")
        response = client.post("/api/kinematics", json={"robot": "planar-2r"})
        body = assert_problem(response, 503)
        assert response.headers.get("retry-after", "").isdigit(), response.headers
        assert "try again" in body["detail"]
        # the same derivation again joins the one in flight instead of being refused; evaluate never queues
        joined = in_thread(client.post, "/api/kinematics", json={"robot": slow_spec(6)})
        assert client.post("/api/evaluate", json={"robot": "planar-2r", "q": [0, 1]}).status_code == 200
        assert slow.result(timeout=60).status_code == 504
        assert joined.result(timeout=60).status_code == 504
        assert client.post("/api/kinematics", json={"robot": "planar-2r"}).status_code == 200


def test_identical_concurrent_cold_derivations_compute_once(tmp_path):
    with open_client(tmp_path / "cache", derive_timeout=120.0, workers=2) as client:
        service = client.app.state.workers
        assert service.computed == 0
        barrier = threading.Barrier(12)

        def post(kind: str):
            barrier.wait(timeout=30)
            return client.post(f"/api/{kind}", json={"robot": "planar-3r"})

        with concurrent.futures.ThreadPoolExecutor(max_workers=12) as pool:
            futures = [pool.submit(post, "dynamics" if i % 2 else "kinematics") for i in range(12)]
            responses = [f.result(timeout=180) for f in futures]
        assert all(r.status_code == 200 for r in responses), [r.status_code for r in responses]
        assert service.computed == 2  # one kinematics and one dynamics derivation
        kinematics = {r.text for i, r in enumerate(responses) if i % 2 == 0}
        dynamics = {r.text for i, r in enumerate(responses) if i % 2 == 1}
        assert len(kinematics) == 1 and len(dynamics) == 1
        # and from now on from the cache
        assert client.post("/api/dynamics", json={"robot": "planar-3r"}).text in dynamics
        assert service.computed == 2


# ---------------------------------------------------------------------------
# the cache
# ---------------------------------------------------------------------------


def test_the_cache_persists_across_restarts(tmp_path):
    cache = tmp_path / "cache"
    with open_client(cache, workers=1) as client:
        first = client.post("/api/kinematics", json={"robot": "planar-2r"})
        assert first.status_code == 200 and client.app.state.workers.computed == 1
    assert (cache / CACHE_FILE).is_file()
    with sqlite3.connect(cache / CACHE_FILE) as db:
        values = [row[0] for row in db.execute("SELECT value FROM derivation")]
    assert len(values) == 1 and json.loads(values[0]) == first.json()  # JSON, never pickle
    with open_client(cache, workers=1) as client:
        second = client.post("/api/kinematics", json={"robot": "planar-2r"})
        assert second.json() == first.json()
        assert client.app.state.workers.computed == 0


@pytest.mark.parametrize("garbage", [b"this is not a database" * 100, b"SQLite format 3\x00" + b"\xff" * 4096, b""], ids=["text", "bad-header", "empty"])
def test_a_corrupt_cache_file_degrades_to_recomputing(tmp_path, garbage):
    cache = tmp_path / "cache"
    cache.mkdir()
    (cache / CACHE_FILE).write_bytes(garbage)
    with open_client(cache, workers=1) as client:
        for _ in range(2):
            response = client.post("/api/kinematics", json={"robot": "planar-2r"})
            assert response.status_code == 200, response.text[:300]
            planar_2r_T_is_right(response.json())
        assert client.post("/api/dynamics", json={"robot": "planar-2r"}).status_code == 200
        assert client.app.state.workers.computed == 2  # the second kinematics request came from memory


@pytest.mark.parametrize("stored", ['{"joint_variables": ["q1", "q2"], "A": [', "not json at all", "null", "[]", '"a string"', "\x00\x01"], ids=["truncated", "text", "null", "list", "string", "binary"])
def test_a_corrupt_stored_value_is_recomputed(tmp_path, stored):
    cache = tmp_path / "cache"
    with open_client(cache, workers=1) as client:
        good = client.post("/api/kinematics", json={"robot": "planar-2r"}).json()
    with sqlite3.connect(cache / CACHE_FILE) as db:
        assert db.execute("UPDATE derivation SET value = ?", (stored,)).rowcount == 1
    with open_client(cache, workers=1) as client:
        response = client.post("/api/kinematics", json={"robot": "planar-2r"})
        assert response.status_code == 200, response.text[:300]
        assert response.json() == good
        assert client.app.state.workers.computed == 1
    with sqlite3.connect(cache / CACHE_FILE) as db:
        (value,) = db.execute("SELECT value FROM derivation").fetchone()
    assert json.loads(value) == good  # the recomputed value replaced the corrupt one


def test_a_cache_file_corrupted_while_running_degrades_to_recomputing(tmp_path):
    cache = tmp_path / "cache"
    with open_client(cache, workers=1) as client:
        assert client.post("/api/kinematics", json={"robot": "planar-2r"}).status_code == 200
        with open(cache / CACHE_FILE, "r+b") as handle:
            handle.write(b"\xde\xad\xbe\xef" * 2048)
        for robot in ("planar-3r", "scara"):
            response = client.post("/api/kinematics", json={"robot": robot})
            assert response.status_code == 200, response.text[:300]
        assert client.post("/api/kinematics", json={"robot": "planar-2r"}).status_code == 200


@pytest.mark.parametrize("layout", ["below-a-file", "is-a-file", "db-is-a-directory"])
def test_an_unusable_cache_directory_degrades_to_memory(tmp_path, layout):
    if layout == "below-a-file":
        (tmp_path / "file").write_text("a regular file")
        cache = tmp_path / "file" / "cache"
    elif layout == "is-a-file":
        cache = tmp_path / "file"
        cache.write_text("a regular file")
    else:
        cache = tmp_path / "cache"
        (cache / CACHE_FILE).mkdir(parents=True)
    with open_client(cache, workers=1) as client:
        assert not client.app.state.workers.cache.persistent
        for _ in range(2):
            response = client.post("/api/kinematics", json={"robot": "planar-2r"})
            assert response.status_code == 200, response.text[:300]
            planar_2r_T_is_right(response.json())
        assert client.app.state.workers.computed == 1  # kept in memory
        assert client.post("/api/evaluate", json={"robot": "planar-2r", "q": [0.0, 0.0]}).status_code == 200


def test_no_cache_directory_at_all(tmp_path):
    with open_client(None, workers=1) as client:
        assert client.post("/api/kinematics", json={"robot": "planar-2r"}).status_code == 200
        assert client.post("/api/kinematics", json={"robot": "planar-2r"}).status_code == 200
        assert client.app.state.workers.computed == 1
