"""Several ``dhlab serve`` replicas sharing rooms through the real Redis; one is killed mid-lecture.

Three replicas run as subprocesses with DHLAB_REDIS_URL (127.0.0.1:6379) and a key prefix of this run's own
(removed afterwards).  The instructor drives from replica A; students follow on B and C; C is killed (SIGKILL)
halfway and its students reconnect to B, as a reverse proxy would send them; then A, where the room was created
and the instructor drives, is killed too and the instructor goes on from B with the token.  Delivery only, no
timing."""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
import websockets

from .redis_support import REDIS_URL, free_port

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow
FINAL = "done"


class Replica:
    def __init__(self, prefix: str, cache: Path):
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        env = {**os.environ, "DHLAB_REDIS_URL": REDIS_URL, "DHLAB_REDIS_PREFIX": prefix, "DHLAB_WARM": "0",
               "DHLAB_CACHE_DIR": str(cache), "PYTHONPATH": str(ROOT)}
        self.process = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", "--host", "127.0.0.1", "--port", str(self.port)],
                                        cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)

    def wait_healthy(self, timeout: float = 90.0) -> dict:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            assert self.process.poll() is None, "the replica exited"
            with contextlib.suppress(OSError):
                with urllib.request.urlopen(self.url + "/healthz", timeout=2) as response:
                    health = json.loads(response.read())
                    if health["room_bus"]["connected"]:
                        return health
            time.sleep(0.2)
        raise AssertionError("the replica did not become healthy")

    def kill(self) -> None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.process.pid, signal.SIGKILL)
        self.process.wait(30)


def post(url: str) -> dict:
    with urllib.request.urlopen(urllib.request.Request(url + "/api/rooms", data=b"", method="POST"), timeout=30) as response:
        return json.loads(response.read())


def get(url: str) -> dict:
    with urllib.request.urlopen(url, timeout=30) as response:
        return json.loads(response.read())


def ws(url: str, code: str) -> str:
    return url.replace("http://", "ws://") + f"/ws/room/{code}"


class Student:
    """A room member that records every state's seq; when its replica goes away it joins again on ``fallback``."""

    def __init__(self, name: str, url: str, fallback: str, code: str):
        self.name, self.url, self.fallback, self.code = name, url, fallback, code
        self.runs: list[list[int]] = []  # the seqs received, one list per connection
        self.final_q = None
        self.joined = asyncio.Event()

    async def run(self) -> None:
        url = self.url
        while self.final_q is None:
            seqs: list[int] = []
            self.runs.append(seqs)
            try:
                async with websockets.connect(ws(url, self.code)) as socket:
                    await socket.send(json.dumps({"type": "join", "role": "student", "name": self.name}))
                    async for text in socket:
                        message = json.loads(text)
                        if message["type"] == "welcome":
                            self.joined.set()
                        elif message["type"] == "state":
                            seqs.append(message["seq"])
                            if message.get("step") == FINAL:
                                self.final_q = message["q"]
                                return
            except (OSError, websockets.ConnectionClosed):
                pass
            url = self.fallback
            await asyncio.sleep(0.3)


async def instructor(url: str, code: str, token: str):
    socket = await websockets.connect(ws(url, code))
    await socket.send(json.dumps({"type": "join", "role": "instructor", "token": token}))
    while json.loads(await socket.recv())["type"] != "welcome":
        pass
    return socket


async def drive(socket, ks) -> None:
    for k in ks:
        await socket.send(json.dumps({"type": "state", "q": [0.01 * k, 0.5], "step": k}))
        await asyncio.sleep(1 / 15)


def contiguous(seqs: list[int]) -> bool:
    return seqs == list(range(seqs[0], seqs[0] + len(seqs))) if seqs else True


def test_replicas_share_a_room_and_a_killed_replica_loses_nothing(prefix, tmp_path):
    a, b, c = (Replica(prefix, tmp_path / f"cache{i}") for i in range(3))
    try:
        for replica in (a, b, c):
            replica.wait_healthy()
        asyncio.run(lecture(a, b, c))
    finally:
        for replica in (a, b, c):
            replica.kill()


async def lecture(a: Replica, b: Replica, c: Replica) -> None:
    room = post(a.url)
    code, token = room["code"], room["token"]
    # the token is checked on every replica, against the record in Redis
    async with websockets.connect(ws(c.url, code)) as wrong:
        await wrong.send(json.dumps({"type": "join", "role": "instructor", "token": "x" * 22}))
        with pytest.raises(websockets.ConnectionClosed) as refused:
            while True:
                await wrong.recv()
        assert refused.value.rcvd.code == 4403
    teacher = await instructor(a.url, code, token)
    await teacher.send(json.dumps({"type": "state", "robot": "planar-2r", "q": [0.0, 0.5], "step": 0}))
    students = [Student(f"b{i}", b.url, b.url, code) for i in range(4)] + [Student(f"c{i}", c.url, b.url, code) for i in range(4)]
    runs = [asyncio.create_task(s.run()) for s in students]
    for s in students:
        await asyncio.wait_for(s.joined.wait(), 60)
    drain = asyncio.create_task(_drain(teacher))
    assert get(f"{b.url}/api/rooms/{code}")["students"] == 8
    await drive(teacher, range(1, 20))
    c.kill()  # mid-lecture: its students come back through B
    await drive(teacher, range(20, 40))
    a.kill()  # the replica that created the room and serves the instructor
    drain.cancel()
    teacher = await instructor(b.url, code, token)
    drain = asyncio.create_task(_drain(teacher))
    await drive(teacher, range(40, 60))
    await teacher.send(json.dumps({"type": "state", "q": [0.6, 0.5], "step": FINAL}))
    await asyncio.wait_for(asyncio.gather(*runs), 60)
    info = get(f"{b.url}/api/rooms/{code}")
    drain.cancel()
    await teacher.close()

    for s in students:
        assert s.final_q == pytest.approx([0.6, 0.5]), s.name
        assert all(contiguous(seqs) for seqs in s.runs), (s.name, s.runs)  # no state missing while connected
    on_b = [s for s in students if s.name.startswith("b")]
    for s in on_b:  # B never went away: every state from the first to the last, across both instructor replicas
        assert len([r for r in s.runs if r]) == 1, s.runs
    for s in students[4:]:  # C's students lost their socket once, and joined again on B
        assert len([r for r in s.runs if r]) >= 2, s.runs
    final_seqs = {s.runs[-1][-1] for s in students}
    assert len(final_seqs) == 1 and info["seq"] == final_seqs.pop()


async def _drain(socket) -> None:
    with contextlib.suppress(Exception):
        async for _ in socket:
            pass
