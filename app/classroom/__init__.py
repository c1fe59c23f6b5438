"""Classroom rooms: an instructor's page drives, the students' pages follow (see rooms.py and bus.py)."""

from app.classroom.bus import Envelope, InMemoryBus, RoomBus
from app.classroom.rooms import Clock, ManualClock, Member, Room, RoomError, RoomRegistry, normalize_code

__all__ = ["Clock", "Envelope", "InMemoryBus", "ManualClock", "Member", "Room", "RoomBus", "RoomError", "RoomRegistry", "normalize_code"]
