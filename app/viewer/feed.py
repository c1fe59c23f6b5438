"""A room's shared 3D scene sent to every follower as the same bytes: one viser frame encoded once per window.

Each follower of a room used to be a viser client of the stage's server: viser
encoded every window of the shared scene once per client (msgpack + zstd), sent
it over loopback to the app's relay, which read it and wrote it to the browser,
and relayed each camera report back.  A :class:`SceneFeed` reads the stage's
broadcast buffer itself, as one more window generator in viser's own thread
(the very loop a client's message producer runs), encodes each window once in
viser's wire format, and the relay (:mod:`app.api.routes.viewer`) writes those
bytes to every following tab.

A tab that starts following first gets the scene so far: every message the
feed has sent, taken from the broadcast buffer in viser's thread between two
windows (so it is exactly the state the next frame builds on), encoded as one
frame and ended with viser's replay marker, just as viser replays its buffer to
a client that connects.  A tab that falls :data:`BACKLOG_FRAMES` frames behind
(a page that does not read) is given a fresh copy of the scene instead of the
frames it missed; it never holds up the others.

viser 1.1 has no public API for this; the private parts used are the broadcast
buffer (``window_generator``, ``generator_cursors``, ``message_from_id``,
``buffer_lock``), its garbage collector, the message classes and the wire
format (``_append_aligned_buffers``), all guarded by tests/viewer/test_feed.py.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections import deque
from collections.abc import Sequence
from typing import Any

import msgspec
import viser
import zstandard
from viser._messages import Message, ReplayDoneMessage
from viser.infra._infra import _append_aligned_buffers

log = logging.getLogger("dhlab.viewer")

FEED_ID = -1  # the feed's cursor in the broadcast buffer (viser numbers its clients from 0)
BACKLOG_FRAMES = 120  # about 2 s of frames at viser's 60 Hz windows: a tab further behind gets the scene afresh


def encode_frame(messages: Sequence[Message], zstd: zstandard.ZstdCompressor) -> bytes:
    """``messages`` as one viser frame: what viser's ``_message_producer`` sends a client for one window
    (8-byte raw length, 8-byte compressed length, zstd-compressed msgpack, 8-byte-aligned binary buffers)."""
    binary_buffers: list[memoryview] = []
    serialized = tuple(message.as_serializable_dict(binary_buffers) for message in messages)
    inner = msgspec.msgpack.encode({"messages": serialized, "timestampSec": time.perf_counter(),
                                    "binaryBufferLengths": tuple(b.nbytes for b in binary_buffers)})
    compressed = zstd.compress(inner)
    parts: list[bytes | memoryview] = [len(inner).to_bytes(8, "little"), len(compressed).to_bytes(8, "little"), compressed]
    _append_aligned_buffers(parts, binary_buffers, 16 + len(compressed))
    return b"".join(parts)


class Follower:
    """One following tab's pending frames (bounded: see :class:`SceneFeed`) and the camera its browser reports."""

    def __init__(self, key: Any):
        self.key = key
        self.frames: deque[bytes] = deque()
        self.ready = asyncio.Event()
        self.after = None  # frames numbered up to this are in its copy of the scene; None: the copy is on its way
        self.camera: dict[str, Any] | None = None  # the browser's last ViewerCameraMessage
        self.closed = False
        self.wire: Any = None  # its socket's raw output (app.api.wire.Wire) when frames may be written straight to it
        self.sending = False  # its sender holds a frame it has not written yet

    def put(self, frame: bytes) -> None:
        self.frames.append(frame)
        self.ready.set()

    async def next(self) -> bytes | None:
        """The next frame to send, or None once the feed let this tab go.  ``sending`` is true from here until the
        sender asks for the frame after (it has written this one): until then the feed queues behind it."""
        self.sending = False
        while not self.frames:
            if self.closed:
                return None
            self.ready.clear()
            await self.ready.wait()
        self.sending = True
        return self.frames.popleft()


