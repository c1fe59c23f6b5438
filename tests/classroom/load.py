"""A classroom under load, against a live server: one instructor driving at a fixed rate, many students.

Shared by the bounded load test (tests/api/test_api_rooms.py) and the benchmark
(benchmarks/bench_rooms.py, which also runs :func:`main` in client
subprocesses).  Students are lean websocket clients written on asyncio
protocols (permessage-deflate offered and used, like a browser), all in one
event loop; the instructor is a ``websockets`` client.  Each student records, for every state it receives, its ``seq`` and two latencies on the one
machine's wall clock (epoch ms): the server's ``sent_at`` → received (fan-out)
and the instructor's send time (carried in ``view.t0``) → received (end to end).
Two students misbehave on purpose: a *stalled* one (a raw socket with a tiny
receive buffer that joins and then never reads) and a *leaver* that
disconnects halfway.

    python tests/classroom/load.py --url http://127.0.0.1:8000 --code K7Q-2MX --students 100 --until EPOCH_S --out out.json
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import contextlib
import json
import os
import re
import socket
import struct
import sys
import time
import urllib.request
import zlib
from dataclasses import dataclass, field
from typing import Any

import websockets

FINAL_STEP = "done"
CONNECT_TIMEOUT_S = 30.0


def now_ms() -> float:
    return time.time() * 1000.0


def ws_url(url: str, code: str) -> str:
    return url.replace("http://", "ws://", 1) + f"/ws/room/{code}"


def create_room(url: str) -> dict[str, Any]:
    request = urllib.request.Request(url + "/api/rooms", method="POST", data=b"")
    with urllib.request.urlopen(request, timeout=30) as response:
        return json.loads(response.read())


def room_info(url: str, code: str) -> dict[str, Any]:
    with urllib.request.urlopen(f"{url}/api/rooms/{code}", timeout=30) as response:
        return json.loads(response.read())


@dataclass
class StudentLog:
    name: str
    seqs: list[int] = field(default_factory=list)
    fanout_ms: list[float] = field(default_factory=list)  # sent_at → received
    end_to_end_ms: list[float] = field(default_factory=list)  # instructor's send (view.t0) → received
    first_ms: float | None = None  # receive time of the first driven state
    last_ms: float | None = None
    final: bool = False  # got the final state
    error: str | None = None

    def record(self, message: dict[str, Any], received: float) -> None:
        self.seqs.append(message["seq"])
        t0 = (message.get("view") or {}).get("t0")
        if t0 is None:
            return  # the state from before the run (a late joiner's first message)
        self.fanout_ms.append(received - message["sent_at"])
        self.end_to_end_ms.append(received - t0)
        self.first_ms = self.first_ms if self.first_ms is not None else received
        self.last_ms = received
        self.final = self.final or message.get("step") == FINAL_STEP

    def summary(self) -> dict[str, Any]:
        gaps = sum(1 for a, b in zip(self.seqs, self.seqs[1:]) if b != a + 1)
        return {"name": self.name, "seqs": self.seqs, "gaps": gaps, "fanout_ms": self.fanout_ms,
                "end_to_end_ms": self.end_to_end_ms, "first_ms": self.first_ms, "last_ms": self.last_ms,
                "final": self.final, "error": self.error}


class _StudentProtocol(asyncio.Protocol):
    """A student's websocket, by hand on an asyncio protocol: the upgrade (offering permessage-deflate, as
    browsers do), the join, then frames parsed and inflated as they arrive, pings answered.

    The ``websockets`` library spends ~70 µs of client CPU on each message, more than the server spends on
    each member: on a small machine a hundred of those clients would measure themselves, not the server."""

    def __init__(self, host: str, code: str, name: str, log: StudentLog, leave_after_s: float | None, deflate: bool = True):
        extensions = "Sec-WebSocket-Extensions: permessage-deflate; client_max_window_bits\r\n" if deflate else ""
        self.request = (f"GET /ws/room/{code} HTTP/1.1\r\nHost: {host}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                        f"Sec-WebSocket-Key: {base64.b64encode(os.urandom(16)).decode()}\r\nSec-WebSocket-Version: 13\r\n"
                        f"{extensions}\r\n").encode()
        self.join = masked_frame(json.dumps({"type": "join", "role": "student", "name": name}).encode())
        self.log = log
        self.leave_after_s = leave_after_s
        self.buffer = bytearray()
        self.upgraded = False
        self.inflate = None
        self.joined: asyncio.Future = asyncio.get_running_loop().create_future()
        self.done: asyncio.Future = asyncio.get_running_loop().create_future()
        self.transport: asyncio.Transport | None = None

    def connection_made(self, transport) -> None:
        self.transport = transport
        transport.write(self.request)

    def connection_lost(self, error) -> None:
        self._finish(None if self.log.final or self.leave_after_s is not None else f"connection lost: {error}")

    def data_received(self, data: bytes) -> None:
        received = now_ms()
        self.buffer += data
        if not self.upgraded:
            end = self.buffer.find(b"\r\n\r\n")
            if end < 0:
                return
            head = bytes(self.buffer[:end]).decode("latin-1")
            del self.buffer[:end + 4]
            if " 101 " not in head.split("\r\n", 1)[0]:
                return self._finish(f"no websocket upgrade: {head[:200]}")
            if "permessage-deflate" in head.lower():
                self.inflate = zlib.decompressobj(-15)
            self.upgraded = True
            self.transport.write(self.join)
            self._set(self.joined)
        while (frame := self._frame()) is not None:
            self._message(*frame, received)

    def _frame(self):
        buffer = self.buffer
        if len(buffer) < 2:
            return None
        length, offset = buffer[1] & 0x7F, 2
        if length == 126:
            if len(buffer) < 4:
                return None
            length, offset = struct.unpack_from("!H", buffer, 2)[0], 4
        elif length == 127:
            if len(buffer) < 10:
                return None
            length, offset = struct.unpack_from("!Q", buffer, 2)[0], 10
        if len(buffer) < offset + length:
            return None
        first, payload = buffer[0], bytes(buffer[offset:offset + length])
        del buffer[:offset + length]
        return first & 0x0F, bool(first & 0x40), payload

    def _message(self, opcode: int, compressed: bool, payload: bytes, received: float) -> None:
        if opcode == 0x9:  # ping
            self.transport.write(masked_frame(payload, opcode=0xA))
            return
        if opcode == 0x8:  # close
            return self._finish(None if self.log.final else f"closed by the server: {payload[:2].hex()}")
        if opcode != 0x1:
            return
        if compressed:
            payload = self.inflate.decompress(payload + b"\x00\x00\xff\xff")
        text = payload.decode()
        message = parse_state(text)
        if message["type"] == "state":
            first = self.log.first_ms
            self.log.record(message, received)
            if self.log.final:
                self._close()
            elif first is None and self.log.first_ms is not None and self.leave_after_s is not None:
                asyncio.get_running_loop().call_later(self.leave_after_s, self._close)
        elif message["type"] in ("ended", "problem"):
            self._finish(text)

    def _close(self) -> None:
        if self.transport is not None and not self.transport.is_closing():
            self.transport.write(masked_frame(struct.pack("!H", 1000), opcode=0x8))
            self.transport.close()
        self._finish(None)

    def _finish(self, error: str | None) -> None:
        if not self.done.done():
            self.log.error = error
            self.done.set_result(None)
        self._set(self.joined)

    @staticmethod
    def _set(future: asyncio.Future) -> None:
        if not future.done():
            future.set_result(None)


async def student(url: str, code: str, name: str, ready: asyncio.Event | None, until_s: float, leave_after_s: float | None = None,
                  deflate: bool = True) -> StudentLog:
    """A student following the room until the final state (or ``until_s``, epoch s); ``leave_after_s`` after its
    first state it leaves."""
    log = StudentLog(name)
    host, port = url.removeprefix("http://").split(":")
    loop = asyncio.get_running_loop()
    try:
        transport, protocol = await asyncio.wait_for(
            loop.create_connection(lambda: _StudentProtocol(f"{host}:{port}", code, name, log, leave_after_s, deflate), host, int(port)),
            CONNECT_TIMEOUT_S)
        await asyncio.wait_for(protocol.joined, CONNECT_TIMEOUT_S)
        if ready is not None:
            ready.set()
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(protocol.done, max(0.0, until_s - time.time()))
        transport.close()
    except Exception as error:  # noqa: BLE001 - reported in the summary
        log.error = f"{type(error).__name__}: {error}"
    if ready is not None:
        ready.set()
    return log


STATE = re.compile(r'^\{"type":"state","seq":(\d+),"sent_at":([0-9.]+),')
T0 = re.compile(r'"view":\{[^{}]*"t0":([0-9.]+)')


def parse_state(text: str) -> dict[str, Any]:
    """The fields of a state message the students record, without decoding the whole message (a light client
    leaves the machine's CPU to the server); any other message is decoded."""
    match = STATE.match(text)
    if match is None:
        return json.loads(text)
    t0 = T0.search(text)
    return {"type": "state", "seq": int(match[1]), "sent_at": float(match[2]),
            "view": {"t0": float(t0[1])} if t0 else None, "step": FINAL_STEP if f'"step":"{FINAL_STEP}"' in text else None}


class StalledStudent:
    """Joins over a raw socket with a tiny receive buffer and never reads again (a frozen laptop)."""

    def __init__(self, url: str, code: str):
        host, port = url.removeprefix("http://").split(":")
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 2048)
        self.sock.settimeout(CONNECT_TIMEOUT_S)
        self.sock.connect((host, int(port)))
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET /ws/room/{code} HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                           f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
        response = b""
        while b"\r\n\r\n" not in response:
            response += self.sock.recv(1)  # byte by byte: nothing after the headers is read
        if b" 101 " not in response.split(b"\r\n", 1)[0]:
            raise RuntimeError(f"no websocket upgrade: {response[:200]!r}")
        self.sock.sendall(masked_frame(json.dumps({"type": "join", "role": "student", "name": "stalled"}).encode()))

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self.sock.close()


