"""app.api.wire against uvicorn itself: frames written straight to a socket arrive as the messages uvicorn's own
sends would deliver, in order with them; where a frame would need an extension, or the peer stops reading, the
wire steps aside.  These also guard the uvicorn internals the wire reads (its websockets protocol object)."""

from __future__ import annotations

import asyncio
import json

from starlette.applications import Starlette
from starlette.routing import WebSocketRoute
from websockets.asyncio.client import connect

from app.api.wire import WireMiddleware, binary_frame, text_frame, wire_of

try:
    from support import LiveServer
except ModuleNotFoundError:  # pragma: no cover - run from the repository root
    from tests.api.support import LiveServer


async def mixed(websocket) -> None:
    """Accept, then say whether a wire was found; send a, write b, send c, write the bytes 0..9, then
    write (or send) d once the client says go."""
    await websocket.accept()
    wire = wire_of(websocket)
    await websocket.send_text(json.dumps({"wire": wire is not None, "writable": wire is not None and wire.writable()}))
    if wire is None:
        return
    await websocket.send_text("a")
    wire.write(text_frame("b"))
    await websocket.send_text("c")
    wire.write(binary_frame(bytes(range(10))))
    wire.write(text_frame("é" * 70_000))  # a 16-bit length… and a 64-bit one below
    wire.write(binary_frame(b"x" * 70_000))
    await websocket.receive_text()
    await websocket.send_text("done")


async def stalled(websocket) -> None:
    """Write 256 KiB frames until the wire says the peer is not taking them; report how many went."""
    await websocket.accept()
    wire = wire_of(websocket)
    await websocket.receive_text()  # the client has stopped reading
    written = 0
    while wire.writable() and written < 1000:
        wire.write(binary_frame(b"y" * 262_144))
        written += 1
        await asyncio.sleep(0)
    app_state = websocket.app.state
    app_state.stalled = {"written": written, "writable": wire.writable()}


def app_for(route) -> Starlette:
    application = Starlette(routes=[WebSocketRoute("/ws", route)])
    application.add_middleware(WireMiddleware)
    return application


def test_written_frames_arrive_in_order_with_uvicorns_own_sends():
    async def client(url: str):
        async with connect(url.replace("http", "ws") + "/ws", compression=None, max_size=None) as ws:
            hello = json.loads(await ws.recv())
            got = [await ws.recv() for _ in range(6)]
            await ws.send("go")
            got.append(await ws.recv())
            return hello, got

    with LiveServer(app_for(mixed), ws_per_message_deflate=False) as server:
        hello, got = asyncio.run(client(server.url))
    assert hello == {"wire": True, "writable": True}
    assert got == ["a", "b", "c", bytes(range(10)), "é" * 70_000, b"x" * 70_000, "done"]


def test_no_wire_when_the_connection_negotiated_compression():
    async def client(url: str):
        async with connect(url.replace("http", "ws") + "/ws", compression="deflate") as ws:
            return json.loads(await ws.recv()), ws.protocol.extensions

    with LiveServer(app_for(mixed)) as server:  # uvicorn's default: per-message deflate offered
        hello, extensions = asyncio.run(client(server.url))
    assert extensions, "the client and uvicorn should have agreed on per-message deflate"
    assert hello == {"wire": False, "writable": False}


def test_a_peer_that_stops_reading_makes_the_wire_unwritable():
    async def client(url: str):
        async with connect(url.replace("http", "ws") + "/ws", compression=None, max_size=None, max_queue=1) as ws:
            ws.transport.pause_reading()
            await ws.send("stopped")
            for _ in range(200):
                if getattr(application.state, "stalled", None) is not None:
                    break
                await asyncio.sleep(0.05)
            ws.transport.abort()  # no closing handshake through a socket nobody reads

    application = app_for(stalled)
    with LiveServer(application, ws_per_message_deflate=False) as server:
        asyncio.run(client(server.url))
    # the socket buffers hold a few MiB on loopback; then uvicorn's flow control pauses the transport
    assert application.state.stalled["writable"] is False
    assert application.state.stalled["written"] < 1000
