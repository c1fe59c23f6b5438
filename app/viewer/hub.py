"""The viser server behind the app, and which browser tab each of its clients belongs to.

viser (1.1.1) runs its own websocket server in its own thread; it is bound to
127.0.0.1 on a free port and never exposed: the browser reaches it through
the app's relay (``/viser-ws/{sid}``, :mod:`app.api.routes.viewer`), so the
page, the API and the 3D view share one public port.  The relay opens the
upstream connection as ``/?sid=<sid>``; :func:`session_id_of` reads that
back when viser announces the client, and the hub hands the client to the
page session with that id, whose scene is then the client's own
(``client.scene``): two tabs never see each other's arm.
"""

from __future__ import annotations

import asyncio
import logging
import secrets
from typing import Any
from urllib.parse import parse_qs, urlsplit

import viser

from app.viewer.session import PageSession, Push

log = logging.getLogger("dhlab.viewer")


def session_id_of(server: viser.ViserServer, client: viser.ClientHandle) -> str | None:
    """The ``sid`` query parameter of the websocket request that opened ``client``.

    viser 1.1.1 has no public API for a client's request; this is the one
    place that reads its private connection table (tested in
    tests/viewer/test_hub.py, so an upgrade that changes it fails loudly).
    """
    connection = server._websock_server._live_connections.get(client.client_id)
    if connection is None:
        return None
    values = parse_qs(urlsplit(connection.request.path).query).get("sid")
    return values[0] if values else None


def start_viser() -> viser.ViserServer:
    """A viser server on a free local port, as every 3D view of the app is served (a page's own, a room's)."""
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    # the share button would tunnel the scene to an outside server: never offer it
    server.gui.configure_theme(show_share_button=False, show_logo=False)
    server.gui.main_panel.minimize()  # the page has the controls; viser's panel shrinks to a status bar
    # without a GPU (a school PC, a projector's laptop, Chromium's software WebGL) image-based lighting costs about
    # 10 CPU-seconds each time a view loads (its prefiltering), and shadow maps about 40 % of every redraw while a
    # joint moves; the default lights shade the arm alike, and its shadows were faint smudges on the grid
    server.scene.configure_environment_map(hdri=None)
    server.scene.configure_default_lights(enabled=True, cast_shadow=False)
    return server


class ViewerHub:
    """The viser server and the registry of page sessions (one per open tab)."""

    def __init__(self) -> None:
        self.server: viser.ViserServer | None = None
        self.sessions: dict[str, PageSession] = {}
        self.stages: dict[str, Any] = {}  # sid → the room stage whose shared scene that page's 3D view shows
        self.relays: dict[str, set[asyncio.Event]] = {}  # sid → set to make that page's 3D view reconnect

    def follow(self, sid: str, stage: Any) -> None:
        """Show the room ``stage``'s shared scene in page ``sid``'s 3D view (None: its own scene again).

        The tab's viser socket is closed and the page told so; its iframe reconnects, and the relay then
        routes it to the right viser server."""
        if self.stages.get(sid) is stage:
            return
        if stage is None:
            self.stages.pop(sid, None)
        else:
            self.stages[sid] = stage
        relays = self.relays.get(sid, ())
        for switched in relays:
            switched.set()
        session = self.sessions.get(sid)
        if session is not None and relays:  # a view not connected yet connects to the right server anyway
            session.push({"type": "viewer", "connected": False})

    def upstream_port(self, sid: str) -> int:
        """The viser server page ``sid``'s 3D view connects to: its room's stage, else the app's own."""
        stage = self.stages.get(sid)
        return stage.port if stage is not None else self.port

    def scene_state(self, sid: str, points: bool = False) -> dict[str, Any] | None:
        """What page ``sid``'s 3D view shows (the room's shared scene while it follows one), or None."""
        session = self.sessions.get(sid)
        if session is None:
            return None
        stage = self.stages.get(sid)
        return stage.scene_state(sid, points) if stage is not None else session.scene_state(points)

    def start(self) -> None:
        self.server = start_viser()
        self.server.on_client_connect(self._connected)
        self.server.on_client_disconnect(self._disconnected)

    def stop(self) -> None:
        if self.server is not None:
            self.server.stop()
            self.server = None

    @property
    def port(self) -> int:
        if self.server is None:
            raise RuntimeError("the viewer is not running")
        return self.server.get_port()

    def open_session(self, push: Push) -> PageSession:
        session = PageSession(secrets.token_hex(16), push)
        self.sessions[session.sid] = session
        return session

    def close_session(self, session: PageSession) -> None:
        self.sessions.pop(session.sid, None)
        self.stages.pop(session.sid, None)
        with session._lock:  # an attach running on viser's thread finishes its scene first, then it is let go
            client = session.client
            session.client = session.scene = None
        if client is not None:
            client.scene.reset()

    def _connected(self, client: viser.ClientHandle) -> None:
        sid = session_id_of(self.server, client)
        session = self.sessions.get(sid or "")
        if session is None:
            log.info("viser client %s has no page session (%r)", client.client_id, sid)
            return
        session.attach(client)

    def _disconnected(self, client: viser.ClientHandle) -> None:
        for session in list(self.sessions.values()):
            session.detach(client)  # only the session holding this client lets go
