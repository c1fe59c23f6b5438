"""Content-addressed cache of derivations: in memory, in front of a store (SQLite on disk, or Redis), as JSON (never pickle).

Key: sha256 of the derivation kind, the canonical spec JSON, the dhlab and
sympy versions and the notation's version (how numbers are printed).  Any store problem (corrupt file, read-only
directory, full disk; a Redis that is away or errors, :mod:`app.api.redis_cache`) is logged and the cache degrades
to memory only: never an error to the user.

The memory holds the :data:`MEMORY_ENTRIES` most recently used entries.  The store behind it is SQLite
(:class:`SqliteStore`, ``derivations.sqlite3`` under DHLAB_CACHE_DIR, the default) or Redis
(``DHLAB_CACHE_REDIS_URL``); both hold the same compact JSON text per key.

The file is bounded (``max_bytes``, DHLAB_CACHE_MAX_MB): each row keeps its size
and when it was last used, and a write that takes the total over the bound
removes the least recently used rows (never the one just written).

>>> cache = DerivationCache(None)
>>> cache.put("k", {"a": 1}); cache.get("k")
{'a': 1}
>>> cache.status()["kind"]
'memory'
"""

from __future__ import annotations

import hashlib
import json
import logging
import sqlite3
import threading
import time
from collections import OrderedDict
from pathlib import Path
from typing import Any, Protocol

import sympy

from app import __version__
from app.symbolic.notation import NOTATION_VERSION

log = logging.getLogger("dhlab.cache")
MEMORY_ENTRIES = 256
DEFAULT_MAX_BYTES = 512 * 2**20


def cache_key(kind: str, spec_json: str) -> str:
    text = json.dumps([kind, spec_json, __version__, sympy.__version__, NOTATION_VERSION])
    return hashlib.sha256(text.encode()).hexdigest()


class Store(Protocol):
    """Where the entries live behind the memory: JSON texts by key.  No method raises; a failure is logged and
    reads as a miss (the caller recomputes) or a write not kept."""

    usable: bool  # False: the store could not be opened (the cache is memory only)

    def read(self, key: str) -> str | None: ...  # the text, its use recorded; None if absent or unreadable
    def write(self, key: str, text: str) -> None: ...
    def touch(self, key: str) -> None: ...  # record a use of ``key`` (served from memory)
    def stored_bytes(self) -> int: ...
    def status(self) -> dict[str, Any]: ...  # for /healthz: {"kind", "connected", "detail"}
    def close(self) -> None: ...


class DerivationCache:
    def __init__(self, directory: Path | None = None, max_bytes: int = DEFAULT_MAX_BYTES, store: Store | None = None):
        self.max_bytes = max_bytes
        self._memory: OrderedDict[str, str] = OrderedDict()
        self._lock = threading.Lock()
        if store is None and directory is not None:
            store = SqliteStore(Path(directory), max_bytes)
        self.store = store

    @property
    def persistent(self) -> bool:
        return self.store is not None and self.store.usable

    def get(self, key: str) -> dict[str, Any] | None:
        with self._lock:
            text = self._memory.get(key)
            if text is not None:
                self._memory.move_to_end(key)
        if self.store is not None:
            if text is not None:
                self.store.touch(key)  # the store's order is the true use order, memory hits included
            else:
                text = self.store.read(key)
        if text is None:
            return None
        try:
            value = json.loads(text)
        except ValueError:
            log.warning("derivation cache entry %s is corrupt; recomputing", key[:12])
            return None
        if not isinstance(value, dict):
            return None
        self._remember(key, text)
        return value

    def put(self, key: str, value: dict[str, Any]) -> None:
        text = json.dumps(value, separators=(",", ":"))
        self._remember(key, text)
        if self.store is not None:
            self.store.write(key, text)

    def stored_bytes(self) -> int:
        """The total size of the entries in the store (0 without one)."""
        return self.store.stored_bytes() if self.store is not None else 0

    def status(self) -> dict[str, Any]:
        """For /healthz: which store the entries live in and whether it answers."""
        if self.store is None:
            return {"kind": "memory", "connected": True, "detail": "no cache directory: derivations kept in this process's memory"}
        return self.store.status()

    def close(self) -> None:
        if self.store is not None:
            self.store.close()

    def _remember(self, key: str, text: str) -> None:
        with self._lock:
            self._memory[key] = text
            self._memory.move_to_end(key)
            while len(self._memory) > MEMORY_ENTRIES:
                self._memory.popitem(last=False)


