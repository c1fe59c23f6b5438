"""The 3D view on the app's own port: viser's client page at ``/viser/`` and its websocket relayed at ``/viser-ws/{sid}``.

viser listens on 127.0.0.1 only (:mod:`app.viewer.hub`); this relay copies
frames both ways between the browser and viser, passing the subprotocol the
client asks for (``viser-v<version>``; viser refuses others) and the page
session's id upstream, so a projector, a container or a reverse proxy needs
one address.  A page that follows a room is not relayed: its view gets the
room's shared scene from the stage's feed (:mod:`app.viewer.feed`), the same
bytes every follower gets.
"""

from __future__ import annotations

import asyncio
import contextlib
from pathlib import Path

import viser
from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

from app.api.wire import wire_of
from app.viewer.feed import camera_report

router = APIRouter()
VISER_CLIENT = Path(viser.__file__).resolve().parent / "client" / "build"
UNKNOWN_SESSION = 4404  # websocket close code: no page session with this id
VISER_SUBPROTOCOL = f"viser-v{viser.__version__}"  # viser refuses a client of another version; so does a room's feed


@router.websocket("/viser-ws/{sid}")
async def relay(websocket: WebSocket, sid: str) -> None:
    hub = websocket.app.state.viewer
    if sid not in hub.sessions:
        await websocket.close(code=UNKNOWN_SESSION, reason="unknown page session")
        return
    requested = websocket.scope.get("subprotocols") or None
    switched = asyncio.Event()  # the page started or stopped following a room: its view reconnects elsewhere
    hub.relays.setdefault(sid, set()).add(switched)
    try:
        stage = hub.stages.get(sid)
        if stage is not None:
            await _follow(websocket, sid, requested, stage, switched)
        else:
            await _relay(websocket, sid, requested, hub.upstream_port(sid), switched)
    finally:
        relays = hub.relays.get(sid)
        if relays is not None:
            relays.discard(switched)
            if not relays:
                del hub.relays[sid]


async def _relay(websocket: WebSocket, sid: str, requested, port: int, switched: asyncio.Event) -> None:
    try:
        upstream = await connect(f"ws://127.0.0.1:{port}/?sid={sid}", subprotocols=requested, max_size=None,
                                 compression=None, open_timeout=10)
    except (TimeoutError, OSError, ConnectionClosed):
        await websocket.close(code=1011, reason="the 3D viewer is not available")
        return
    await websocket.accept(subprotocol=upstream.subprotocol)

    async def browser_to_viser() -> None:
        while True:
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                return
            data = message.get("bytes")
            await upstream.send(data if data is not None else message.get("text", ""))

    async def viser_to_browser() -> None:
        async for data in upstream:
            if isinstance(data, bytes):
                await websocket.send_bytes(data)
            else:
                await websocket.send_text(data)

    tasks = [asyncio.create_task(browser_to_viser()), asyncio.create_task(viser_to_browser()), asyncio.create_task(switched.wait())]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        for task in tasks:
            with contextlib.suppress(asyncio.CancelledError, WebSocketDisconnect, ConnectionClosed, RuntimeError):
                await task
        await upstream.close()
        with contextlib.suppress(RuntimeError, WebSocketDisconnect):
            await websocket.close()


async def _follow(websocket: WebSocket, sid: str, requested, stage, switched: asyncio.Event) -> None:
    """A following tab's 3D view: the room's shared scene from the stage's feed (the same bytes for every follower,
    :mod:`app.viewer.feed`), in viser's protocol; what the browser sends back is only read for its camera."""
    if VISER_SUBPROTOCOL not in (requested or ()):
        await websocket.close(code=1002, reason=f"viser version mismatch: this server runs {viser.__version__}")
        return
    await websocket.accept(subprotocol=VISER_SUBPROTOCOL)
    follower = stage.feed.add(sid)
    follower.wire = wire_of(websocket)  # after its copy of the scene, frames go straight to the socket while it takes them

    async def feed_to_browser() -> None:
        while (frame := await follower.next()) is not None:
            await websocket.send_bytes(frame)

    async def browser_reports() -> None:
        while True:
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                return
            camera = camera_report(message.get("bytes") or b"")
            if camera is not None:
                first = follower.camera is None
                follower.camera = camera
                if first:  # as viser announces a client: once its browser has said where its camera is
                    stage.viewer_connected(sid)

    tasks = [asyncio.create_task(feed_to_browser()), asyncio.create_task(browser_reports()), asyncio.create_task(switched.wait())]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        if stage.feed.followers.get(sid) is follower:
            stage.feed.remove(sid)
        for task in tasks:
            task.cancel()
        for task in tasks:
            with contextlib.suppress(asyncio.CancelledError, WebSocketDisconnect, RuntimeError):
                await task
        with contextlib.suppress(RuntimeError, WebSocketDisconnect):
            await websocket.close()
