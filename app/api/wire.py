"""One message to many websockets: its frame encoded once, the same bytes written to every socket.

A classroom sends every room state and every frame of the room's shared 3D
scene to each follower.  Through Starlette and uvicorn each of those sends
encodes the websocket frame again and, with a task per socket, wakes that task;
at 200 followers and 30 states a second that Python work around the 12,000
socket writes a second was a fifth of the event loop's time.  A :class:`Wire`
is a socket's raw output under uvicorn's websockets protocol: the caller
encodes a frame once (:func:`text_frame`, :func:`binary_frame`, what
``websockets`` sends for a message without extensions) and writes it to each
follower's wire in one pass.

A wire is only used while it is exactly as good as uvicorn's own send: the
handshake done, nothing closing, no extension negotiated (``dhlab serve`` turns
per-message deflate off) and the transport not paused by flow control (uvicorn
would wait there).  Otherwise, and under any other server, :func:`wire_of` gives
None or :meth:`Wire.writable` is false, and the caller sends the usual way.
Frames written here and by uvicorn never interleave: both write whole frames on
the one event loop.  uvicorn 0.30+ (``websockets_sansio_impl``) is what this
reads; tests/api/test_wire.py guards the parts used.
"""

from __future__ import annotations

from typing import Any

from websockets.frames import OP_BINARY, OP_TEXT, Frame
from websockets.protocol import State
from websockets.server import ServerProtocol

SCOPE_KEY = "dhlab.wire"  # the websocket's protocol object, put in the ASGI scope by WireMiddleware


class WireMiddleware:
    """Puts the server's websocket protocol (the owner of the ASGI ``send`` it hands the app) into the scope, for
    :func:`wire_of`.  Added outermost, so ``send`` is still the server's own."""

    def __init__(self, app):
        self.app = app

    async def __call__(self, scope, receive, send):
        if scope["type"] == "websocket":
            scope[SCOPE_KEY] = getattr(send, "__self__", None)
        await self.app(scope, receive, send)


def text_frame(text: str) -> bytes:
    """``text`` as one unmasked websocket text frame, as a server sends it.

    >>> text_frame("hi")
    b'\\x81\\x02hi'
    """
    return Frame(OP_TEXT, text.encode()).serialize(mask=False)


def binary_frame(data: bytes) -> bytes:
    """``data`` as one unmasked websocket binary frame.

    >>> binary_frame(bytes(200))[:4]
    b'\\x82~\\x00\\xc8'
    """
    return Frame(OP_BINARY, data).serialize(mask=False)


class Wire:
    """A websocket's raw output (uvicorn's protocol object; see the module docstring)."""

    __slots__ = ("_protocol", "_transport", "_connection")

    def __init__(self, protocol: Any):
        self._protocol = protocol
        self._transport = protocol.transport
        self._connection = protocol.conn

    def writable(self) -> bool:
        """Whether a frame written now goes out as uvicorn's send would write it, without waiting."""
        protocol = self._protocol
        return (protocol.handshake_complete and not protocol.close_sent and not protocol.disconnected
                and protocol.writable.is_set() and self._connection.state is State.OPEN
                and not self._transport.is_closing())

    def write(self, frame: bytes) -> None:
        self._transport.write(frame)

    text_frame = staticmethod(text_frame)  # for app.classroom and app.viewer, which do not import app.api
    binary_frame = staticmethod(binary_frame)


def wire_of(websocket: Any) -> Wire | None:
    """The websocket's :class:`Wire`, or None when the server is not uvicorn's websockets protocol or the
    connection negotiated an extension (a frame would then need that extension's encoding)."""
    protocol = websocket.scope.get(SCOPE_KEY)
    connection = getattr(protocol, "conn", None)
    needed = ("transport", "handshake_complete", "close_sent", "disconnected", "writable")
    if not isinstance(connection, ServerProtocol) or not all(hasattr(protocol, name) for name in needed) or connection.extensions:
        return None  # another server (uvicorn's wsproto or legacy protocol, hypercorn, the test client) or an extension
    return Wire(protocol)
