"""The Redis room bus against a real Redis: two registries in one process stand for two replicas.

Each test uses its own key prefix on the shared Redis (127.0.0.1:6379, removed afterwards); the outage test runs
its own redis-server and stops and restarts it.  Values are compared with what the other replica published or what
Redis itself holds (read with a plain client), never with the bus's own answers."""

from __future__ import annotations

import asyncio
import json

import pytest
import redis

from app.classroom.redis_bus import RedisBus
from app.classroom.rooms import ManualClock, RoomError, RoomRegistry
from tests.polling import wait_for_async

from .redis_support import REDIS_URL, PrivateRedis, unique_prefix


async def replicas(prefix: str, count: int = 2, url: str = REDIS_URL, **options) -> list[RoomRegistry]:
    registries = [RoomRegistry(RedisBus(url, prefix), **options) for _ in range(count)]
    for registry in registries:
        await registry.start()
    return registries


async def drain(member, until_seq: int | None = None, timeout: float = 10.0) -> list[dict]:
    """The member's messages until a state with ``until_seq`` (or until none comes for a moment)."""
    messages = []
    try:
        async with asyncio.timeout(timeout):
            while True:
                envelope = await member.outbox.get()
                if envelope is None:
                    break
                messages.append(json.loads(member.text_of(envelope)))
                if until_seq is not None and messages[-1].get("seq") == until_seq:
                    break
    except TimeoutError:
        if until_seq is not None:
            raise
    return messages


def test_a_room_is_shared_by_two_replicas_with_contiguous_seq_and_the_token_checked_on_both(prefix):
    async def run():
        a, b = await replicas(prefix, outbox_limit=1000)  # read at the end: nothing conflated meanwhile
        try:
            info = await a.create("Lecture 5")
            room_a, room_b = await a.open(info["code"]), await b.open(info["code"])
            with pytest.raises(RoomError) as refused:
                await room_b.join("instructor", "not-the-token")
            assert refused.value.status == 403
            teacher = await room_b.join("instructor", info["token"])  # the token is checked against Redis
            students = [await room_a.join("student", None, "Ada"), await room_b.join("student", None, "Bo")]
            for k in range(40):
                await room_b.drive(teacher, {"robot": "planar-2r", "q": [0.01 * k, 0.5]} if k == 0 else {"q": [0.01 * k, 0.5]})
                await asyncio.sleep(0.005)
            # the last drives may wait for a broadcast slot (the room's rate limit): the seq once the final q is out
            async with asyncio.timeout(30):
                while (await b.bus.get_state(info["code"])).get("state.q") != [0.01 * 39, 0.5]:
                    await asyncio.sleep(0.02)
            last = int(redis.Redis.from_url(REDIS_URL).hget(f"{prefix}room:{info['code']}", "seq"))
            received = [[m for m in await drain(s, last) if m["type"] == "state"] for s in students]
            described = await a.describe(info["code"])
            return last, received, described
        finally:
            for registry in (a, b):
                await registry.stop()

    last, received, described = asyncio.run(run())
    for states in received:
        seqs = [m["seq"] for m in states]
        assert seqs == list(range(seqs[0], last + 1)) and seqs[0] == 1  # every state, in order, none missing
        assert states[-1]["q"] == pytest.approx([0.01 * 39, 0.5])
    assert described["students"] == 2 and described["instructor_connected"] and described["seq"] == last


def test_the_record_lives_in_redis_and_expires_with_the_room(prefix):
    async def run():
        (a,) = await replicas(prefix, 1, lifetime_s=120.0)
        try:
            info = await a.create()
            client = redis.Redis.from_url(REDIS_URL)
            key = f"{prefix}room:{info['code']}"
            ttl = client.pttl(key) / 1000
            stored = {k.decode(): json.loads(v) for k, v in client.hgetall(key).items()}
            listed = [c.decode() for c in client.zrange(f"{prefix}rooms", 0, -1)]
            room = await a.open(info["code"])
            await room.close(await room.join("instructor", info["token"]))
            return info, ttl, stored, listed, client.exists(key), client.zrange(f"{prefix}rooms", 0, -1)
        finally:
            await a.stop()

    info, ttl, stored, listed, exists_after, listed_after = asyncio.run(run())
    assert 120 < ttl <= 120 + 60 + 1  # the lifetime plus the slack, in Redis's own clock
    assert stored["expires"] == pytest.approx(info["expires"]) and "token_sha256" in stored and info["token"] not in json.dumps(stored)
    assert listed == [info["code"]]
    assert not exists_after and listed_after == []


def test_members_of_a_dead_replica_are_dropped_and_a_room_ended_elsewhere_ends_here(prefix):
    async def run():
        clock = ManualClock()
        a, b = await replicas(prefix, clock=clock)
        try:
            info = await a.create()
            room_a, room_b = await a.open(info["code"]), await b.open(info["code"])
            await room_b.join("instructor", info["token"])
            student = await room_a.join("student", None, "Ada")
            # replica b dies without a word: its heartbeat stops (its key expires; here: removed)
            b.bus._heartbeat.cancel()
            redis.Redis.from_url(REDIS_URL).delete(f"{prefix}replica:{b.bus.replica}")
            await a.sweep()
            after = await a.describe(info["code"])
            # another replica ends the room while this one misses the message (its record is simply gone)
            redis.Redis.from_url(REDIS_URL).delete(f"{prefix}room:{info['code']}")
            with pytest.raises(RoomError) as ended:
                await room_a.follow(student, False)
            messages = await drain(student)
            return after, ended.value.status, messages, room_a.ended
        finally:
            for registry in (a, b):
                await registry.stop()

    after, status, messages, ended = asyncio.run(run())
    assert after["students"] == 1 and not after["instructor_connected"] and after["idle_ends"] is not None
    assert status == 404 and ended == "gone"
    assert messages[-1]["type"] == "ended" and messages[-1]["reason"] == "gone"


def test_redis_going_away_is_reported_members_told_and_the_bus_reconnects():
    server = PrivateRedis()
    server.start()
    prefix = unique_prefix()

    async def run():
        (a,) = await replicas(prefix, 1, url=server.url)
        try:
            info = await a.create()
            room = await a.open(info["code"])
            student = await room.join("student", None, "Ada")
            server.stop()
            with pytest.raises(RoomError) as refused:
                await a.create()
            await wait_for_async(lambda: not a.bus.connected, 20)
            down = a.bus.status()
            server.start()  # a restarted Redis without persistence: the room's record is gone
            await wait_for_async(lambda: a.bus.connected, 20)
            await wait_for_async(lambda: room.ended is not None, 20)
            messages = await drain(student)
            fresh = await a.create()  # and new rooms work again
            return refused.value.status, down, messages, fresh
        finally:
            await a.stop()

    try:
        status, down, messages, fresh = asyncio.run(run())
    finally:
        server.stop()
    assert status == 503 and down["connected"] is False and "unreachable" in down["detail"]
    kinds = [(m["type"], m.get("status") or m.get("reason")) for m in messages]
    assert ("service", "unavailable") in kinds and ("service", "available") in kinds
    assert kinds[-1] == ("ended", "gone")
    assert fresh["code"]