def masked_frame(payload: bytes, opcode: int = 0x1) -> bytes:
    """One client frame (clients mask what they send)."""
    mask = os.urandom(4)
    length = len(payload)
    header = bytes([0x80 | opcode]) + (bytes([0x80 | length]) if length < 126 else bytes([0x80 | 126]) + struct.pack("!H", length))
    return header + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload))


async def instructor_connect(url: str, room: dict[str, Any]):
    ws = await websockets.connect(ws_url(url, room["code"]), proxy=None, open_timeout=CONNECT_TIMEOUT_S, max_size=2**20)
    await ws.send(json.dumps({"type": "join", "role": "instructor", "token": room["token"]}))
    return ws


async def wait_for_students(ws, count: int, timeout_s: float) -> int:
    """Read the instructor's messages until the members list shows ``count`` students; the count seen."""
    deadline = time.time() + timeout_s
    students = 0
    while students < count and time.time() < deadline:
        with contextlib.suppress(TimeoutError):
            message = json.loads(await asyncio.wait_for(ws.recv(), max(0.01, deadline - time.time())))
            if message["type"] == "members":
                students = message["students"]
    return students


async def drive(ws, seconds: float, rate_hz: float, robot: str = "planar-2r", pad: int = 0) -> dict[str, Any]:
    """Send states at ``rate_hz`` for ``seconds`` (then the final one) while draining the instructor's own copies.

    ``pad`` bytes of view settings (notes of 100 characters) make each state larger, so that a stalled
    member's socket buffers fill within a short run and the server's outbox bound is reached."""
    notes = {f"note{i}": f"{i:x}" * 100 for i in range(min(15, pad // 100))}
    own: list[float] = []  # the instructor's own round trip: send → its copy of the broadcast back

    async def drain() -> None:
        with contextlib.suppress(Exception):
            async for text in ws:
                message = json.loads(text)
                if message.get("type") == "state" and (message.get("view") or {}).get("t0") is not None:
                    own.append(now_ms() - message["view"]["t0"])

    reader = asyncio.create_task(drain())
    await ws.send(json.dumps({"type": "state", "robot": robot, "q": [0.3, 0.6], "step": 0}))
    period = 1.0 / rate_hz
    count = max(1, round(seconds * rate_hz))
    start = time.perf_counter()
    late = 0
    for k in range(count + 1):
        target = start + k * period
        delay = target - time.perf_counter()
        if delay > 0:
            await asyncio.sleep(delay)
        else:
            late += 1
        angle = 0.3 + 0.5 * k / count
        message = {"type": "state", "q": [angle, 0.6 - angle / 2], "step": FINAL_STEP if k == count else k,
                   "camera": {"position": [1.5, -1.8 + k * 1e-3, 1.1], "look_at": [0, 0, 0.2], "up": [0, 0, 1]},
                   "view": {**notes, "t0": now_ms()}}
        await ws.send(json.dumps(message))
    elapsed = time.perf_counter() - start
    await asyncio.sleep(0.5)
    reader.cancel()
    with contextlib.suppress(asyncio.CancelledError):
        await reader
    return {"sent": count + 1, "seconds": elapsed, "rate_hz": count / elapsed if elapsed else 0.0, "late_sends": late, "own_ms": own}


async def students_until(url: str, code: str, names: list[str], until_s: float, leaver: str | None = None,
                         leave_after_s: float = 1.0, deflate: bool = True) -> list[StudentLog]:
    """All ``names`` as students (joined one after another), following until the final state or ``until_s``."""
    tasks = []
    for name in names:
        ready = asyncio.Event()
        tasks.append(asyncio.create_task(student(url, code, name, ready, until_s, leave_after_s if name == leaver else None, deflate)))
        await asyncio.wait({asyncio.create_task(ready.wait()), tasks[-1]}, return_when=asyncio.FIRST_COMPLETED)
    return list(await asyncio.gather(*tasks))


def main(argv: list[str] | None = None) -> int:
    """A client process of the benchmark: students that follow a room, results as JSON in --out."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--url", required=True)
    parser.add_argument("--code", required=True)
    parser.add_argument("--students", type=int, required=True)
    parser.add_argument("--prefix", default="s")
    parser.add_argument("--until", type=float, required=True, help="epoch seconds")
    parser.add_argument("--leaver", default=None, help="the name of one more student, who leaves early")
    parser.add_argument("--leave-after", type=float, default=1.0)
    parser.add_argument("--no-deflate", action="store_true", help="do not offer permessage-deflate")
    parser.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    names = [f"{args.prefix}{i}" for i in range(args.students)] + ([args.leaver] if args.leaver else [])
    logs = asyncio.run(students_until(args.url, args.code, names, args.until, args.leaver, args.leave_after, not args.no_deflate))
    with open(args.out, "w") as out:
        json.dump([log.summary() for log in logs], out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
