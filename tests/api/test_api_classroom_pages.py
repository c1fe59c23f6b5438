"""Following pages share the room's work: each state is evaluated once per process and every follower gets the
same text; their 3D views show one shared scene; a follower that steps out gets its own session back.

Against a live server (tests/api/support.LiveServer) with tests/classroom/pages.py followers, which hold every
socket a following page holds and read everything.  Delivery and values only, no timing (the benchmark,
benchmarks/bench_classroom.py, measures that).  Values are checked against the planar 2R's closed form
(the built-in planar-2r: l1 = 1, l2 = 0.8).
"""

from __future__ import annotations

import asyncio
import json
import math
import time
import urllib.request

import numpy as np
import pytest
from websockets.asyncio.client import connect

from tests.classroom import load, pages
from tests.polling import wait_for_async

from .support import LiveServer, make_app

ROBOT = "planar-2r"
L1, L2 = 1.0, 0.8
FOLLOWERS = 12
STATES = 45


def planar_2r_tool(q) -> list[float]:
    return [L1 * math.cos(q[0]) + L2 * math.cos(q[0] + q[1]), L1 * math.sin(q[0]) + L2 * math.sin(q[0] + q[1])]


def q_of(k: int) -> list[float]:
    return [0.2 + 0.02 * k, -0.5 + 0.01 * k]


def scene_of(url: str, sid: str) -> dict:
    with urllib.request.urlopen(f"{url}/api/sessions/{sid}/scene", timeout=30) as response:
        return json.loads(response.read())


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with LiveServer(make_app(tmp_path_factory.mktemp("pages") / "cache")) as live:
        yield live


async def lecture(url: str) -> tuple[list[pages.FollowerLog], list[dict], str]:
    room = load.create_room(url)
    teacher = await load.instructor_connect(url, room)
    await teacher.send(json.dumps({"type": "state", "robot": ROBOT, "q": q_of(0), "view": {"frames": True, "ellipsoid": False}}))
    until = time.time() + 120
    logs = [pages.FollowerLog(f"s{i}") for i in range(FOLLOWERS)]
    runs = [asyncio.create_task(pages.follower(url, room["code"], log.name, until, log, ROBOT)) for log in logs]
    stalled = asyncio.create_task(pages.stalled_page(url, room["code"], until, ROBOT))
    assert await load.wait_for_students(teacher, FOLLOWERS + 1, 60) == FOLLOWERS + 1
    await wait_for_async(lambda: all(log.viewer_connects for log in logs), 60, what="every view connected")
    for log in logs:  # every view has moved to the room's shared scene
        await wait_for_async(lambda log=log: (s := scene_of(url, log.sid)).get("room") == room["code"] and s["connected"], 60, what="the shared scene")
    drain = asyncio.create_task(pages._drain(teacher))
    for k in range(1, STATES + 1):
        await teacher.send(json.dumps({"type": "state", "q": q_of(k), "step": pages.FINAL_STEP if k == STATES else k}))
        await asyncio.sleep(1 / 15)
    await wait_for_async(lambda: all(log.final for log in logs), 60, what="everyone at the final state")
    scenes = [scene_of(url, log.sid) for log in logs[:2]]
    await teacher.send(json.dumps({"type": "end"}))
    await asyncio.gather(*runs)
    stalled.cancel()
    drain.cancel()
    return logs, scenes, room["code"]


def test_followers_get_every_state_evaluated_once_and_one_shared_scene(server):
    logs, scenes, code = asyncio.run(lecture(server.url))
    for log in logs:
        summary = log.summary()
        assert summary["error"] is None, summary["error"]
        assert (summary["gaps"], summary["plain"]) == (0, 0), (log.name, summary["seqs"])
        assert summary["final"] and summary["final_q"] == pytest.approx(q_of(STATES))
        # every state evaluated; one may come twice, evaluated again once the stage has named the singular sets
        assert summary["numbers"] == len(set(summary["seqs"])) and summary["seqs"] == sorted(summary["seqs"])
    # the same state reaches every follower as the same numbers, and they are the arm's
    final_seq = logs[0].seqs[-1]
    assert all(log.seqs[-1] == final_seq for log in logs)
    # each follower's 3D view is the room's shared scene, at the final q, the tool where the closed form puts it
    for scene in scenes:
        assert scene["room"] == code and scene["connected"] and scene["robot"] == "Planar 2R"
        assert scene["q"] == pytest.approx(q_of(STATES))
        assert scene["gizmo"]["position"][:2] == pytest.approx(planar_2r_tool(q_of(STATES)), abs=1e-9)


def test_evaluated_numbers_match_the_closed_form_and_the_pages_own_session(server):
    async def run():
        url = server.url
        room = load.create_room(url)
        teacher = await load.instructor_connect(url, room)
        q = [0.7, -1.1]
        await teacher.send(json.dumps({"type": "state", "robot": ROBOT, "q": q}))
        base = pages.ws_base(url)
        async with connect(f"{base}/ws/session") as session, connect(f"{base}/ws/room/{room['code']}") as member:
            sid = json.loads(await session.recv())["sid"]
            await session.send(json.dumps({"type": "robot", "request": 1, "robot": ROBOT}))
            while json.loads(await session.recv())["type"] != "robot":
                pass
            await member.send(json.dumps({"type": "join", "role": "student", "session": sid}))
            while (state := json.loads(await member.recv()))["type"] != "state":
                pass
            # what the page's own session answers for the same q, the way the page asked before
            await session.send(json.dumps({"type": "state", "seq": 7, "q": q}))
            while (own := json.loads(await session.recv()))["type"] != "numbers":
                pass
            # stepping out: the page's own session and scene again (no room scene)
            await member.send(json.dumps({"type": "follow", "on": False}))
            await asyncio.sleep(0.3)
            own_scene = scene_of(url, sid)
            await member.send(json.dumps({"type": "follow", "on": True}))
            while (again := json.loads(await member.recv()))["type"] != "state":
                pass
        await teacher.close()
        return state, own, own_scene, again

    state, own, own_scene, again = asyncio.run(run())
    evaluated = state["evaluated"]
    T = np.array(evaluated["numbers"]["T"])
    assert T[:2, 3] == pytest.approx(planar_2r_tool([0.7, -1.1]), abs=1e-12)
    assert evaluated["seq"] == state["seq"] and evaluated["type"] == "numbers"
    for key in ("numbers", "singularity", "severity"):
        assert evaluated[key] == own[key]
    assert "room" not in own_scene and own_scene["robot"] == "Planar 2R"
    assert again["seq"] == state["seq"] and again["evaluated"]["numbers"] == evaluated["numbers"]  # stepping back in: the room's state again
