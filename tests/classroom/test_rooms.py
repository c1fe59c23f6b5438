"""Classroom rooms without a server: the registry, a room's rules, lifetimes on a manual clock, outboxes, the bus.

Each test runs its own event loop (``asyncio.run``); members are drained by
plain tasks standing in for sockets, or not at all (a stalled member).
"""

from __future__ import annotations

import asyncio
import json
import re

import pytest

from app.classroom.bus import Envelope, InMemoryBus
from app.classroom.rooms import ALPHABET, IDLE_TIMEOUT_S, MAX_LIFETIME_S, MEMBERS_DELAY_S, ManualClock, Outbox, RoomError, RoomRegistry, normalize_code


def run(coroutine):
    return asyncio.run(asyncio.wait_for(coroutine, 30))


def texts(member) -> list[dict]:
    """Everything pending in a member's outbox, as the socket would send it."""
    out = []
    while len(member.outbox):
        envelope = member.outbox._items.popleft()
        out.append(json.loads(member.text_of(envelope)))
    return out


def kinds(messages) -> list[str]:
    return [m["type"] for m in messages]


async def settle() -> None:
    """Let the room's members-list timer fire and its pump deliver what that published (a loaded machine may
    run both timers in one loop iteration: a few more turns of the loop let the pump catch up)."""
    await asyncio.sleep(MEMBERS_DELAY_S * 2)
    for _ in range(10):
        await asyncio.sleep(0)


async def room_with(registry=None, students=1):
    """A room with its instructor and ``students``; by default without the broadcast rate cap (the tests drive
    states back to back and expect one broadcast each)."""
    registry = registry or RoomRegistry(clock=ManualClock(), max_rate_hz=None)
    created = await registry.create()
    room = await registry.open(created["code"])
    instructor = await room.join("instructor", created["token"])
    members = []
    for i in range(students):
        registry.clock.advance(1.0)  # joined one after another: the members list is in joining order
        members.append(await room.join("student", name=f"s{i}"))
    await settle()
    return registry, created, room, instructor, members


# -- codes, tokens, creation --------------------------------------------------------------------------------
def test_codes_and_tokens():
    async def scenario():
        registry = RoomRegistry()
        rooms = [await registry.create() for _ in range(50)]
        return rooms
    rooms = run(scenario())
    for room in rooms:
        assert re.fullmatch(f"[{ALPHABET}]{{3}}-[{ALPHABET}]{{3}}", room["code"]), room["code"]
        assert not set(room["code"]) & set("01OI")
        assert len(room["token"]) == 22  # 16 random bytes, base64url
    assert len({r["code"] for r in rooms}) == 50 and len({r["token"] for r in rooms}) == 50
    assert normalize_code(" k7q 2mx ") == "K7Q-2MX" and normalize_code("K7Q-2M") is None and normalize_code(7) is None


def test_only_the_digest_of_the_token_is_kept():
    async def scenario():
        registry = RoomRegistry()
        created = await registry.create()
        return created, await registry.bus.get_state(created["code"])
    created, record = run(scenario())
    assert created["token"] not in json.dumps(record)


def test_room_cap_per_process():
    async def scenario():
        registry = RoomRegistry(max_rooms=3)
        for _ in range(3):
            await registry.create()
        with pytest.raises(RoomError) as refused:
            await registry.create()
        return refused.value
    assert run(scenario()).status == 503


# -- joining and driving ------------------------------------------------------------------------------------
def test_join_welcome_members_and_late_joiner_state():
    async def scenario():
        registry, created, room, instructor, (early,) = await room_with()
        welcome = texts(instructor)
        await room.drive(instructor, {"robot": "planar-2r", "q": [0.1, 0.2], "step": "Forward kinematics"})
        await settle()
        registry.clock.advance(1.0)
        late = await room.join("student", name="  Late\x00 \n comer  ")
        await settle()
        return welcome, texts(instructor), texts(early), texts(late), late
    welcome, instructor, early, late_messages, late = run(scenario())
    assert welcome[0]["type"] == "welcome" and welcome[0]["role"] == "instructor"
    members = [m for m in welcome + instructor if m["type"] == "members"]
    assert members[-1]["students"] == 2 and [m["name"] for m in members[-1]["members"]] == ["Instructor", "s0", "Late comer"]
    assert kinds(early) == ["welcome", "state"]  # students never get the members list
    assert kinds(late_messages) == ["welcome", "state"]
    state = late_messages[1]
    assert state["seq"] == 1 and state["robot"] == "planar-2r" and state["q"] == [0.1, 0.2] and state["step"] == "Forward kinematics"
    assert late.name == "Late comer"


