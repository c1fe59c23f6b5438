"""A stand-in for a browser's viser client: a raw websocket speaking viser's msgpack messages.

viser announces a client (``on_client_connect``) only after its first camera message, so
:class:`FakeViserClient` sends one right away; a thread keeps reading what the server sends so its
buffers never fill.  Gizmo drags are sent as the three messages the browser sends.
"""

from __future__ import annotations

import threading
from typing import Any

import msgspec
import viser
from websockets.sync.client import connect

from tests.polling import wait_for as wait_for

SUBPROTOCOL = f"viser-v{viser.__version__}"


def camera_message() -> dict[str, Any]:
    return {"type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0], "position": [2.0, -2.0, 1.5], "fov": 1.0,
            "near": 0.01, "far": 100.0, "image_height": 480, "image_width": 640, "look_at": [0.0, 0.0, 0.0],
            "up_direction": [0.0, 0.0, 1.0]}


class FakeViserClient:
    def __init__(self, url: str, camera: bool = True):
        self.ws = connect(url, subprotocols=[SUBPROTOCOL], max_size=None, open_timeout=10, compression=None)
        self.received = 0
        self.closed = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        if camera:
            self.send(camera_message())

    def _read(self) -> None:
        try:
            for _ in self.ws:
                self.received += 1
        except Exception:
            pass
        finally:
            self.closed.set()

    def send(self, message: dict[str, Any]) -> None:
        self.ws.send(msgspec.msgpack.encode(message))

    def drag_gizmo(self, client_id: int, position, wxyz, name: str = "/arm/tool_gizmo") -> None:
        owner = str(client_id)
        self.send({"type": "TransformControlsDragStartMessage", "name": name, "owner": owner})
        self.send({"type": "TransformControlsUpdateMessage", "name": name, "wxyz": [float(v) for v in wxyz],
                   "position": [float(v) for v in position], "owner": owner})
        self.send({"type": "TransformControlsDragEndMessage", "name": name, "owner": owner})

    def close(self) -> None:
        self.ws.close()
        self.closed.wait(5)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


