"""Following pages under load, against a live server: each student does what a following page (room.js) does.

Shared by the bounded suite test (tests/api/test_api_classroom_pages.py) and the
benchmark (benchmarks/bench_classroom.py, which runs :func:`main` in client
subprocesses).  A student holds every socket a following page holds and reads
everything it is sent:

* its page session ``/ws/session``: hello, then ``view`` and ``robot`` (the
  room's robot) as main.js sends them, and one ``state`` when the robot is
  accepted; afterwards it only reads (the room's states come evaluated);
* the room socket ``/ws/room/{code}``: ``join`` naming the page session
  (``session``: its sid), then it reads every message; a state carries its
  ``evaluated`` numbers message;
* its 3D view ``/viser-ws/{sid}`` (viser's protocol), opened once the first
  numbers are shown, as viewer.js does, and opened again whenever the session
  says the view disconnected (the server moves it to the room's shared scene).

For every room state it records the arrival of its numbers (the state with
``evaluated``) and of the scene update that draws it: viser frames are
decoded (zstd + msgpack) and the tool gizmo's position is matched with the
evaluated tool position T[0:3, 3].  Lag = max(numbers, scene) - the room's
``sent_at``, on the one machine's wall clock.

    python tests/classroom/pages.py --url http://127.0.0.1:8000 --code K7Q-2MX --students 100 --until EPOCH_S --out out.json
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import sys
import time
from dataclasses import dataclass, field
from typing import Any

import msgspec.msgpack
import orjson
import zstandard
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

ROBOT = "puma560"
FINAL_STEP = "done"
VISER_SUBPROTOCOL = "viser-v1.1.1"
GIZMO = "/arm/tool_gizmo"
VIEW_RELOAD_S = 1.0  # viewer.js reloads the iframe this long after the view disconnected
CONNECT_TIMEOUT_S = 60.0


def now_ms() -> float:
    return time.time() * 1000.0


def ws_base(url: str) -> str:
    return url.replace("http://", "ws://", 1)


def position_key(values: Any) -> tuple[float, float, float]:
    return tuple(round(float(v), 5) for v in values)


def camera_message() -> bytes:
    """What viser's browser client sends when it connects and whenever its camera moved (it is announced to
    the server's on_client_connect only after the first)."""
    return msgspec.msgpack.encode({"type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0], "position": [2.0, -2.0, 1.5],
                                   "fov": 1.0, "near": 0.01, "far": 100.0, "image_height": 480, "image_width": 640,
                                   "look_at": [0.0, 0.0, 0.0], "up_direction": [0.0, 0.0, 1.0]})


def frame_messages(frame: bytes) -> list[dict[str, Any]]:
    """The messages of a viser frame (its wire format: 8-byte raw length, 8-byte compressed length,
    zstd-compressed msgpack ``{"messages": [...]}``, then binary buffers)."""
    raw = int.from_bytes(frame[:8], "little")
    size = int.from_bytes(frame[8:16], "little")
    return msgspec.msgpack.decode(zstandard.ZstdDecompressor().decompress(frame[16:16 + size], max_output_size=raw)).get("messages", [])


def gizmo_positions(messages: list[dict[str, Any]]) -> list[tuple[float, float, float]]:
    """The tool gizmo positions among a frame's messages."""
    found = []
    for message in messages:
        if message.get("type") == "SetPositionMessage" and message.get("name") == GIZMO:
            found.append(position_key(message["position"]))
    return found


