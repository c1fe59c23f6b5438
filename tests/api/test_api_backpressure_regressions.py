"""Regression test: answer checks share the worker pool and its back-pressure limit (503 with Retry-After)."""

from __future__ import annotations

import concurrent.futures
import threading

from .support import assert_problem, open_client


def test_checks_beyond_the_queue_limit_are_503(tmp_path):
    """Repro: settings workers=1, queue_size=1; 4 concurrent POST /api/check {"robot": "planar-3r", "target": "tau[1]",
    "answer": "<i>"} (about 3 s each): all four answer 200, one after the other (the last after about 12 s), none 503.
    The same four as /api/dynamics requests of distinct robots get 503 beyond the first."""
    with open_client(tmp_path / "cache", workers=1, queue_size=1, derive_timeout=60.0) as client:
        assert client.post("/api/kinematics", json={"robot": "planar-2r"}).status_code == 200  # the worker is up
        barrier = threading.Barrier(4)

        def check(i: int):
            barrier.wait(timeout=30)
            return client.post("/api/check", json={"robot": "planar-3r", "target": "tau[1]", "answer": str(i)})

        with concurrent.futures.ThreadPoolExecutor(max_workers=4) as pool:
            responses = [f.result(timeout=300) for f in [pool.submit(check, i) for i in range(4)]]
        statuses = sorted(r.status_code for r in responses)
        assert statuses.count(503) >= 2, statuses
        for response in responses:
            if response.status_code == 503:
                assert_problem(response, 503)
                assert response.headers.get("retry-after")
