"""A room's stage: one evaluation and one 3D scene per room state, shared by this process's following pages.

A student's page that follows a classroom room would otherwise send every
room state through its own page session, so the server evaluated the same
state and redrew a scene once per student.  A :class:`RoomStage` does it once
per room per process: it holds a :class:`~app.viewer.session.PageSession`
whose "client" is a whole viser server of its own (:class:`ServerView`:
``server.scene`` broadcasts one message to every client, the camera is set
for all of them), and :meth:`RoomStage.render` turns a broadcast state into
the same state with its ``evaluated`` numbers message spliced in — the very
message the page's own session would have answered (same function, same
banner), encoded once for every follower.  Rendering runs on the stage's
single worker thread, in order, never on the event loop.

The followers' 3D views get the stage's scene from its feed
(:class:`~app.viewer.feed.SceneFeed`: each window encoded once, the same bytes
for every follower): the route of a following page's ``/viser-ws/{sid}``
(:mod:`app.api.routes.viewer`) serves it, and :meth:`ViewerHub.follow` makes
the tab's iframe reconnect when a page starts or stops following.  A page that stops following finds its own
session (and scene) as it left it.
"""

from __future__ import annotations

import asyncio
import json
import logging
import math
from collections.abc import Awaitable, Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import viser
from viser._messages import SetCameraLookAtMessage, SetCameraPositionMessage, SetCameraUpDirectionMessage

from app.classroom.bus import Envelope
from app.model.robot import Robot
from app.viewer.feed import SceneFeed
from app.viewer.hub import start_viser
from app.viewer.session import PageSession

log = logging.getLogger("dhlab.viewer")


class ServerCamera:
    """The camera of every client of one viser server, and of the clients still to come.

    Each change is one broadcast message (viser's ``SetCamera*Message``, the one a client's own
    :class:`viser.CameraHandle` would send it), so it rides in each client's frame with the scene update;
    the broadcast buffer keeps the latest of each, which a client that connects later gets on connecting.  Setting every client's ``CameraHandle`` instead cost three messages (numpy
    work and a frame of their own) per client per change.  The semantics are ``CameraHandle``'s: setting
    ``position`` alone moves ``look_at`` with it; a value equal to the current one sends nothing.
    """

    def __init__(self, server: viser.ViserServer):
        self._server = server
        self._broadcast = broadcaster(server)
        self._position: tuple[float, float, float] | None = None
        self._look_at: tuple[float, float, float] | None = None
        self._up: tuple[float, float, float] | None = None

    @property
    def position(self) -> tuple[float, float, float]:
        return self._position if self._position is not None else tuple(self._server.initial_camera.position)

    @position.setter
    def position(self, value) -> None:
        new = _vector(value)
        if _same(new, self._position):
            return
        old, self._position = self._position, new
        self._broadcast(SetCameraPositionMessage(new))
        if old is not None and self._look_at is not None:  # as CameraHandle: the camera translates, its view direction stays
            self.look_at = tuple(a + b - c for a, b, c in zip(self._look_at, new, old))

    @property
    def look_at(self) -> tuple[float, float, float]:
        return self._look_at if self._look_at is not None else tuple(self._server.initial_camera.look_at)

    @look_at.setter
    def look_at(self, value) -> None:
        new = _vector(value)
        if _same(new, self._look_at):
            return
        if self._position is not None and _same(new, self._position):
            raise ValueError("Camera look_at cannot equal position (zero look distance).")  # as CameraHandle
        self._look_at = new
        self._broadcast(SetCameraLookAtMessage(new))

    @property
    def up_direction(self) -> tuple[float, float, float] | None:
        return self._up

    @up_direction.setter
    def up_direction(self, value) -> None:
        new = _vector(value)
        if _same(new, self._up):
            return
        if not any(new):
            raise ValueError("Camera up_direction must be nonzero.")  # as CameraHandle
        self._up = new
        self._broadcast(SetCameraUpDirectionMessage(new))

    def on_update(self, callback: Any) -> None:
        """A shared scene reports no camera: each follower orbits its own view."""

    # read back by PageSession.scene_state; RoomStage.scene_state reports the follower's own camera instead
    wxyz, fov, image_width, image_height = (1.0, 0.0, 0.0, 0.0), 0.0, 0, 0


def broadcaster(server: viser.ViserServer) -> Callable[[Any], None]:
    """Queue one message for every client of ``server`` (and, kept in its broadcast buffer, the clients to come).

    viser 1.1 has no public call for a camera message to all clients; its websocket server's
    ``queue_message`` is what ``server.scene`` and ``server.initial_camera`` use (guarded by
    tests/viewer/test_stage.py)."""
    return server._websock_server.queue_message


def _vector(value) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in value)
    if not all(math.isfinite(v) for v in (x, y, z)):
        raise ValueError(f"a camera vector must be finite, got {value}")
    return (x, y, z)


def _same(a: tuple | None, b: tuple | None) -> bool:
    """Equal within numpy's allclose tolerances (CameraHandle skips such a change too)."""
    return a is not None and b is not None and all(abs(x - y) <= 1e-8 + 1e-5 * abs(y) for x, y in zip(a, b))


class ServerView:
    """A whole viser server seen as one page session's client: its scene reaches every client at once."""

    client_id = "stage"

    def __init__(self, server: viser.ViserServer):
        self.scene = server.scene
        self.camera = ServerCamera(server)
        self.atomic = server.atomic