def test_merge_rules():
    async def scenario():
        _, _, room, instructor, (follower,) = await room_with()
        texts(follower)
        await room.drive(instructor, {"robot": "planar-2r", "q": [0.1, 0.2], "camera": {"position": [1, 2, 3], "up": [0, 0, 1]}})
        await room.drive(instructor, {"camera": {"position": [4, 5, 6]}, "view": {"frames": False}})
        await room.drive(instructor, {"step": 3, "view": {"ellipsoid": True}})
        await room.drive(instructor, {"step": None})
        await room.drive(instructor, {"robot": "scara"})  # a new robot drops the old q
        await settle()
        return texts(follower)
    first, second, third, fourth, fifth = run(scenario())
    assert second["q"] == [0.1, 0.2] and second["camera"] == {"position": [4, 5, 6], "up": [0, 0, 1]}
    assert third["view"] == {"frames": False, "ellipsoid": True} and third["step"] == 3
    assert "step" not in fourth
    assert fifth["robot"] == "scara" and "q" not in fifth and fifth["robot_rev"] == 2
    assert [m["seq"] for m in (first, second, third, fourth, fifth)] == [1, 2, 3, 4, 5]


def test_a_fast_driver_is_merged_to_the_rate_cap():
    """Back-to-back states at the 60 Hz cap: a burst of 5 goes out one by one, the rest as one merged state."""
    async def scenario():
        registry = RoomRegistry(clock=ManualClock())
        _, _, room, instructor, (alice,) = await room_with(registry)
        texts(alice)
        seqs = [await room.drive(instructor, {"robot": "planar-2r", "q": [0.0, 0.0], "camera": {"up": [0, 0, 1]}})]
        seqs += [await room.drive(instructor, {"q": [0.01 * k, 0.0]}) for k in range(1, 5)]
        seqs.append(await room.drive(instructor, {"q": [0.1, 0.0], "camera": {"position": [1, 2, 3]}}))
        seqs.append(await room.drive(instructor, {"step": 2, "view": {"frames": False}}))
        seqs.append(await room.drive(instructor, {"q": [0.3, 0.0], "step": None}))
        await room.hand(instructor, alice.id)
        seqs.append(await room.drive(alice, {"view": {"ellipsoid": True}}))
        await asyncio.sleep(0.1)
        await settle()
        sent = [m for m in texts(alice) if m["type"] == "state"]
        # a delegate's pending state is dropped when control moves before its slot
        room._tokens, room._token_time = 0.0, asyncio.get_running_loop().time()  # no slot free now
        await room.drive(alice, {"q": [1.0, 1.0]})
        await room.take_back(instructor)
        await asyncio.sleep(0.1)
        await settle()
        return seqs, sent, [m for m in texts(alice) if m["type"] == "state"]
    seqs, states, after = run(scenario())
    assert seqs == [1, 2, 3, 4, 5, None, None, None, None]
    assert [s["seq"] for s in states] == [1, 2, 3, 4, 5, 6] and after == []
    merged = states[-1]
    assert merged["q"] == [0.3, 0.0] and "step" not in merged and merged["camera"] == {"up": [0, 0, 1], "position": [1, 2, 3]}
    assert merged["view"] == {"frames": False, "ellipsoid": True} and merged["driver"] != states[0]["driver"]  # alice's came last


def test_robot_only_when_the_member_lacks_it():
    async def scenario():
        _, _, room, instructor, (follower,) = await room_with()
        texts(follower)
        await room.drive(instructor, {"robot": "planar-2r", "q": [0.1, 0.2]})
        await room.drive(instructor, {"q": [0.2, 0.2]})
        await settle()
        sent = texts(follower)
        # conflation drops the state that changed the robot: the next one sent carries the new robot
        follower.outbox.limit = 1
        await room.drive(instructor, {"robot": "scara"})
        await room.drive(instructor, {"q": [0, 0, 0, 0]})
        await settle()
        return sent, texts(follower)
    sent, after = run(scenario())
    assert "robot" in sent[0] and "robot" not in sent[1] and sent[1]["robot_rev"] == 1
    assert len(after) == 1 and after[0]["robot"] == "scara" and after[0]["seq"] == 4


