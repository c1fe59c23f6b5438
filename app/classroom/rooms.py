"""Classroom rooms: an instructor drives, every student's page follows (pure asyncio, no web framework).

A :class:`RoomRegistry` creates rooms (a short code to type or scan, a
128-bit instructor token) and opens this process's view of a room,
:class:`Room`, which joins members, checks who may drive, merges the
driver's states and fans every message out to its members.  Everything other
processes would need lives in the :class:`~app.classroom.bus.RoomBus` (the
room's record and channel), so replicas can share rooms.

Each member has an :class:`Outbox` drained by its own socket's sender: a slow
or stalled member never slows the room or the others.  The outbox is bounded:
``members`` and ``control`` messages replace any pending one of their kind; a
state arriving at a full outbox replaces every pending state (the latest
state wins, the member sees a gap in ``seq``).  Each message is encoded as
JSON once and the same text goes to every member.  A room broadcasts at most
:data:`MAX_RATE_HZ` states a second: a driver sending faster has its states
merged (nothing lost: the same state as applying them one by one); short
bursts of :data:`RATE_BURST` go out one by one.

Lifetime: a room ends :data:`MAX_LIFETIME_S` after creation, or
:data:`IDLE_TIMEOUT_S` after its last instructor socket closed (or after
creation if no instructor ever joined), whichever comes first; the
instructor may end it at once.  Times come from an injectable :class:`Clock`.
docs/rooms.md ("Classroom rooms") documents the protocol.
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import hmac
import json
import logging
import math
import secrets
import unicodedata
from collections import deque
from collections.abc import AsyncIterator
from dataclasses import dataclass, field
from typing import Any

from app.classroom.bus import Envelope, InMemoryBus, RoomBus, RoomError

log = logging.getLogger("dhlab.classroom")

ALPHABET = "23456789ABCDEFGHJKLMNPQRSTUVWXYZ"  # no 0/O, 1/I: read off a projector without doubt
CODE_LENGTH = 6  # 32^6 ≈ 10^9 codes, shown as K7Q-2MX
MAX_LIFETIME_S = 3 * 3600.0
IDLE_TIMEOUT_S = 20 * 60.0
SWEEP_INTERVAL_S = 30.0
OUTBOX_LIMIT = 32  # about a second of states at 30 Hz before a slow member's pending states are conflated
MAX_MEMBERS = 500
MAX_RATE_HZ = 60.0  # states a room broadcasts a second at most, on average; faster drivers are merged
RATE_BURST = 5  # a late send and the next one (sender jitter) still go out one by one
MAX_ROOMS = 200  # per process
SUBSCRIBE_TIMEOUT_S = 10.0
STAGE_BACKLOG = 30  # states waiting for the stage (a second at 30 Hz) before it skips to the latest
MEMBERS_DELAY_S = 0.05  # a burst of joins gives the instructor one members list
NAME_MAX = 40
TITLE_MAX = 100
STATE_KEYS = ("robot", "q", "step", "camera", "view")
ALWAYS_CONFLATED = frozenset({"members", "control"})
MEMBER = "member:"
STATE = "state."
ENDED_DETAIL = {
    "expired": f"the room reached its lifetime of {MAX_LIFETIME_S / 3600:g} h",
    "idle": f"no instructor for {IDLE_TIMEOUT_S / 60:g} min",
    "closed": "the instructor ended the room",
    "restart": "the server stopped; rooms live in its memory",
    "gone": "the room has ended (ended on another server, or its record is gone)",
}
BUS_TEXT = {"unavailable": "the room service is unreachable; states will resume when it is back",
            "available": "the room service is back"}


class Clock:
    """Epoch seconds that never go backwards: the wall clock at start-up plus monotonic time since."""

    def __init__(self) -> None:
        import time

        self._monotonic = time.monotonic
        self._offset = time.time() - time.monotonic()

    def now(self) -> float:
        return self._monotonic() + self._offset

    def epoch_ms(self) -> float:
        return round(self.now() * 1000.0, 1)


class ManualClock(Clock):
    """A clock that moves only when told (tests of lifetimes)."""

    def __init__(self, start: float = 1_700_000_000.0) -> None:
        self.t = start

    def now(self) -> float:
        return self.t

    def advance(self, seconds: float) -> None:
        self.t += seconds


def normalize_code(text: Any) -> str | None:
    """``k7q2mx``, ``K7Q 2MX`` → ``K7Q-2MX``; None for anything that cannot be a room code.

    >>> normalize_code("k7q-2mx"), normalize_code("K7Q2M0")
    ('K7Q-2MX', None)
    """
    if not isinstance(text, str) or len(text) > 16:
        return None
    raw = "".join(ch for ch in text.upper() if ch not in "- ")
    if len(raw) != CODE_LENGTH or any(ch not in ALPHABET for ch in raw):
        return None
    return f"{raw[:3]}-{raw[3:]}"


def new_code() -> str:
    return normalize_code("".join(secrets.choice(ALPHABET) for _ in range(CODE_LENGTH)))


def token_digest(token: str) -> str:
    return hashlib.sha256(token.encode("utf-8", "surrogatepass")).hexdigest()


def encode(message: dict[str, Any]) -> str:
    return json.dumps(message, separators=(",", ":"), allow_nan=False)


def clean_name(name: Any, limit: int = NAME_MAX) -> str | None:
    """A display name (a student's, a room's title): printable, single-spaced, at most ``limit`` characters."""
    if not isinstance(name, str):
        return None
    printable = "".join(ch if unicodedata.category(ch)[0] != "C" else " " for ch in name)
    cleaned = " ".join(printable.split())[:limit].strip()
    return cleaned or None


class Outbox:
    """One member's pending messages: bounded, conflating (see the module docstring), drained by one task."""

    def __init__(self, limit: int = OUTBOX_LIMIT):
        self.limit = limit
        self._items: deque[Envelope] = deque()
        self._ready = asyncio.Event()
        self.closed = False
        self.last_seq = 0
        self.conflated = 0  # states replaced before they were sent
        self.dropped = 0  # problem replies dropped at a full outbox

    def __len__(self) -> int:
        return len(self._items)

    def put(self, envelope: Envelope) -> None:
        if self.add(envelope):
            self.wake()

    def add(self, envelope: Envelope) -> bool:
        """Queue ``envelope`` by the outbox's rules without waking its sender; whether anything was queued."""
        if self.closed:
            return False
        kind = envelope.kind
        if kind == "state" and envelope.seq is not None:
            if envelope.seq <= self.last_seq:
                return  # already queued (a late joiner's first state and the same broadcast)
            self.last_seq = envelope.seq
        full = len(self._items) >= self.limit
        if kind in ALWAYS_CONFLATED or (kind == "state" and full):
            self._remove(kind)
        elif full and kind == "problem":
            self.dropped += 1
            return False
        self._items.append(envelope)
        return True

    def wake(self) -> None:
        self._ready.set()

    def take(self) -> Envelope | None:
        """The next message now, without waiting (None if there is none)."""
        return self._items.popleft() if self._items else None

    def _remove(self, kind: str) -> None:
        kept = deque(e for e in self._items if e.kind != kind)
        if kind == "state":
            self.conflated += len(self._items) - len(kept)
        self._items = kept

    def rewind(self, seq: int) -> None:
        """Accept the state ``seq`` again (a member staged anew gets it once more, evaluated)."""
        self.last_seq = min(self.last_seq, seq - 1)

    def close(self) -> None:
        self.closed = True
        self._ready.set()

    async def get(self) -> Envelope | None:
        """The next message, or None once the outbox is closed and empty."""
        while not self._items:
            if self.closed:
                return None
            self._ready.clear()
            await self._ready.wait()
        return self._items.popleft()