class SceneFeed:
    """The stage's shared scene as frames for every follower (see the module docstring)."""

    def __init__(self, server: viser.ViserServer, loop: asyncio.AbstractEventLoop):
        self._server = server
        self._websock = server._websock_server
        self._buffer = self._websock._broadcast_buffer
        self._viser_loop: asyncio.AbstractEventLoop = self._websock._background_event_loop
        self._loop = loop
        self._zstd = zstandard.ZstdCompressor(level=1)  # viser's level
        self._sent = 0  # frames encoded so far (used in viser's thread)
        self.followers: dict[Any, Follower] = {}  # used on the app's loop only
        self._task = asyncio.run_coroutine_threadsafe(self._run(), self._viser_loop)

    # -- viser's thread ---------------------------------------------------------------------------------
    async def _run(self) -> None:
        windows = self._buffer.window_generator(FEED_ID)
        try:
            async for window in windows:
                frame = encode_frame(window, self._zstd)
                self._sent += 1
                self._loop.call_soon_threadsafe(self._deliver, self._sent, frame)
        except asyncio.CancelledError:
            pass
        except RuntimeError:  # the app's loop has closed: nothing left to feed
            pass
        finally:
            await windows.aclose()

    def _copy(self, follower: Follower) -> None:
        """The scene so far as one frame (between two windows, so frame ``_sent`` + 1 builds on it)."""
        self._server._run_garbage_collector()  # as when a client connects: no removals of nodes it never had
        cursor = self._buffer.generator_cursors.get(FEED_ID, -1)
        with self._buffer.buffer_lock:
            messages = [m for i, m in self._buffer.message_from_id.items() if i <= cursor]
        frame = encode_frame([*messages, ReplayDoneMessage()], self._zstd)
        self._loop.call_soon_threadsafe(self._copied, follower, self._sent, frame)

    # -- the app's loop -----------------------------------------------------------------------------------
    def add(self, key: Any) -> Follower:
        """A new following tab: its first frame is the scene so far."""
        self.remove(key)
        follower = self.followers[key] = Follower(key)
        self._viser_loop.call_soon_threadsafe(self._copy, follower)
        return follower

    def remove(self, key: Any) -> None:
        follower = self.followers.pop(key, None)
        if follower is not None:
            follower.closed = True
            follower.ready.set()

    def close(self) -> None:
        for key in list(self.followers):
            self.remove(key)
        self._task.cancel()

    def _deliver(self, number: int, frame: bytes) -> None:
        """Frame ``number`` to every follower: written straight to the sockets that take it as it comes (the
        websocket frame encoded once for all), queued for the others' senders."""
        framed = None
        for follower in self.followers.values():
            if follower.after is None or number <= follower.after:
                continue  # its copy of the scene is on its way (or already has this frame)
            wire = follower.wire
            if wire is not None and not follower.frames and not follower.sending and wire.writable():
                if framed is None:
                    framed = wire.binary_frame(frame)
                wire.write(framed)
                continue
            if len(follower.frames) >= BACKLOG_FRAMES:
                log.info("viewer %s: %d frames behind, sent the scene afresh", follower.key, len(follower.frames))
                follower.frames.clear()
                follower.after = None
                self._viser_loop.call_soon_threadsafe(self._copy, follower)
                continue
            follower.put(frame)

    def _copied(self, follower: Follower, after: int, frame: bytes) -> None:
        if self.followers.get(follower.key) is not follower:
            return
        follower.after = after
        follower.frames.clear()
        follower.put(frame)


def camera_report(data: bytes) -> dict[str, Any] | None:
    """The camera in a browser's ViewerCameraMessage (what a viser client reports), None for other messages."""
    with contextlib.suppress(Exception):
        message = msgspec.msgpack.decode(data)
        if isinstance(message, dict) and message.get("type") == "ViewerCameraMessage":
            return {"position": [float(v) for v in message["position"]], "wxyz": [float(v) for v in message["wxyz"]],
                    "fov": float(message["fov"]), "image_width": int(message["image_width"]),
                    "image_height": int(message["image_height"])}
    return None