def test_only_the_token_holder_or_the_delegate_drives():
    async def scenario():
        registry, created, room, instructor, (alice, bob) = await room_with(students=2)
        with pytest.raises(RoomError) as wrong_token:
            await room.join("instructor", "not-the-token")
        with pytest.raises(RoomError) as no_token:
            await room.join("instructor")
        with pytest.raises(RoomError) as student_drives:
            await room.drive(alice, {"q": [0, 0]})
        with pytest.raises(RoomError) as student_hands:
            await room.hand(alice, alice.id)
        with pytest.raises(RoomError) as unknown_target:
            await room.hand(instructor, "nobody")
        with pytest.raises(RoomError) as hand_to_instructor:
            await room.hand(instructor, instructor.id)
        await room.hand(instructor, alice.id)
        await settle()
        bob_saw = texts(bob)  # (a pending control message is replaced by a newer one: read it now)
        await room.drive(alice, {"robot": "planar-2r", "q": [0.5, 0.5]})
        await room.drive(instructor, {"q": [0.6, 0.5]})  # the instructor can always drive
        with pytest.raises(RoomError) as other_student:
            await room.drive(bob, {"q": [0, 0]})
        await room.take_back(instructor)
        with pytest.raises(RoomError) as after_take_back:
            await room.drive(alice, {"q": [0, 0]})
        await settle()
        return [e.value for e in (wrong_token, no_token, student_drives, student_hands, unknown_target, hand_to_instructor,
                                  other_student, after_take_back)], bob_saw + texts(bob), alice.id
    errors, bob_saw, alice_id = run(scenario())
    assert [e.status for e in errors] == [403, 403, 403, 403, 404, 422, 403, 403]
    assert errors[0].close_code == 4403 and errors[0].loc == ["token"]
    controls = [m for m in bob_saw if m["type"] == "control"]
    assert controls[0]["delegate"] == alice_id and controls[0]["delegate_name"] == "s0" and controls[-1]["delegate"] is None
    states = [m for m in bob_saw if m["type"] == "state"]
    assert [(s["seq"], s["driver"] == alice_id) for s in states] == [(1, True), (2, False)]  # nothing refused was broadcast


def test_a_delegate_leaving_gives_control_back():
    async def scenario():
        _, _, room, instructor, (alice, bob) = await room_with(students=2)
        await room.hand(instructor, alice.id)
        await room.leave(alice)
        await settle()
        record = await room.bus.get_state(room.code)
        return record, texts(bob)
    record, bob_saw = run(scenario())
    assert "delegate" not in record
    assert [m["delegate"] for m in bob_saw if m["type"] == "control"][-1] is None


def test_follow_shows_in_the_members_list():
    async def scenario():
        _, _, room, instructor, (alice, bob) = await room_with(students=2)
        texts(instructor)
        await room.follow(alice, False)
        await settle()
        return texts(instructor), alice.id
    seen, alice_id = run(scenario())
    members = [m for m in seen if m["type"] == "members"][-1]
    assert members["following"] == 1 and members["students"] == 2
    assert {m["id"]: m["follow"] for m in members["members"]}[alice_id] is False


def test_members_burst_gives_one_list():
    async def scenario():
        _, _, room, instructor, _ = await room_with(students=0)
        texts(instructor)
        for i in range(40):
            await room.join("student", name=f"n{i}")
        await settle()
        return texts(instructor)
    lists = [m for m in run(scenario()) if m["type"] == "members"]
    assert len(lists) == 1 and lists[0]["students"] == 40


def test_room_full():
    async def scenario():
        registry = RoomRegistry(max_members=3)
        created = await registry.create()
        room = await registry.open(created["code"])
        for _ in range(3):
            await room.join("student")
        with pytest.raises(RoomError) as full:
            await room.join("student")
        return full.value
    assert run(scenario()).close_code == 4503


# -- lifetimes ----------------------------------------------------------------------------------------------
def test_idle_room_ends_20_minutes_after_the_instructor_left():
    async def scenario():
        clock = ManualClock()
        registry, created, room, instructor, (alice,) = await room_with(RoomRegistry(clock=clock))
        clock.advance(2 * 3600)  # an instructor connected keeps the room alive
        assert await registry.sweep() == []
        await room.leave(instructor)
        clock.advance(IDLE_TIMEOUT_S - 1)
        assert await registry.sweep() == []
        clock.advance(2)
        ended = await registry.sweep()
        later = await registry.open(created["code"])
        return ended, created["code"], texts(alice), alice.outbox.closed, later
    ended, code, alice_saw, closed, later = run(scenario())
    assert ended == [code] and later is None and closed
    assert alice_saw[-1] == {"type": "ended", "reason": "idle", "detail": "no instructor for 20 min"}