@dataclass(eq=False)
class Member:
    id: str
    role: str  # "instructor" (holds the token) or "student"
    name: str
    joined_at: float
    follow: bool = True
    outbox: Outbox = field(default_factory=Outbox)
    robot_rev: int | None = None  # the robot revision of the last state sent to this member
    replica: str | None = None  # the process serving this member, when replicas share the bus
    close_code: int = 1000  # how its socket closes once its outbox is done (1012: this replica is stopping)
    page: Any = None  # the member's page session, if it said which (its states then come evaluated by the room's stage)
    staged: bool = False  # this member gets the stage's evaluated states (a following student with a page session)
    wire: Any = None  # its socket's raw output (app.api.wire.Wire) when fan-outs may write frames straight to it
    sending: bool = False  # its sender task holds a message it has not written yet

    def info(self) -> dict[str, Any]:
        info = {"name": self.name, "role": self.role, "follow": self.follow, "joined": self.joined_at}
        return {**info, "replica": self.replica} if self.replica else info

    def reply(self, message: dict[str, Any]) -> None:
        """A message for this member alone (a problem, a pong)."""
        self.outbox.put(Envelope(str(message.get("type")), encode(message)))

    def text_of(self, envelope: Envelope) -> str:
        """The text to send: a state without its robot when this member already has that robot."""
        if envelope.kind != "state":
            return envelope.text
        if envelope.slim is not None and envelope.robot_rev == self.robot_rev:
            return envelope.slim
        self.robot_rev = envelope.robot_rev
        return envelope.text

    def post(self, envelope: Envelope, frames: dict[str, bytes]) -> None:
        """Queue ``envelope`` as :meth:`Outbox.put` does and, while the socket takes frames as they come, write
        what is queued at once, in the fan-out's own pass, instead of waking the sender task (see app.api.wire).
        ``frames``: the fan-out's encoded frames by text, shared by all its members."""
        if not self.outbox.add(envelope):
            return
        if self.wire is None or self.sending or not self._write_queued(frames):
            self.outbox.wake()

    def _write_queued(self, frames: dict[str, bytes]) -> bool:
        """Write the queued messages, in order, while the wire is writable; whether none is left."""
        wire = self.wire
        while wire.writable():
            envelope = self.outbox.take()
            if envelope is None:
                return True
            text = self.text_of(envelope)
            frame = frames.get(text)
            if frame is None:
                frame = frames[text] = wire.text_frame(text)
            wire.write(frame)
        return False

    async def texts(self) -> AsyncIterator[str]:
        """The sender task's messages; while it holds one it has not written, fan-outs queue behind it."""
        while (envelope := await self.outbox.get()) is not None:
            self.sending = True
            yield self.text_of(envelope)
            self.sending = False