@dataclass
class FollowerLog:
    name: str
    sent_at: dict[int, float] = field(default_factory=dict)  # seq → the room's sent_at
    numbers_ms: dict[int, float] = field(default_factory=dict)  # seq → the evaluated state arrived
    scene_ms: dict[int, float] = field(default_factory=dict)  # seq → its scene update arrived
    plain: int = 0  # states that came without their evaluation (the page would evaluate them itself)
    seqs: list[int] = field(default_factory=list)
    final: bool = False
    final_q: list[float] | None = None
    viewer_connects: int = 0
    sid: str | None = None
    error: str | None = None
    _by_position: dict[tuple, int] = field(default_factory=dict)
    _seen_positions: dict[tuple, float] = field(default_factory=dict)

    def on_room(self, text: str) -> None:
        message = orjson.loads(text)  # the browser's JSON.parse is native code; Python's json would be most of this client's CPU
        if message.get("type") != "state":
            return
        seq = message["seq"]
        arrived = now_ms()
        self.seqs.append(seq)
        self.sent_at[seq] = message["sent_at"]
        if message.get("step") == FINAL_STEP:
            self.final, self.final_q = True, message.get("q")
        evaluated = message.get("evaluated")
        if evaluated is None:
            self.plain += 1
            return
        self.numbers_ms[seq] = arrived
        T = evaluated["numbers"]["T"]
        key = position_key([T[0][3], T[1][3], T[2][3]])
        if key in self._seen_positions:
            self.scene_ms.setdefault(seq, self._seen_positions.pop(key))
        else:
            self._by_position[key] = seq

    def on_viser(self, frame: bytes) -> bool:
        """Record a viser frame; whether it moved the camera (the browser then reports its camera)."""
        arrived = now_ms()
        messages = frame_messages(frame)
        for key in gizmo_positions(messages):
            seq = self._by_position.pop(key, None)
            if seq is not None:
                self.scene_ms.setdefault(seq, arrived)
            else:
                self._seen_positions[key] = arrived
                if len(self._seen_positions) > 256:
                    self._seen_positions.pop(next(iter(self._seen_positions)))
        return any(str(message.get("type", "")).startswith("SetCamera") for message in messages)

    def summary(self) -> dict[str, Any]:
        lags = [[self.sent_at[seq], max(t, self.scene_ms[seq]) - self.sent_at[seq]] for seq, t in self.numbers_ms.items() if seq in self.scene_ms]
        numbers_lag = [[self.sent_at[seq], t - self.sent_at[seq]] for seq, t in self.numbers_ms.items()]
        gaps = sum(b - a - 1 for a, b in zip(self.seqs, self.seqs[1:]) if b > a + 1)
        return {"name": self.name, "seqs": self.seqs, "gaps": gaps, "final": self.final, "final_q": self.final_q,
                "numbers": len(self.numbers_ms), "scenes": len(self.scene_ms), "plain": self.plain,
                "lag_ms": lags, "numbers_lag_ms": numbers_lag,  # [sent_at, lag] pairs (arrival = sent_at + lag)
                "viewer_connects": self.viewer_connects, "error": self.error}


async def follower(url: str, code: str, name: str, until_s: float, log: FollowerLog, robot: str = ROBOT) -> None:
    """One following page (of a room showing ``robot``) until ``until_s`` (epoch s) or the room ends."""
    base = ws_base(url)
    tasks: list[asyncio.Task] = []
    try:
        async with asyncio.timeout(CONNECT_TIMEOUT_S):
            session = await connect(f"{base}/ws/session", max_size=None)
            hello = json.loads(await session.recv())
            sid = log.sid = hello["sid"]
            await session.send(json.dumps({"type": "view", "frames": True, "ellipsoid": False}))
            await session.send(json.dumps({"type": "robot", "request": 1, "robot": robot}))
            while (reply := json.loads(await session.recv()))["type"] != "robot":
                pass
            await session.send(json.dumps({"type": "state", "seq": 2, "q": reply["robot"]["home"]}))
            room = await connect(f"{base}/ws/room/{code}", max_size=None)
            await room.send(json.dumps({"type": "join", "role": "student", "name": name, "session": sid}))
        view_lost = asyncio.Event()
        view_lost.set()  # the first connect, once the page shows its first numbers (here: at once)

        async def read_session() -> None:
            async for text in session:
                message = orjson.loads(text)
                if message.get("type") == "viewer" and message.get("connected") is False:
                    view_lost.set()

        async def read_room() -> None:
            async for text in room:
                log.on_room(text)

        async def view() -> None:
            while True:
                await view_lost.wait()
                view_lost.clear()
                with contextlib.suppress(OSError, ConnectionClosed, TimeoutError):
                    async with connect(f"{base}/viser-ws/{sid}", subprotocols=[VISER_SUBPROTOCOL], max_size=None,
                                       open_timeout=CONNECT_TIMEOUT_S) as viser:
                        await viser.send(camera_message())
                        log.viewer_connects += 1
                        async for frame in viser:
                            if isinstance(frame, bytes) and log.on_viser(frame):
                                await viser.send(camera_message())
                await asyncio.sleep(VIEW_RELOAD_S)

        tasks = [asyncio.create_task(read_session()), asyncio.create_task(read_room()), asyncio.create_task(view())]
        await asyncio.wait([tasks[1], asyncio.create_task(asyncio.sleep(max(0.0, until_s - time.time())))],
                           return_when=asyncio.FIRST_COMPLETED)
    except (OSError, ConnectionClosed, TimeoutError, KeyError, ValueError) as error:
        log.error = f"{type(error).__name__}: {error}"
    finally:
        for task in tasks:
            task.cancel()
        with contextlib.suppress(Exception):
            await room.close()
        with contextlib.suppress(Exception):
            await session.close()