def test_a_room_nobody_joined_ends_when_idle():
    async def scenario():
        clock = ManualClock()
        registry = RoomRegistry(clock=clock)
        created = await registry.create()
        clock.advance(IDLE_TIMEOUT_S + 1)
        return await registry.sweep() == [created["code"]], await registry.open(created["code"])
    ended, later = run(scenario())
    assert ended and later is None


def test_lifetime_cap_even_with_an_instructor():
    async def scenario():
        clock = ManualClock()
        registry, created, room, instructor, (alice,) = await room_with(RoomRegistry(clock=clock))
        clock.advance(MAX_LIFETIME_S)
        with pytest.raises(RoomError) as drive:  # found at the next message, before any sweep
            await room.drive(instructor, {"q": [0, 0]})
        return drive.value, texts(alice)
    error, alice_saw = run(scenario())
    assert error.status == 404 and error.close_code == 4404
    assert alice_saw[-1]["type"] == "ended" and alice_saw[-1]["reason"] == "expired"


def test_instructor_ends_and_shutdown_ends():
    async def scenario():
        registry, created, room, instructor, (alice,) = await room_with()
        with pytest.raises(RoomError):
            await room.close(alice)
        await room.close(instructor)
        with pytest.raises(RoomError) as join_after:
            await room.join("student")
        closed = texts(alice)[-1]
        registry2, _, _, _, (bob,) = await room_with()
        await registry2.stop()
        return closed, join_after.value.status, texts(bob)[-1], registry2.rooms
    closed, status, restart, left = run(scenario())
    assert closed["reason"] == "closed" and status == 404
    assert restart["reason"] == "restart" and left == {}


# -- fan-out --------------------------------------------------------------------------------------------------
def test_a_stalled_member_does_not_block_the_others():
    """100 states while one member never reads: the others get all of them, in order; the stalled outbox stays bounded."""
    async def scenario():
        _, _, room, instructor, members = await room_with(students=5)
        stalled, healthy = members[0], members[1:]
        received: dict[str, list[int]] = {m.id: [] for m in healthy}

        async def socket(member):
            async for text in member.texts():
                message = json.loads(text)
                if message["type"] == "state":
                    received[member.id].append(message["seq"])
                await asyncio.sleep(0)

        readers = [asyncio.create_task(socket(m)) for m in healthy]
        for k in range(100):
            await room.drive(instructor, {"robot": "planar-2r", "q": [k / 100, 0]})
            await asyncio.sleep(0.001)
        await settle()
        pending = list(stalled.outbox._items)
        for m in healthy:
            await room.leave(m)
        await asyncio.gather(*readers)
        return received, pending, stalled.outbox, room.conflated()
    received, pending, outbox, conflated = run(scenario())
    for seqs in received.values():
        assert seqs == list(range(1, 101))
    assert len(pending) <= outbox.limit
    states = [e for e in pending if e.kind == "state"]
    assert states[-1].seq == 100 and outbox.conflated == 100 - len(states) and conflated >= outbox.conflated


def test_outbox_rules():
    async def scenario():
        box = Outbox(limit=3)
        for seq in (1, 2, 3):
            box.put(Envelope("state", f"s{seq}", seq=seq))
        box.put(Envelope("state", "s2 again", seq=2))  # not newer: ignored
        box.put(Envelope("problem", "p"))  # a full outbox drops replies
        box.put(Envelope("members", "m1", audience="instructors"))
        box.put(Envelope("members", "m2", audience="instructors"))  # the newest list replaces a pending one
        box.put(Envelope("state", "s4", seq=4))  # full: pending states give way to the newest
        box.close()
        box.put(Envelope("state", "s5", seq=5))  # closed: ignored
        out = []
        while (envelope := await box.get()) is not None:
            out.append(envelope.text)
        return out, box
    out, box = run(scenario())
    assert out == ["m2", "s4"] and box.conflated == 3 and box.dropped == 1


def test_in_memory_bus():
    async def scenario():
        bus = InMemoryBus()
        assert await bus.create("K7Q-2MX", {"a": 1, "gone": None}) and not await bus.create("K7Q-2MX", {})
        assert await bus.set_state("NOP-E22", {"a": 1}) is None
        record = await bus.set_state("K7Q-2MX", {"b": 2, "a": None})
        before = Envelope("state", "{}", seq=1)
        await bus.publish("K7Q-2MX", before)  # nobody subscribed yet: lost
        subscription = bus.subscribe("K7Q-2MX")
        after = Envelope("state", '{"x":1}', seq=2, robot_rev=1, slim='{"y":1}')
        await bus.publish("K7Q-2MX", after)
        subscription.close()
        got = [e async for e in subscription]
        seqs = [await bus.next_seq("K7Q-2MX") for _ in range(3)]
        await bus.delete("K7Q-2MX")
        return record, got, seqs, await bus.get_state("K7Q-2MX"), await bus.codes(), after
    record, got, seqs, gone, codes, after = run(scenario())
    assert record == {"b": 2} and got == [after] and seqs == [1, 2, 3] and gone is None and codes == []
    assert Envelope.from_wire(after.to_wire()) == after