class Room:
    """This process's view of one room: its local members and the pump from the room's channel to them."""

    def __init__(self, registry: RoomRegistry, code: str):
        self.registry = registry
        self.bus = registry.bus
        self.clock = registry.clock
        self.code = code
        self.members: dict[str, Member] = {}
        self.ended: str | None = None
        self._gone_conflated = 0
        self._members_task: asyncio.Task | None = None
        self._pending: list[tuple[Member, dict[str, Any]]] = []  # states waiting for the next broadcast slot
        self._flush: asyncio.Task | None = None
        self._tokens = float(registry.rate_burst)
        self._token_time = -math.inf
        self.stage: Any = None  # this process's shared evaluation and 3D scene for the staged members (see _restage)
        # states waiting for the stage: (state, the one member it is for or None for all, re-sent though already delivered)
        self._staging: deque[tuple[Envelope, Member | None, bool]] = deque()
        self._staging_ready = asyncio.Event()
        self._stage_task: asyncio.Task | None = None
        self._subscription = self.bus.subscribe(code)
        self._pump = asyncio.create_task(self._run(), name=f"room {code}")

    # -- members ------------------------------------------------------------------------------------
    async def join(self, role: Any, token: Any = None, name: Any = None, page: Any = None) -> Member:
        record = await self._live_record()
        if role == "instructor":
            if not isinstance(token, str) or not hmac.compare_digest(token_digest(token), record["token_sha256"]):
                raise RoomError(403, "this is not the instructor token of the room", ["token"])
        elif role != "student":
            raise RoomError(422, "role must be 'instructor' or 'student'", ["role"])
        present = [key for key in record if key.startswith(MEMBER)]
        if len(present) >= self.registry.max_members:
            raise RoomError(503, f"the room is full ({self.registry.max_members} members)", ["role"])
        display = "Instructor" if role == "instructor" else clean_name(name) or f"Student {len(present) + 1}"
        member = Member(secrets.token_hex(4), role, display, self.clock.now(), outbox=Outbox(self.registry.outbox_limit),
                        replica=self.bus.replica, page=page if role == "student" else None)
        fields: dict[str, Any] = {MEMBER + member.id: member.info()}
        if role == "instructor":
            fields["instructor_left"] = None
        record = await self.bus.set_state(self.code, fields)
        if record is None or self.ended:
            raise RoomError(404, "this room has ended", ["code"])
        self.members[member.id] = member
        member.outbox.put(Envelope("welcome", encode(self._welcome(member, record))))
        self._restage(member, record)
        if "state_text" in record and not member.staged:  # a late joiner gets the current state at once
            member.outbox.put(_current_state(record))
        self._members_changed()
        return member

    async def leave(self, member: Member) -> None:
        if self.members.pop(member.id, None) is None:
            return
        self._unstage(member)
        member.outbox.close()
        self._gone_conflated += member.outbox.conflated
        record = None if self.ended else await self.bus.get_state(self.code)
        if record is None:
            return
        fields: dict[str, Any] = {MEMBER + member.id: None}
        if record.get("delegate") == member.id:
            fields["delegate"] = None
        if member.role == "instructor" and not any(
                key != MEMBER + member.id and value["role"] == "instructor" for key, value in _members(record)):
            fields["instructor_left"] = self.clock.now()
        await self.bus.set_state(self.code, fields)
        if "delegate" in fields:
            await self._publish_control(None, record)
        self._members_changed()

    async def follow(self, member: Member, on: bool) -> None:
        member.follow = on
        record = await self.bus.set_state(self.code, {MEMBER + member.id: member.info()})
        if record is None:  # ended elsewhere (another replica) and its message missed here
            self._finish(_ended("gone"))
            raise RoomError(404, "this room has ended", ["code"])
        self._restage(member, record)
        self._members_changed()

    # -- the stage: one evaluation and one 3D scene per room state for this process's following pages ----------
    def _restage(self, member: Member, record: dict[str, Any]) -> None:
        """Stage ``member`` if it follows with a page session (and does not drive), else give its page back.

        A newly staged member gets the current state evaluated by the stage."""
        should = (member.page is not None and member.follow and member.id != record.get("delegate")
                  and self.registry.stages is not None and self.ended is None)
        if should == member.staged:
            return
        if not should:
            self._unstage(member)
            return
        if self.stage is None:
            self.stage = self.registry.stages(self)
            self._stage_task = asyncio.create_task(self._run_stage(), name=f"room {self.code} stage")
        member.staged = True
        self.stage.add(member.page)
        if "state_text" in record:
            self._staging.append((_current_state(record), member, True))
            self._staging_ready.set()

    async def refresh_staged(self) -> None:
        """The stage learnt more (the robot's named singular sets): every staged member gets the current state again."""
        record = await self.bus.get_state(self.code)
        if record is None or "state_text" not in record:
            return
        self._staging.append((_current_state(record), None, True))
        self._staging_ready.set()

    async def _restage_all(self) -> None:
        try:
            record = await self.bus.get_state(self.code)
        except RoomError:
            return
        if record is not None:
            for member in list(self.members.values()):
                self._restage(member, record)

    def _unstage(self, member: Member) -> None:
        if not member.staged:
            return
        member.staged = False
        if self.stage is not None:
            self.stage.remove(member.page)

    def _stage_state(self, envelope: Envelope) -> None:
        """Queue a broadcast state for the stage; when it falls behind, only the latest waits (the staged members
        then see a gap in seq, as a slow member does)."""
        if len(self._staging) >= STAGE_BACKLOG:
            self._staging = deque(item for item in self._staging if item[1] is not None)  # catch-up renders stay
        self._staging.append((envelope, None, False))
        self._staging_ready.set()

    async def _run_stage(self) -> None:
        """Render each queued state once (off the event loop, in the stage) and give the same text to every
        staged member; if the stage fails, the members get the plain state (their pages evaluate it)."""
        while True:
            while not self._staging:
                self._staging_ready.clear()
                await self._staging_ready.wait()
            envelope, target, again = self._staging.popleft()
            targets = self._same_state_queued(envelope, {target} if target is not None else None, again)
            try:
                rendered = await self.stage.render(envelope)
            except asyncio.CancelledError:
                raise
            except Exception:  # noqa: BLE001 - logged; the pages fall back to evaluating on their own sessions
                log.exception("room %s: the stage could not render state %s", self.code, envelope.seq)
                rendered = envelope
            frames: dict[str, bytes] = {}
            for member in (list(targets) if targets is not None else list(self.members.values())):
                if member.staged and self.members.get(member.id) is member:
                    if again:  # the member has this state already (plain, or evaluated before the stage knew more)
                        if member.outbox.last_seq > (envelope.seq or 0):
                            continue  # a newer state has reached it since: never step a page back
                        member.outbox.rewind(envelope.seq or 0)
                    member.post(rendered, frames)

    def _same_state_queued(self, envelope: Envelope, targets: set[Member] | None, again: bool) -> set[Member] | None:
        """Take the other queued renders of ``envelope``'s state (a burst of joins queues one per member) out of the
        queue: one render serves them all.  The members it goes to, None for every staged member."""
        if envelope.seq is None:
            return targets
        kept: deque = deque()
        for item in self._staging:
            if item[0].seq == envelope.seq and item[2] == again:
                targets = None if targets is None or item[1] is None else targets | {item[1]}
            else:
                kept.append(item)
        self._staging = kept
        return targets

    def _close_stage(self) -> None:
        if self._stage_task is not None:
            self._stage_task.cancel()
        if self.stage is not None:
            self.stage.close()
            self.stage = None

    # -- driving ------------------------------------------------------------------------------------
    async def ensure_driver(self, member: Member) -> dict[str, Any]:
        """The room's record if ``member`` may drive; RoomError 403 otherwise."""
        record = await self._live_record()
        if member.role != "instructor" and record.get("delegate") != member.id:
            raise RoomError(403, "only the instructor, or the student they handed control to, can drive the room")
        return record

    async def robot_spec(self) -> Any:
        """The robot of the merged state (a built-in id or a spec), or None."""
        record = await self.bus.get_state(self.code)
        return (record or {}).get(STATE + "robot")

    async def drive(self, member: Member, fields: dict[str, Any]) -> int | None:
        """Merge the driver's (validated) fields into the room's state and broadcast it; its seq, or None
        when the broadcast is deferred (see below).

        Fields are merged one level: ``camera`` and ``view`` key by key, the
        others replaced; a field set to None is removed; a new robot without
        a ``q`` removes the old q (the pages use the robot's home).  A room
        broadcasts at most ``max_rate_hz`` states a second: a state that comes
        sooner waits for the next slot, merged with any others that arrive
        meanwhile (the result is the same as applying them one by one)."""
        await self.ensure_driver(member)
        self._pending.append((member, fields))
        if self._flush is not None:
            return None
        wait = self._take_slot()
        if wait > 0:
            self._flush = asyncio.create_task(self._broadcast_later(wait))
            return None
        return await self._broadcast()

    def _take_slot(self) -> float:
        """A token bucket (``max_rate_hz``, bursts of ``rate_burst``): 0 if a broadcast may go now (and takes
        its token), else how long until one may."""
        rate = self.registry.max_rate_hz
        if not rate:
            return 0.0
        now = asyncio.get_running_loop().time()
        self._tokens = min(float(self.registry.rate_burst), self._tokens + (now - self._token_time) * rate)
        self._token_time = now
        if self._tokens >= 1.0:
            self._tokens -= 1.0
            return 0.0
        return (1.0 - self._tokens) / rate

    async def _broadcast_later(self, wait: float) -> None:
        while wait > 0:
            await asyncio.sleep(wait)
            wait = self._take_slot()
        self._flush = None
        with contextlib.suppress(RoomError):  # the room ended meanwhile
            await self._broadcast()

    async def _broadcast(self) -> int | None:
        pending, self._pending = self._pending, []
        record = await self._live_record()
        delegate = record.get("delegate")
        pending = [(m, f) for m, f in pending if m.role == "instructor" or m.id == delegate]  # control may have moved
        if not pending:
            return None
        state = {key: record[STATE + key] for key in STATE_KEYS if STATE + key in record}
        rev = record.get("robot_rev", 0)
        for _, fields in pending:
            if "robot" in fields and fields["robot"] != state.get("robot"):
                rev += 1
                if "q" not in fields:
                    state.pop("q", None)
            for key, value in fields.items():
                if value is None:
                    state.pop(key, None)
                elif key in ("camera", "view") and isinstance(state.get(key), dict):
                    state[key] = {**state[key], **value}
                else:
                    state[key] = value
        seq = await self.bus.next_seq(self.code)
        body = {"type": "state", "seq": seq, "sent_at": self.clock.epoch_ms(), "driver": pending[-1][0].id, "robot_rev": rev, **state}
        text = encode(body)
        slim = encode({key: value for key, value in body.items() if key != "robot"}) if "robot" in body else None
        updates: dict[str, Any] = {STATE + key: state.get(key) for key in STATE_KEYS}
        updates.update(state_text=text, robot_rev=rev)
        await self.bus.set_state(self.code, updates)
        await self.bus.publish(self.code, Envelope("state", text, seq=seq, robot_rev=rev, slim=slim))
        return seq

    # -- control (the token holder only) ------------------------------------------------------------
    async def hand(self, member: Member, to: Any) -> None:
        record = await self._instructor_record(member)
        target = record.get(MEMBER + to) if isinstance(to, str) else None
        if target is None:
            raise RoomError(404, "no member with this id in the room", ["to"])
        if target["role"] != "student":
            raise RoomError(422, "control is handed to a student (the instructor always drives)", ["to"])
        await self.bus.set_state(self.code, {"delegate": to})
        await self._publish_control(to, record)

    async def take_back(self, member: Member) -> None:
        record = await self._instructor_record(member)
        await self.bus.set_state(self.code, {"delegate": None})
        await self._publish_control(None, record)

    async def close(self, member: Member) -> None:
        await self._instructor_record(member)
        await self.end("closed")

    async def _instructor_record(self, member: Member) -> dict[str, Any]:
        record = await self._live_record()
        if member.role != "instructor":
            raise RoomError(403, "only the instructor (the token holder) can do this")
        return record

    async def _publish_control(self, delegate: str | None, record: dict[str, Any]) -> None:
        name = (record.get(MEMBER + delegate) or {}).get("name") if delegate else None
        body = {"type": "control", "delegate": delegate, "delegate_name": name}
        await self.bus.publish(self.code, Envelope("control", encode(body)))

    # -- lifetime -----------------------------------------------------------------------------------
    async def end(self, reason: str) -> None:
        """End the room everywhere: every member gets ``ended`` and its socket closes."""
        body = {"type": "ended", "reason": reason, "detail": ENDED_DETAIL.get(reason, reason)}
        envelope = Envelope("ended", encode(body))
        await self.bus.delete(self.code)
        await self.bus.publish(self.code, envelope)
        self._finish(envelope)

    async def _live_record(self) -> dict[str, Any]:
        record = None if self.ended else await self.bus.get_state(self.code)
        if record is None:
            self._finish(_ended("gone"))  # ended elsewhere (another replica) and its message missed here
            raise RoomError(404, "this room has ended (or the server restarted)", ["code"])
        reason = self.registry.expiry(record)
        if reason is not None:
            await self.end(reason)
            raise RoomError(404, f"this room has ended: {ENDED_DETAIL[reason]}", ["code"])
        return record

    def _welcome(self, member: Member, record: dict[str, Any]) -> dict[str, Any]:
        delegate = record.get("delegate")
        return {
            "type": "welcome", "room": self.code, "title": record.get("title"), "member": member.id, "role": member.role, "name": member.name,
            "delegate": delegate, "delegate_name": (record.get(MEMBER + delegate) or {}).get("name") if delegate else None,
            "expires_at": round(record["expires"] * 1000.0), "idle_timeout_s": self.registry.idle_s,
        }

    # -- fan-out ------------------------------------------------------------------------------------
    async def _run(self) -> None:
        try:
            async for envelope in self._subscription:
                if envelope.kind == "ended":
                    self._finish(envelope)
                    return
                if envelope.kind == "service":
                    await self._bus_status(envelope.text)
                    continue
                instructors_only = envelope.audience == "instructors"
                staged = False
                frames: dict[str, bytes] = {}
                for member in list(self.members.values()):
                    if envelope.kind == "state" and member.staged:
                        staged = True
                    elif not instructors_only or member.role == "instructor":
                        member.post(envelope, frames)
                if staged:
                    self._stage_state(envelope)
                if envelope.kind == "control" and self.registry.stages is not None:
                    await self._restage_all()  # the student handed control drives from its own page
        except Exception:  # a bug: say so; the members then see the room as ended rather than silent
            log.exception("room %s: fan-out failed", self.code)
            self._finish(Envelope("ended", encode({"type": "ended", "reason": "error", "detail": "internal error (logged)"})))
        finally:
            self._subscription.close()

    async def _bus_status(self, status: str) -> None:
        """The shared bus went away or came back: the members are told; once it is back they get the current
        state (what was broadcast meanwhile never reached this process), or the room ends if it is gone."""
        notice = Envelope("service", encode({"type": "service", "status": status, "detail": BUS_TEXT.get(status, status)}))
        for member in list(self.members.values()):
            member.outbox.put(notice)
        if status != "available":
            return
        try:
            record = await self.bus.get_state(self.code)
        except RoomError:
            return
        if record is None:
            self._finish(_ended("gone"))
            return
        if "state_text" in record:
            current = _current_state(record)
            for member in list(self.members.values()):
                if member.staged:
                    self._staging.append((current, member, False))
                    self._staging_ready.set()
                else:
                    member.outbox.put(current)

    def _finish(self, envelope: Envelope) -> None:
        if self.ended is not None:
            return
        self.ended = json.loads(envelope.text)["reason"]
        # the room's last broadcast state, if the stage had not evaluated it yet (a re-sent one they have already)
        unrendered = next((e for e, target, again in reversed(self._staging) if target is None and not again), None)
        for member in self.members.values():
            if member.staged and unrendered is not None:
                member.outbox.put(unrendered)  # the room's last state, not evaluated by the stage in time
            member.outbox.put(envelope)
            member.outbox.close()
            self._gone_conflated += member.outbox.conflated
        self.members.clear()
        self._subscription.close()
        self._close_stage()
        for task in (self._members_task, self._flush):
            if task is not None:
                task.cancel()
        self.registry._forget(self)

    def _members_changed(self) -> None:
        if self.ended is None and (self._members_task is None or self._members_task.done()):
            self._members_task = asyncio.create_task(self._publish_members())

    async def _publish_members(self) -> None:
        await asyncio.sleep(MEMBERS_DELAY_S)
        record = await self.bus.get_state(self.code)
        if record is None:
            return
        members = sorted(({"id": key[len(MEMBER):], **value} for key, value in _members(record)), key=lambda m: (m["joined"], m["id"]))
        students = [m for m in members if m["role"] == "student"]
        body = {
            "type": "members", "students": len(students), "following": sum(1 for m in students if m["follow"]),
            "delegate": record.get("delegate"),
            "members": [{"id": m["id"], "name": m["name"], "role": m["role"], "follow": m["follow"],
                         "joined_at": round(m["joined"] * 1000.0)} for m in members],
        }
        await self.bus.publish(self.code, Envelope("members", encode(body), audience="instructors"))

    def conflated(self) -> int:
        """States conflated so far for this process's members of the room (slow or stalled members)."""
        return self._gone_conflated + sum(m.outbox.conflated for m in self.members.values())


