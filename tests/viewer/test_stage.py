"""The room stage's shared camera (app.viewer.stage.ServerCamera) on a real viser server with raw websocket clients.

Guards the private viser parts the stage uses (``_websock_server.queue_message``, ``viser._messages``): one
camera change reaches every connected client as one message of each kind, and a client that connects later
gets the latest camera on connecting.
"""

from __future__ import annotations

import threading

import msgspec
import pytest
import zstandard
from websockets.sync.client import connect

from app.viewer.hub import start_viser
from app.viewer.stage import ServerCamera

from .support import SUBPROTOCOL, camera_message, wait_for


class RecordingClient:
    """A viser client that decodes every frame it is sent (viser's wire format) and keeps the messages."""

    def __init__(self, port: int):
        self.ws = connect(f"ws://127.0.0.1:{port}/", subprotocols=[SUBPROTOCOL], max_size=None, open_timeout=10, compression=None)
        self.messages: list[dict] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.ws.send(msgspec.msgpack.encode(camera_message()))

    def _read(self) -> None:
        try:
            for frame in self.ws:
                raw, size = int.from_bytes(frame[:8], "little"), int.from_bytes(frame[8:16], "little")
                inner = zstandard.ZstdDecompressor().decompress(frame[16:16 + size], max_output_size=raw)
                self.messages.extend(msgspec.msgpack.decode(inner)["messages"])
        except Exception:
            pass

    def cameras(self, kind: str) -> list[list[float]]:
        field = "look_at" if kind == "SetCameraLookAtMessage" else "position"
        return [list(m[field]) for m in list(self.messages) if m.get("type") == kind]

    def close(self) -> None:
        self.ws.close()


@pytest.fixture
def server():
    server = start_viser()
    yield server
    server.stop()


def test_a_camera_change_is_one_broadcast_message_each_that_later_clients_get_too(server):
    camera = ServerCamera(server)
    first, second = RecordingClient(server.get_port()), RecordingClient(server.get_port())
    try:
        wait_for(lambda: len(server.get_clients()) == 2, what="two clients")
        camera.up_direction = (0.0, 0.0, 1.0)
        camera.position = (1.5, -1.8, 1.1)
        camera.look_at = (0.0, 0.0, 0.2)
        for client in (first, second):
            wait_for(lambda client=client: client.cameras("SetCameraLookAtMessage") and client.cameras("SetCameraLookAtMessage")[-1] == [0.0, 0.0, 0.2],
                     what="the look-at point")
            assert client.cameras("SetCameraPositionMessage") == [[1.5, -1.8, 1.1]]
            assert client.cameras("SetCameraUpDirectionMessage") == [[0.0, 0.0, 1.0]]
        camera.position = (1.5, -1.8, 1.1)  # unchanged: nothing sent
        camera.position = (2.5, -1.8, 1.1)  # alone: the look-at point moves with it, as a client's CameraHandle does
        assert camera.look_at == pytest.approx((1.0, 0.0, 0.2))
        wait_for(lambda: first.cameras("SetCameraLookAtMessage")[-1] == pytest.approx([1.0, 0.0, 0.2]), what="the moved look-at point")
        assert first.cameras("SetCameraPositionMessage") == [[1.5, -1.8, 1.1], [2.5, -1.8, 1.1]]
        late = RecordingClient(server.get_port())
        try:
            wait_for(lambda: late.cameras("SetCameraLookAtMessage"), what="the late client's camera")
            assert late.cameras("SetCameraPositionMessage")[-1] == [2.5, -1.8, 1.1]
            assert late.cameras("SetCameraLookAtMessage")[-1] == pytest.approx([1.0, 0.0, 0.2])
            assert late.cameras("SetCameraUpDirectionMessage")[-1] == [0.0, 0.0, 1.0]
        finally:
            late.close()
    finally:
        first.close()
        second.close()


def test_a_degenerate_camera_is_refused_as_viser_refuses_it(server):
    camera = ServerCamera(server)
    camera.position = (1.0, 1.0, 1.0)
    with pytest.raises(ValueError):
        camera.look_at = (1.0, 1.0, 1.0)
    with pytest.raises(ValueError):
        camera.up_direction = (0.0, 0.0, 0.0)
    with pytest.raises(ValueError):
        camera.position = (float("nan"), 0.0, 0.0)


def test_page_sessions_of_one_robot_share_its_home_and_named_singular_sets():
    """A room's followers all show the same robot: the home configuration and the singular sets built from its
    derivation are computed once per compiled arm, and each session still answers with its own numbers."""
    from app.model import load_robot
    from app.numeric.evaluate import compiled_robot
    from app.numeric.metrics import home_configuration
    from app.numeric.per_arm import home_of, singular_sets_of
    from app.viewer.session import PageSession

    robot = load_robot("planar-2r")
    arm = compiled_robot(robot)
    assert home_of(arm) == home_configuration(arm.compiled)
    # the planar 2R is singular where sin(θ2) = 0 (stretched or folded)
    singularity = {"factors": [{"expr": "sin(q2)", "latex": "\\sin q_2"}],
                   "conditions": [{"latex": "q_2 = 0", "description": "boundary singularity: the arm is stretched"}]}
    first = singular_sets_of(robot, arm, singularity)
    assert singular_sets_of(load_robot("planar-2r"), arm, dict(singularity)) is first
    assert first.sets[0].value(0.3, 0.0) == pytest.approx(0.0) and first.sets[0].value(0.3, 1.0) == pytest.approx(0.8414709848)
    a, b = PageSession("a", lambda m: None), PageSession("b", lambda m: None)
    for session in (a, b):
        session.set_robot(robot)
    assert a.q.tolist() == b.q.tolist() == home_configuration(arm.compiled)
    at_home = a.set_singularity(robot, singularity)
    b.set_state([0.2, 0.01])  # nearly stretched
    stretched = b.set_singularity(robot, singularity)
    assert a.singular_sets is b.singular_sets is first
    assert at_home["singularity"] is None and stretched["singularity"]["title"] == "boundary singularity"
