"""The switch from the direct algorithms to the compiled kernel, mid-session, is invisible to a page.

The first evaluate of a robot answers directly and asks for its kernel; the kernel is built in a worker from the
(derived, cached) symbolic results and installed; later answers (REST and the page's session socket) come from it
with the same keys, shapes and numbers (to 1e-10: round-off, never bit for bit).
"""

from __future__ import annotations

import time

from app.model import load_robot
from app.numeric import kernels

from .support import assert_same_answer, open_client
from .test_api_session import hello, set_robot, state

BUILD_WAIT = 300.0  # derivations and the build, in workers, on the loaded 2-core machine


def wait_for_kernel(client, key: str, body: dict) -> None:
    """Evaluate (which asks for the kernel again once the derivations are cached) until the kernel is installed."""
    deadline = time.monotonic() + BUILD_WAIT
    while kernels.kernel_for(key) is None:
        outcome = client.app.state.kernels.built.get(key)
        assert outcome in (None, "compiled", "waiting for the derivations"), outcome
        assert time.monotonic() < deadline, "no kernel within the wait"
        assert client.post("/api/evaluate", json=body).status_code == 200
        time.sleep(0.5)


def test_the_switch_to_the_compiled_kernel_is_invisible(tmp_path):
    robot = load_robot("planar-2r")
    key = kernels.robot_key(robot)
    kernels.forget(key)
    body = {"robot": "planar-2r", "q": [0.3, 1.2], "qd": [0.5, -0.2], "qdd": [1.0, 0.3], "christoffel": True}
    states = [([0.3, 1.2], {"qd": [0.5, -0.2], "qdd": [1.0, 0.3]}), ([0.0, 0.0], {}), ([1.0, -2.5], {"qd": [2.0, 1.0]})]
    with open_client(tmp_path / "cache") as client:
        with client.websocket_connect("/ws/session") as ws:
            hello(ws)
            assert set_robot(ws, "planar-2r")["type"] == "robot"
            before = [state(ws, q, seq=i + 1, **extra) for i, (q, extra) in enumerate(states)]
            first = client.post("/api/evaluate", json=body)
            assert first.status_code == 200 and first.headers["x-dhlab-evaluate-path"] == "direct"
            # the kernel is built from the cached derivations, never derived just for it
            assert client.app.state.kernels.built.get(key) in (None, "waiting for the derivations")
            for kind in ("kinematics", "dynamics"):
                assert client.post(f"/api/{kind}", json={"robot": "planar-2r"}).status_code == 200
            computed = client.app.state.workers.computed
            wait_for_kernel(client, key, body)
            assert client.app.state.workers.computed == computed  # the build is not a client's computation
            assert client.app.state.kernels.built[key] == "compiled"
            after = [state(ws, q, seq=10 + i, **extra) for i, (q, extra) in enumerate(states)]
        second = client.post("/api/evaluate", json=body)
        assert second.status_code == 200 and second.headers["content-type"] == "application/json"
        assert second.headers["x-dhlab-evaluate-path"] == "compiled"
        assert_same_answer(second.json(), first.json())
        for old, new in zip(before, after):
            assert old["type"] == new["type"] == "numbers"
            assert set(old) == set(new)  # (the banner may have become named meanwhile: the derivation is known now)
            assert_same_answer(new["numbers"], old["numbers"])
    kernels.forget(key)


def test_a_robot_that_cannot_be_compiled_keeps_the_direct_path(tmp_path):
    robot = load_robot("five-bar-parallelogram")
    key = kernels.robot_key(robot)
    kernels.forget(key)
    with open_client(tmp_path / "cache") as client:
        body = {"robot": "five-bar-parallelogram", "q": [0.4, 0.9]}
        for kind in ("kinematics", "dynamics"):
            assert client.post(f"/api/{kind}", json={"robot": "five-bar-parallelogram"}).status_code == 200
        first = client.post("/api/evaluate", json=body)
        assert first.status_code == 200
        deadline = time.monotonic() + BUILD_WAIT
        while key not in client.app.state.kernels.built:
            assert time.monotonic() < deadline
            time.sleep(0.2)
        assert "direct" in client.app.state.kernels.built[key]
        assert kernels.kernel_for(key) is None
        assert client.post("/api/evaluate", json=body).json() == first.json()  # still the direct path: bit for bit