def _ended(reason: str) -> Envelope:
    return Envelope("ended", encode({"type": "ended", "reason": reason, "detail": ENDED_DETAIL.get(reason, reason)}))


def _current_state(record: dict[str, Any]) -> Envelope:
    """The room's latest state (for a late joiner) as its broadcast envelope."""
    return Envelope("state", record["state_text"], seq=record.get("seq"), robot_rev=record.get("robot_rev"))


def _members(record: dict[str, Any]):
    return ((key, value) for key, value in record.items() if key.startswith(MEMBER))


class RoomRegistry:
    """Creates rooms, opens this process's view of them, and ends them when their time is up."""

    def __init__(self, bus: RoomBus | None = None, clock: Clock | None = None, *, lifetime_s: float = MAX_LIFETIME_S,
                 idle_s: float = IDLE_TIMEOUT_S, max_rooms: int = MAX_ROOMS, max_members: int = MAX_MEMBERS,
                 outbox_limit: int = OUTBOX_LIMIT, max_rate_hz: float | None = MAX_RATE_HZ, rate_burst: int = RATE_BURST,
                 stages=None):
        self.bus = bus if bus is not None else InMemoryBus()
        self.clock = clock or Clock()
        self.lifetime_s = lifetime_s
        self.idle_s = idle_s
        self.max_rooms = max_rooms
        self.max_members = max_members
        self.outbox_limit = outbox_limit
        self.max_rate_hz = max_rate_hz
        self.rate_burst = rate_burst
        #: ``stages(room)`` makes a room's stage (see Room._restage): ``render(envelope)`` (async: the state with its
        #: evaluation spliced in), ``add(page)``, ``remove(page)``, ``close()``; None: pages evaluate on their own
        self.stages = stages
        self.rooms: dict[str, Room] = {}
        self._created: set[str] = set()
        self._sweeper: asyncio.Task | None = None

    async def create(self, title: str | None = None) -> dict[str, Any]:
        """A new room: ``{"code", "token", "expires", "title"}`` (epoch s).  Only the token's digest is kept."""
        if len(self._created) >= self.max_rooms:
            await self.sweep()
            if len(self._created) >= self.max_rooms:
                raise RoomError(503, f"this server already runs {self.max_rooms} rooms; try again later", ["body"])
        now = self.clock.now()
        token = secrets.token_urlsafe(16)  # 128 bits
        record = {"token_sha256": token_digest(token), "created": now, "expires": now + self.lifetime_s,
                  "instructor_left": now, "seq": 0, "robot_rev": 0, "title": clean_name(title, TITLE_MAX)}
        for _ in range(32):
            code = new_code()
            if await self.bus.create(code, record):
                self._created.add(code)
                return {"code": code, "token": token, "expires": record["expires"], "title": record["title"]}
        raise RoomError(503, "no free room code; try again", ["body"])  # pragma: no cover - 10^9 codes

    async def open(self, code: Any) -> Room | None:
        """This process's view of the room with ``code`` (any case, dash optional), or None if there is none."""
        code = normalize_code(code)
        if code is None:
            return None
        room = self.rooms.get(code)
        if room is not None and room.ended is None:
            return room
        record = await self.bus.get_state(code)
        if record is None:
            return None
        room = self.rooms.get(code)
        if room is None or room.ended is not None:
            room = self.rooms[code] = Room(self, code)
        try:  # a shared bus subscribes asynchronously: nothing broadcast after open() returns is missed
            async with asyncio.timeout(SUBSCRIBE_TIMEOUT_S):
                await room._subscription.ready.wait()
        except TimeoutError:
            raise RoomError(503, "the room service did not answer in time; try again", ["code"]) from None
        return room

    async def describe(self, code: Any) -> dict[str, Any] | None:
        """Public facts about a room (for GET /api/rooms/{code}), or None."""
        room = await self.open(code)
        record = await self.bus.get_state(room.code) if room is not None else None
        if record is None or self.expiry(record) is not None:
            return None
        members = [value for _, value in _members(record)]
        instructor = any(m["role"] == "instructor" for m in members)
        return {
            "code": room.code, "title": record.get("title"), "students": sum(1 for m in members if m["role"] == "student"),
            "following": sum(1 for m in members if m["role"] == "student" and m["follow"]),
            "instructor_connected": instructor, "seq": record.get("seq", 0), "expires": record["expires"],
            "idle_ends": None if instructor else record["instructor_left"] + self.idle_s,
            "conflated": room.conflated(),
        }

    def expiry(self, record: dict[str, Any]) -> str | None:
        """Why a room's time is up ("expired", "idle") or None."""
        now = self.clock.now()
        if now >= record["expires"]:
            return "expired"
        left = record.get("instructor_left")
        if left is not None and now >= left + self.idle_s and not any(v["role"] == "instructor" for _, v in _members(record)):
            return "idle"
        return None

    async def sweep(self) -> list[str]:
        """End every room whose time is up; the codes ended."""
        ended = []
        for code in sorted(set(self.rooms) | self._created | set(await self.bus.codes())):
            record = await self.bus.get_state(code)
            if record is None:
                self._created.discard(code)
                room = self.rooms.pop(code, None)
                if room is not None and room.ended is None:
                    room._finish(_ended("gone"))
                continue
            record = await self._drop_dead_members(code, record)
            reason = self.expiry(record)
            if reason is not None:
                room = await self.open(code)
                if room is not None:
                    await room.end(reason)
                    ended.append(code)
        return ended

    async def _drop_dead_members(self, code: str, record: dict[str, Any]) -> dict[str, Any]:
        """Remove the members of replicas that stopped beating (a killed process never said goodbye)."""
        replicas = {value["replica"] for _, value in _members(record) if value.get("replica")}
        dead = replicas - await self.bus.live_replicas(replicas) if replicas else set()
        if not dead:
            return record
        gone = [key for key, value in _members(record) if value.get("replica") in dead]
        fields: dict[str, Any] = {key: None for key in gone}
        if record.get("delegate") and MEMBER + record["delegate"] in gone:
            fields["delegate"] = None
        remaining = [value for key, value in _members(record) if key not in gone]
        if any(record[key]["role"] == "instructor" for key in gone) and not any(m["role"] == "instructor" for m in remaining):
            fields["instructor_left"] = self.clock.now()
        log.info("room %s: %d members of stopped replicas %s removed", code, len(gone), sorted(dead))
        updated = await self.bus.set_state(code, fields)
        room = self.rooms.get(code)
        if room is not None and room.ended is None:
            if "delegate" in fields:
                await room._publish_control(None, record)
            room._members_changed()
        return updated or record

    def _forget(self, room: Room) -> None:
        if self.rooms.get(room.code) is room:
            del self.rooms[room.code]
        self._created.discard(room.code)

    async def start(self, interval: float = SWEEP_INTERVAL_S) -> None:
        await self.bus.start()

        async def sweeping() -> None:
            while True:
                await asyncio.sleep(interval)
                try:
                    await self.sweep()
                except Exception:  # noqa: BLE001 - a bus hiccup must not stop the sweeper
                    log.exception("sweeping the classroom rooms failed")

        self._sweeper = asyncio.create_task(sweeping(), name="room sweeper")

    async def stop(self) -> None:
        """At shutdown: rooms in this process's memory end (``restart``); shared rooms live on elsewhere."""
        if self._sweeper is not None:
            self._sweeper.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._sweeper
        for room in list(self.rooms.values()):
            if not self.bus.shared:
                await room.end("restart")
            else:  # the room lives on in the bus: its members here reconnect to another replica
                for member in list(room.members.values()):
                    member.close_code = 1012  # service restart: the page reconnects (1000 would mean "ended")
                    with contextlib.suppress(RoomError):
                        await room.leave(member)
                room._close_stage()
                room._subscription.close()
        await self.bus.stop()
