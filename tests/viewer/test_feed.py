"""A room's scene feed (app.viewer.feed) against a real viser server: what a follower gets is what a viser client gets.

Guards the private viser parts the feed uses (the broadcast buffer's window generator and cursors, the garbage
collector, the wire format): a follower's first frame is the scene so far ending with viser's replay marker, then
every change arrives once, in order, in the same bytes for every follower; one that falls behind gets the scene
afresh, the others go on.  The reference is a raw websocket client of the same viser server.
"""

from __future__ import annotations

import asyncio

import msgspec
import pytest
import zstandard
from websockets.asyncio.client import connect

from app.viewer import feed as feed_module
from app.viewer.feed import SceneFeed, camera_report
from app.viewer.hub import start_viser

from .support import SUBPROTOCOL, camera_message


def messages_of(frame: bytes) -> list[dict]:
    raw, size = int.from_bytes(frame[:8], "little"), int.from_bytes(frame[8:16], "little")
    return msgspec.msgpack.decode(zstandard.ZstdDecompressor().decompress(frame[16:16 + size], max_output_size=raw))["messages"]


def positions(frames: list[bytes], name: str) -> list[list[float]]:
    return [list(m["position"]) for f in frames for m in messages_of(f) if m["type"] == "SetPositionMessage" and m["name"] == name]


async def next_frames(follower, count: int, timeout: float = 10.0) -> list[bytes]:
    async with asyncio.timeout(timeout):
        return [await follower.next() for _ in range(count)]


async def wait_position(follower, frames: list[bytes], name: str, position: list[float]) -> None:
    async with asyncio.timeout(10):
        while not positions(frames, name) or positions(frames, name)[-1] != position:
            frames.append(await follower.next())


@pytest.fixture
def server():
    server = start_viser()
    yield server
    server.stop()


def test_a_follower_gets_the_scene_so_far_then_every_change_in_the_same_bytes_as_the_others(server):
    async def run():
        node = server.scene.add_frame("/arm/link", position=(0.1, 0.2, 0.3))
        feed = SceneFeed(server, asyncio.get_running_loop())
        reference = await connect(f"ws://127.0.0.1:{server.get_port()}/", subprotocols=[SUBPROTOCOL], max_size=None)
        await reference.send(msgspec.msgpack.encode(camera_message()))
        try:
            first = feed.add("a")
            [copy] = await next_frames(first, 1)
            copied = messages_of(copy)
            assert copied[-1]["type"] == "ReplayDoneMessage"
            assert any(m["type"] == "FrameMessage" and m["name"] == "/arm/link" for m in copied)
            assert positions([copy], "/arm/link") in ([], [[0.1, 0.2, 0.3]])  # the node carries its position
            second = feed.add("b")
            await next_frames(second, 1)
            seen_a, seen_b = [], []
            for k in range(1, 6):
                node.position = (0.1 * k, 0.0, 0.0)
                await asyncio.sleep(0.05)
            await wait_position(first, seen_a, "/arm/link", [0.5, 0.0, 0.0])
            await wait_position(second, seen_b, "/arm/link", [0.5, 0.0, 0.0])
            assert seen_a[-1] == seen_b[-1]  # one encoding for both
            # in order, each change once (viser keeps only the latest of one node's changes within a window)
            got = [round(p[0] * 10) for p in positions(seen_a, "/arm/link")]
            assert got == sorted(set(got)) and got[-1] == 5
            # a viser client of the same server ends with the same node position
            reference_frames = []
            async with asyncio.timeout(10):
                while not positions(reference_frames, "/arm/link") or positions(reference_frames, "/arm/link")[-1] != [0.5, 0.0, 0.0]:
                    reference_frames.append(await reference.recv())
            # a follower that joins now gets the current position in its copy
            late = feed.add("late")
            [late_copy] = await next_frames(late, 1)
            assert [m for m in messages_of(late_copy) if m["type"] == "SetPositionMessage" and m["name"] == "/arm/link"][-1]["position"] == [0.5, 0.0, 0.0]
        finally:
            await reference.close()
            feed.close()

    asyncio.run(run())


def test_a_follower_that_falls_behind_gets_the_scene_afresh_and_holds_up_no_one(server, monkeypatch):
    monkeypatch.setattr(feed_module, "BACKLOG_FRAMES", 3)

    async def run():
        node = server.scene.add_frame("/arm/link", position=(0.0, 0.0, 0.0))
        feed = SceneFeed(server, asyncio.get_running_loop())
        try:
            slow, reader = feed.add("slow"), feed.add("reader")
            await next_frames(slow, 1)
            seen = (await next_frames(reader, 1))
            for k in range(1, 13):
                node.position = (0.01 * k, 0.0, 0.0)
                await asyncio.sleep(0.04)  # a window each
                while reader.frames:
                    seen.append(await reader.next())
            await wait_position(reader, seen, "/arm/link", [0.12, 0.0, 0.0])
            assert len(slow.frames) <= 3
            frames = []
            await wait_position(slow, frames, "/arm/link", [0.12, 0.0, 0.0])
            assert any(messages_of(f)[-1]["type"] == "ReplayDoneMessage" for f in frames)  # a fresh copy, not the missed frames
        finally:
            feed.close()

    asyncio.run(run())


def test_a_camera_report_is_read_from_the_browsers_message():
    report = camera_report(msgspec.msgpack.encode(camera_message()))
    assert report == {"position": [2.0, -2.0, 1.5], "wxyz": [1.0, 0.0, 0.0, 0.0], "fov": 1.0, "image_width": 640, "image_height": 480}
    assert camera_report(msgspec.msgpack.encode({"type": "SceneNodeClickMessage"})) is None
    assert camera_report(b"\xff not msgpack") is None