async def stalled_page(url: str, code: str, until_s: float, robot: str = ROBOT) -> None:
    """A following page that never reads: it joins, holds its sockets, and reads nothing more."""
    base = ws_base(url)
    session = await connect(f"{base}/ws/session", max_size=None, max_queue=1)
    sid = json.loads(await session.recv())["sid"]
    await session.send(json.dumps({"type": "robot", "request": 1, "robot": robot}))
    room = await connect(f"{base}/ws/room/{code}", max_size=None, max_queue=1)
    await room.send(json.dumps({"type": "join", "role": "student", "name": "stalled", "session": sid}))
    viser = await connect(f"{base}/viser-ws/{sid}", subprotocols=[VISER_SUBPROTOCOL], max_size=None, max_queue=1)
    await viser.send(camera_message())
    for ws in (session, room, viser):  # stop reading: the socket buffers fill and stay full
        ws.transport.pause_reading()
    await asyncio.sleep(max(0.0, until_s - time.time()))
    for ws in (session, room, viser):
        ws.transport.abort()


FLOOD_HZ = 2000.0  # a runaway page script: 33× a dragged slider's 60 states/s, 17× what the server evaluates


async def flooding_page(url: str, until_s: float, robot: str = "planar-2r", rate_hz: float = FLOOD_HZ) -> dict[str, Any]:
    """A page that floods its own session (no room) with ``rate_hz`` states a second: how many it sent, and how the
    server ended it if it did (it reads a flooding page slowly, so the page's own pongs wait behind its states and
    the server may close it for a keepalive timeout: a fair end for a page that floods).

    A fixed rate, not "as fast as the socket takes them": the socket buffers on loopback hold megabytes, so an
    unpaced flood never blocks and burns a whole core of the one machine the benchmark shares with the server."""
    base = ws_base(url)
    sent, closed = 0, None
    burst = 20
    async with connect(f"{base}/ws/session", max_size=None) as session:
        await session.recv()
        await session.send(json.dumps({"type": "robot", "request": 1, "robot": robot}))
        drain = asyncio.create_task(_drain(session))
        start = time.perf_counter()
        try:
            while time.time() < until_s:
                for _ in range(burst):
                    sent += 1
                    await session.send(f'{{"type":"state","seq":{sent},"q":[{0.001 * (sent % 1000):.3f},0.5]}}')
                delay = start + sent / rate_hz - time.perf_counter()
                if delay > 0:
                    await asyncio.sleep(delay)
        except ConnectionClosed as error:
            closed = str(error)
        finally:
            drain.cancel()
    return {"sent": sent, "closed": closed}


async def _drain(ws) -> None:
    with contextlib.suppress(Exception):
        async for _ in ws:
            pass


async def followers_until(url: str, code: str, names: list[str], until_s: float, robot: str = ROBOT) -> list[FollowerLog]:
    logs = [FollowerLog(name) for name in names]
    await asyncio.gather(*(follower(url, code, log.name, until_s, log, robot) for log in logs))
    return logs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--url", required=True)
    parser.add_argument("--code", required=True)
    parser.add_argument("--students", type=int, required=True)
    parser.add_argument("--prefix", default="s")
    parser.add_argument("--until", type=float, required=True, help="epoch seconds to stop at (if the room has not ended)")
    parser.add_argument("--out", required=True)
    parser.add_argument("--stalled", action="store_true", help="also one page that never reads")
    args = parser.parse_args(argv)

    async def run() -> list[FollowerLog]:
        extra = [asyncio.create_task(stalled_page(args.url, args.code, args.until))] if args.stalled else []
        logs = await followers_until(args.url, args.code, [f"{args.prefix}{i}" for i in range(args.students)], args.until)
        for task in extra:
            task.cancel()
        return logs

    logs = asyncio.run(run())
    with open(args.out, "w") as handle:
        json.dump([log.summary() for log in logs], handle)
    return 0


if __name__ == "__main__":
    sys.exit(main())
