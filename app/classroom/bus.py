"""The room bus: where a room's shared record lives and how its messages reach every member's process.

A classroom room (:mod:`app.classroom.rooms`) keeps nothing that other
processes would need in its own memory: its record (token digest, lifetime,
members, who drives, the merged state) is a flat dict of fields in the bus,
and every message for its members is published on the room's channel.  Each
process serving members of the room subscribes to that channel and fans the
messages out to its own sockets.  So one process (:class:`InMemoryBus`) or
several replicas behind a load balancer (a shared bus, e.g. Redis, see
docs/rooms.md, "Scaling past one machine") run the same room code, without sticky sessions.

The interface is deliberately small:

* ``create(code, fields)`` (``False`` if the code is taken), ``get_state(code)``,
  ``set_state(code, fields)`` (a shallow merge: a field set to ``None`` is
  removed; nothing happens for a room that does not exist), ``next_seq(code)``
  (an atomic counter), ``delete(code)``;
* ``publish(code, envelope)`` and ``subscribe(code)``, an async iterator of the
  envelopes published after it was called.

An :class:`Envelope` carries a message already encoded as JSON text, once,
for every member in every process (a Redis bus would publish
:meth:`Envelope.to_wire` and rebuild it with :meth:`Envelope.from_wire`).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
from abc import ABC, abstractmethod
from collections.abc import AsyncIterator
from dataclasses import asdict, dataclass
from typing import Any

log = logging.getLogger("dhlab.classroom")

SUBSCRIPTION_LIMIT = 10_000  # envelopes waiting for one subscriber; its pump never blocks, so this is a backstop


@dataclass(frozen=True, slots=True)
class Envelope:
    """One message of a room, encoded once.

    ``kind`` is the message type (``state``, ``control``, ``members``,
    ``ended``); ``audience`` is ``all`` or ``instructors``.  State messages
    also carry their ``seq``, the revision of the robot they hold
    (``robot_rev``) and ``slim``: the same message without ``robot``, for
    members that already have that robot.
    """

    kind: str
    text: str
    audience: str = "all"
    seq: int | None = None
    robot_rev: int | None = None
    slim: str | None = None

    def to_wire(self) -> str:
        return json.dumps(asdict(self), separators=(",", ":"))

    @classmethod
    def from_wire(cls, wire: str) -> Envelope:
        return cls(**json.loads(wire))


class RoomError(Exception):
    """A request a room refuses: an HTTP status, a detail and where (``loc``) in the message."""

    def __init__(self, status: int, detail: str, loc: list[str | int] | None = None):
        super().__init__(detail)
        self.status = status
        self.detail = detail
        self.loc = loc or ["type"]

    @property
    def close_code(self) -> int:
        """The websocket close code for a refusal that ends the connection: 4000 + the HTTP status."""
        return 4000 + self.status


class BusUnavailable(RoomError):
    """The shared bus (Redis) cannot be reached: 503, try again (it reconnects by itself)."""

    def __init__(self, detail: str):
        super().__init__(503, detail, ["body"])


class RoomBus(ABC):
    """The shared record and the channel of every room (see the module docstring)."""

    #: True when other processes share the rooms (then one process stopping does not end them)
    shared: bool = False
    #: this process's name among the replicas sharing the bus (member records name it), or None
    replica: str | None = None

    async def start(self) -> None:  # noqa: B027 (a hook: the in-memory bus has nothing to connect)
        """Connect (a shared bus); nothing to do in memory."""

    async def stop(self) -> None:  # noqa: B027
        """Disconnect."""

    def status(self) -> dict[str, Any]:
        """For /healthz: which bus, whether it is reachable."""
        return {"kind": "memory", "connected": True, "detail": "rooms live in this process", "replica": None}

    async def codes(self) -> list[str]:
        """Every room on the bus (the sweep's list)."""
        return []

    async def live_replicas(self, replicas: set[str]) -> set[str]:
        """Which of ``replicas`` are still running (a shared bus drops the members of the others)."""
        return set(replicas)

    @abstractmethod
    async def create(self, code: str, fields: dict[str, Any]) -> bool: ...

    @abstractmethod
    async def get_state(self, code: str) -> dict[str, Any] | None: ...

    @abstractmethod
    async def set_state(self, code: str, fields: dict[str, Any]) -> dict[str, Any] | None: ...

    @abstractmethod
    async def next_seq(self, code: str) -> int: ...

    @abstractmethod
    async def delete(self, code: str) -> None: ...

    @abstractmethod
    async def publish(self, code: str, envelope: Envelope) -> None: ...

    @abstractmethod
    def subscribe(self, code: str) -> Subscription: ...


class Subscription:
    """The envelopes published on one room's channel after :meth:`RoomBus.subscribe`; ``close()`` to leave."""

    def __init__(self, on_close=None, limit: int = SUBSCRIPTION_LIMIT):
        self._queue: asyncio.Queue[Envelope | None] = asyncio.Queue(maxsize=limit)
        self._on_close = on_close
        self.closed = False
        self.lost = 0
        self.ready = asyncio.Event()  # set once the channel is subscribed (a shared bus subscribes asynchronously)

    def deliver(self, envelope: Envelope) -> None:
        if self.closed:
            return
        try:
            self._queue.put_nowait(envelope)
        except asyncio.QueueFull:
            self.lost += 1
            log.warning("room subscription lagging: envelope %s lost", envelope.kind)

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        if self._on_close is not None:
            self._on_close(self)
        with contextlib.suppress(asyncio.QueueFull):
            self._queue.put_nowait(None)

    def __aiter__(self) -> AsyncIterator[Envelope]:
        return self

    async def __anext__(self) -> Envelope:
        envelope = await self._queue.get()
        if envelope is None:
            raise StopAsyncIteration
        return envelope


class InMemoryBus(RoomBus):
    """Rooms of one process: records in a dict, channels as in-process queues.  A restart ends every room."""

    shared = False

    def __init__(self) -> None:
        self._records: dict[str, dict[str, Any]] = {}
        self._channels: dict[str, set[Subscription]] = {}

    async def create(self, code: str, fields: dict[str, Any]) -> bool:
        if code in self._records:
            return False
        self._records[code] = {key: value for key, value in fields.items() if value is not None}
        return True

    async def get_state(self, code: str) -> dict[str, Any] | None:
        record = self._records.get(code)
        return dict(record) if record is not None else None

    async def set_state(self, code: str, fields: dict[str, Any]) -> dict[str, Any] | None:
        record = self._records.get(code)
        if record is None:
            return None
        for key, value in fields.items():
            if value is None:
                record.pop(key, None)
            else:
                record[key] = value
        return dict(record)

    async def next_seq(self, code: str) -> int:
        record = self._records.get(code)
        if record is None:
            return 0
        record["seq"] = record.get("seq", 0) + 1
        return record["seq"]

    async def delete(self, code: str) -> None:
        self._records.pop(code, None)

    async def publish(self, code: str, envelope: Envelope) -> None:
        for subscription in list(self._channels.get(code, ())):
            subscription.deliver(envelope)

    def subscribe(self, code: str) -> Subscription:
        subscription = Subscription(on_close=lambda s: self._unsubscribe(code, s))
        self._channels.setdefault(code, set()).add(subscription)
        subscription.ready.set()
        return subscription

    def _unsubscribe(self, code: str, subscription: Subscription) -> None:
        channel = self._channels.get(code)
        if channel is not None:
            channel.discard(subscription)
            if not channel:
                del self._channels[code]

    async def codes(self) -> list[str]:
        """The rooms that exist (for tests and the registry's sweep)."""
        return list(self._records)
