"""A new robot's drawing replaces the last one node by node (app.viewer.scene.remove_unreplaced).

The browser keeps a node's pose across a remove and a create under the same name, so every pose of the new
drawing must be sent, the default one included (joint 1's axis through the base): the stale joint-axis cylinder
seen after switching a convention back.  Guards the viser private parts used (``_handle_from_node_name``, a
handle's ``_impl.removed``, the scene's ``_queue_scene_message``).
"""

from __future__ import annotations

import numpy as np
import viser._messages as messages

from app.model import load_robot

from .support import FakeViserClient, wait_for


def _attached(hub, robot_id: str):
    session = hub.open_session(lambda message: None)
    session.set_robot(load_robot(robot_id))
    return session


def _names(scene) -> set[str]:
    return {name for name, handle in scene._handle_from_node_name.items() if not handle._impl.removed}


def test_a_new_robot_sends_every_pose_and_leaves_no_node_of_the_old_one(hub):
    old = _attached(hub, "cartesian-3p")
    fresh = _attached(hub, "planar-2r")
    try:
        with FakeViserClient(f"ws://127.0.0.1:{hub.port}/?sid={old.sid}"), \
                FakeViserClient(f"ws://127.0.0.1:{hub.port}/?sid={fresh.sid}"):
            scene = wait_for(lambda: old.scene and old.client.scene, what="the cartesian arm's scene")
            wait_for(lambda: fresh.scene, what="the planar arm's scene")
            old.set_state([0.3, 0.2, 0.1])  # joint 1's prism away from the base
            assert not np.allclose(scene._handle_from_node_name["/arm/axes/1"].position, 0.0)
            sent: list = []
            queue = scene._queue_scene_message
            scene._queue_scene_message = lambda message: (sent.append(message), queue(message))[1]
            try:
                old.set_robot(load_robot("planar-2r"))
            finally:
                del scene._queue_scene_message
            positions = [m.position for m in sent if isinstance(m, messages.SetPositionMessage) and m.name == "/arm/axes/1"]
            orientations = [m.wxyz for m in sent if isinstance(m, messages.SetOrientationMessage) and m.name == "/arm/axes/1"]
            # the planar arm's joint 1 turns about the base's z: its marker sits at viser's default position, sent
            # all the same
            assert positions and np.allclose(positions[-1], 0.0), positions
            assert orientations, "the marker's orientation was not sent"
            assert _names(scene) == _names(fresh.client.scene)
            removed = {m.name for m in sent if isinstance(m, messages.RemoveSceneNodeMessage)}
            assert "/arm/axes/3" in removed and "/arm/frames/3" in removed
            assert not removed & _names(scene)  # nothing of the new drawing was removed
    finally:
        hub.close_session(old)
        hub.close_session(fresh)