class RoomStage:
    """One room's shared evaluation and scene in this process (see the module docstring)."""

    def __init__(
        self,
        code: str,
        hub: Any,
        compile_robot: Callable[[Any], Robot],
        name_singular_sets: Callable[[Robot], Awaitable[dict[str, Any]]],
        on_refresh: Callable[[], Any],
    ):
        self.code = code
        self.hub = hub
        self._compile = compile_robot
        self._derive = name_singular_sets
        self._on_refresh = on_refresh
        self.loop = asyncio.get_running_loop()
        self.server = start_viser()
        self.feed = SceneFeed(self.server, self.loop)
        self.session = PageSession(f"room:{code}", lambda message: None, draggable=False)
        self.session.attach(ServerView(self.server))
        self.worker = ThreadPoolExecutor(1, thread_name_prefix=f"stage {code}")
        self.pages: set[str] = set()
        self.renders = 0
        self._robot_rev: Any = None
        self._view: Any = None
        self._camera: Any = None
        self._naming: asyncio.Task | None = None

    @property
    def port(self) -> int:
        return self.server.get_port()

    # -- the room's side ----------------------------------------------------------------------------
    async def render(self, envelope: Envelope) -> Envelope:
        """``envelope``'s state with its ``evaluated`` numbers message (the one the page's own session would
        send), evaluated once on the stage's thread; the 3D scene of every follower moves with it."""
        return await self.loop.run_in_executor(self.worker, self._render, envelope)

    def add(self, page: Any) -> None:
        self.pages.add(page.sid)
        self.hub.follow(page.sid, self)

    def remove(self, page: Any) -> None:
        self.pages.discard(page.sid)
        self.hub.follow(page.sid, None)

    def close(self) -> None:
        for sid in list(self.pages):
            self.hub.follow(sid, None)
        self.pages.clear()
        self.feed.close()
        if self._naming is not None:
            self._naming.cancel()
        self.worker.shutdown(wait=False, cancel_futures=True)
        self.server.stop()

    # -- rendering (the stage's thread) --------------------------------------------------------------
    def _render(self, envelope: Envelope) -> Envelope:
        state = json.loads(envelope.text)
        session = self.session
        if state.get("robot_rev") != self._robot_rev and state.get("robot") is not None:
            robot = self._compile(state["robot"])
            session.set_robot(robot)
            self._robot_rev, self._view, self._camera = state.get("robot_rev"), None, None
            self.loop.call_soon_threadsafe(self._name_sets, robot)
        if session.robot is None:
            return envelope  # a state before any robot: nothing to evaluate
        with self.server.atomic():  # the view, the camera and the arm reach every follower in one frame
            view = state.get("view") or {}
            if view != self._view:
                self._view = view
                session.set_view(bool(view.get("frames", True)), bool(view.get("ellipsoid", False)))
            camera = state.get("camera")
            if camera and camera != self._camera:
                self._camera = camera
                session.set_camera(**{key: camera[key] for key in ("position", "look_at", "up") if camera.get(key) is not None})
            q = state.get("q")
            body = session.set_state(q if q is not None else session.q)
        self.renders += 1
        evaluated = json.dumps({"type": "numbers", "seq": envelope.seq, **body}, separators=(",", ":"), allow_nan=False)
        return Envelope(
            envelope.kind,
            _with_evaluation(envelope.text, evaluated),
            envelope.audience,
            envelope.seq,
            envelope.robot_rev,
            _with_evaluation(envelope.slim, evaluated) if envelope.slim else None,
        )

    def _name_sets(self, robot: Robot) -> None:
        if self._naming is not None:
            self._naming.cancel()
        self._naming = self.loop.create_task(self._naming_sets(robot))

    async def _naming_sets(self, robot: Robot) -> None:
        """The robot's named singular sets (the derivation, usually cached) for the banner; then the followers
        get the current state again with the named banner."""
        try:
            singularity = await self._derive(robot)
            refreshed = await self.loop.run_in_executor(self.worker, self.session.set_singularity, robot, singularity)
        except asyncio.CancelledError:
            raise
        except Exception as error:  # noqa: BLE001 - 504, 503 or an unusable derivation: the numeric estimate stays
            log.info("room %s: singular sets of %s not named: %s", self.code, robot.name, getattr(error, "detail", error))
            return
        if refreshed is not None:
            await self._on_refresh()

    # -- the followers' 3D views (the feed's followers, on the app's loop) -----------------------------------
    def viewer_connected(self, sid: str) -> None:
        page = self.hub.sessions.get(sid)
        if page is not None:
            page.push({"type": "viewer", "connected": True})

    def scene_state(self, sid: str, points: bool = False) -> dict[str, Any]:
        """What the follower ``sid``'s 3D view shows: the shared scene, seen through that tab's own camera."""
        state = self.session.scene_state(points)
        follower = self.feed.followers.get(sid)
        camera = follower.camera if follower is not None else None
        state.update(connected=camera is not None, camera=camera, room=self.code)
        return state


def _with_evaluation(text: str, evaluated: str) -> str:
    """A JSON object's text with one more member, ``evaluated`` (the object was encoded once; so is this)."""
    return f'{text[:-1]},"evaluated":{evaluated}}}'