# -- the stage: a burst of joins at one state is rendered once ----------------------------------------------
class CountingStage:
    """A stand-in for app.viewer.stage.RoomStage: 'renders' a state by marking it, counting the renders."""

    def __init__(self, room):
        self.renders: list[int | None] = []
        self.pages: set = set()

    async def render(self, envelope: Envelope) -> Envelope:
        self.renders.append(envelope.seq)
        await asyncio.sleep(0.01)  # the stage's thread takes a while: more joins queue meanwhile
        return Envelope(envelope.kind, envelope.text[:-1] + ',"evaluated":true}', envelope.audience, envelope.seq, envelope.robot_rev)

    def add(self, page) -> None:
        self.pages.add(page)

    def remove(self, page) -> None:
        self.pages.discard(page)

    def close(self) -> None:
        pass


def test_followers_joining_at_one_state_share_one_render_of_it():
    stages: list[CountingStage] = []

    def make(room):
        stages.append(CountingStage(room))
        return stages[-1]

    async def scenario():
        registry = RoomRegistry(clock=ManualClock(), max_rate_hz=None, stages=make)
        created = await registry.create()
        room = await registry.open(created["code"])
        instructor = await room.join("instructor", created["token"])
        seq = await room.drive(instructor, {"robot": "planar-2r", "q": [0.1, 0.2]})
        followers = [await room.join("student", name=f"s{i}", page=object()) for i in range(20)]
        await asyncio.sleep(0.3)
        later = await room.drive(instructor, {"q": [0.3, 0.4]})
        await asyncio.sleep(0.3)
        return seq, later, stages[0].renders, [texts(m) for m in followers]

    seq, later, renders, received = run(scenario())
    assert renders.count(seq) <= 2, renders  # the first join's render, then one for the 19 that queued meanwhile
    assert renders.count(later) == 1
    for messages in received:
        states = [m for m in messages if m["type"] == "state"]
        assert [m["seq"] for m in states] == [seq, later] and all(m.get("evaluated") is True for m in states)


# -- fan-outs that write straight to a member's socket (app.api.wire) ---------------------------------------------
class RecordingWire:
    """The two calls Member.post makes of an app.api.wire.Wire, recording the frames (tests/api/test_wire.py checks
    the real one against uvicorn)."""

    def __init__(self):
        self.open = True
        self.frames: list[bytes] = []

    def writable(self) -> bool:
        return self.open

    def write(self, frame: bytes) -> None:
        self.frames.append(frame)

    @staticmethod
    def text_frame(text: str) -> bytes:
        return text.encode()


def state(seq: int) -> Envelope:
    return Envelope("state", json.dumps({"type": "state", "seq": seq}), seq=seq)


def test_a_post_writes_at_once_in_order_and_behind_what_the_sender_holds():
    from app.classroom.rooms import Member

    async def scenario():
        member = Member("m1", "student", "Ada", 0.0)
        member.wire = RecordingWire()
        frames: dict[str, bytes] = {}
        member.post(state(1), frames)
        member.post(state(2), frames)
        assert [json.loads(f)["seq"] for f in member.wire.frames] == [1, 2] and len(member.outbox) == 0
        member.wire.open = False  # the peer stopped reading: the outbox takes them, with its conflation
        member.post(state(3), frames)
        member.post(state(4), frames)
        assert len(member.outbox) == 2
        texts = member.texts()
        held = await texts.__anext__()  # the sender task holds state 3 and has not written it yet
        assert json.loads(held)["seq"] == 3 and member.sending
        member.wire.open = True
        member.post(state(5), frames)
        assert [json.loads(f)["seq"] for f in member.wire.frames] == [1, 2]  # nothing jumps ahead of the held one
        assert json.loads(await texts.__anext__())["seq"] == 4  # the sender goes on in order
        assert json.loads(await texts.__anext__())["seq"] == 5
        member.post(state(5), frames)  # a seq it already has is not sent again, as Outbox.put
        assert len(member.outbox) == 0
        await texts.aclose()

    asyncio.run(scenario())