class SqliteStore:
    """The entries in ``derivations.sqlite3`` under ``directory``, bounded by ``max_bytes`` (least recently used pruned)."""

    def __init__(self, directory: Path, max_bytes: int = DEFAULT_MAX_BYTES):
        self.max_bytes = max_bytes
        self.path = directory / "derivations.sqlite3"
        self._lock = threading.Lock()
        self._db: sqlite3.Connection | None = None
        self._problem = ""
        self._open(directory)

    def _open(self, directory: Path) -> None:
        path = self.path
        try:
            directory.mkdir(parents=True, exist_ok=True)
            db = sqlite3.connect(path, check_same_thread=False, timeout=5)
            db.execute("PRAGMA journal_mode=WAL")  # replicas on one host read while one writes
            db.execute("CREATE TABLE IF NOT EXISTS derivation (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
            columns = {row[1] for row in db.execute("PRAGMA table_info(derivation)")}
            if "size" not in columns:  # a cache file written before the bound: size every row, all equally old
                db.execute("ALTER TABLE derivation ADD COLUMN size INTEGER NOT NULL DEFAULT 0")
                db.execute("ALTER TABLE derivation ADD COLUMN used INTEGER NOT NULL DEFAULT 0")
                db.execute("UPDATE derivation SET size = length(CAST(value AS BLOB))")
            db.execute("CREATE INDEX IF NOT EXISTS derivation_used ON derivation (used)")
            db.commit()
            self._db = db
        except (sqlite3.Error, OSError) as error:
            log.warning("derivation cache at %s unusable (%s); keeping results in memory only", path, error)
            self._db = None
            self._problem = str(error)

    @property
    def usable(self) -> bool:
        return self._db is not None

    def read(self, key: str) -> str | None:
        with self._lock:
            if self._db is None:
                return None
            try:
                row = self._db.execute("SELECT value FROM derivation WHERE key = ?", (key,)).fetchone()
            except sqlite3.Error as error:
                log.warning("derivation cache read failed (%s); recomputing", error)
                return None
            if row is None:
                return None
            self._touch(key)
            return row[0]

    def write(self, key: str, text: str) -> None:
        with self._lock:
            if self._db is None:
                return
            try:
                size = len(text.encode())
                self._db.execute("INSERT OR REPLACE INTO derivation (key, value, size, used) VALUES (?, ?, ?, ?)",
                                 (key, text, size, time.time_ns()))
                self._prune(keep=key)
                self._db.commit()
            except sqlite3.Error as error:
                log.warning("derivation cache write failed (%s); result kept in memory", error)

    def touch(self, key: str) -> None:
        with self._lock:
            self._touch(key)

    def _touch(self, key: str) -> None:
        """Mark ``key`` used now (caller holds the lock)."""
        if self._db is None:
            return
        try:
            self._db.execute("UPDATE derivation SET used = ? WHERE key = ?", (time.time_ns(), key))
            self._db.commit()
        except sqlite3.Error as error:
            log.warning("derivation cache update failed (%s)", error)

    def _prune(self, keep: str) -> None:
        """Delete the least recently used rows until the total size is within ``max_bytes`` (caller holds the lock)."""
        total = self._db.execute("SELECT COALESCE(SUM(size), 0) FROM derivation").fetchone()[0]
        if total <= self.max_bytes:
            return
        doomed = []
        for key, size in self._db.execute("SELECT key, size FROM derivation WHERE key != ? ORDER BY used", (keep,)):
            if total <= self.max_bytes:
                break
            doomed.append((key,))
            total -= size
        self._db.executemany("DELETE FROM derivation WHERE key = ?", doomed)
        log.info("derivation cache over %d MB: removed the %d least recently used entries", self.max_bytes >> 20, len(doomed))

    def stored_bytes(self) -> int:
        """The total size of the entries on disk (0 without a file)."""
        if self._db is None:
            return 0
        with self._lock:
            return self._db.execute("SELECT COALESCE(SUM(size), 0) FROM derivation").fetchone()[0]

    def status(self) -> dict[str, Any]:
        if self._db is None:
            return {"kind": "sqlite", "connected": False, "detail": f"{self.path} unusable ({self._problem}): derivations kept in memory"}
        return {"kind": "sqlite", "connected": True, "detail": str(self.path)}

    def close(self) -> None:
        """Nothing to do: the connection closes with the process (a thread may still be writing at shutdown)."""
