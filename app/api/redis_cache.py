"""The derivation cache's store in Redis (``DHLAB_CACHE_REDIS_URL``): replicas on several hosts share one cache.

Each entry is a string ``{prefix}derivation:{sha256}`` holding the same compact JSON text as the SQLite store
(:mod:`app.api.cache`), with an expiry of ``ttl_s`` (DHLAB_CACHE_TTL_DAYS) that every read and every use from a
replica's memory renews: what nobody asks for goes away by itself (old versions' keys included).

The cache is read and written from threads (``asyncio.to_thread``), so this is redis-py's synchronous client, with
short socket timeouts and no retries.  A Redis that is away costs at most one timeout: after a failure the store is
left alone for a backoff (1 s, doubling to 30 s) during which the cache is memory only, then tried again; going away
and coming back are logged once each.  A command Redis refuses (out of memory, a read-only replica, a key of another
type) is logged and read as a miss.
"""

from __future__ import annotations

import contextlib
import logging
import re
import threading
import time
from typing import Any

import redis
from redis.backoff import NoBackoff
from redis.exceptions import ConnectionError as RedisConnectionError
from redis.exceptions import RedisError
from redis.exceptions import TimeoutError as RedisTimeoutError
from redis.retry import Retry

log = logging.getLogger("dhlab.cache")

TIMEOUT_S = 1.0  # connect, and each command (a 5 MB answer is sent well within it on a LAN)
BACKOFF_S = (1.0, 30.0)  # after a failure: the first pause, the longest
DEFAULT_TTL_S = 7 * 86400
AWAY = (RedisConnectionError, RedisTimeoutError, OSError)


def shown_url(url: str) -> str:
    """The URL without its password, for logs and /healthz.

    >>> shown_url("redis://:secret@cache:6379/1")
    'redis://:***@cache:6379/1'
    """
    return re.sub(r"(//[^:@/]*):[^@/]*@", r"\1:***@", url)


class RedisStore:
    """Entries in Redis under ``prefix``, shared by every replica with the same URL and prefix."""

    usable = True  # configured; whether it answers now is status()'s "connected"

    def __init__(self, url: str, prefix: str = "dhlab:", ttl_s: float = DEFAULT_TTL_S, timeout_s: float = TIMEOUT_S):
        self.url = shown_url(url)
        self.prefix = prefix
        self.ttl_s = max(1, round(ttl_s))
        self.client = redis.Redis.from_url(url, socket_timeout=timeout_s, socket_connect_timeout=timeout_s,
                                           retry=Retry(NoBackoff(), 0))
        self._lock = threading.Lock()
        self._failures = 0  # consecutive failures to reach Redis
        self._retry_at = 0.0  # monotonic time before which Redis is not asked
        self._problem = ""

    def key(self, key: str) -> str:
        return f"{self.prefix}derivation:{key}"

    # -- the Store interface ------------------------------------------------------------------------
    def read(self, key: str) -> str | None:
        value = self._call(self.client.getex, self.key(key), ex=self.ttl_s)  # GETEX: Redis ≥ 6.2
        if value is None:
            return None
        try:
            return value.decode()
        except UnicodeDecodeError:
            log.warning("derivation cache entry %s in Redis is not UTF-8; recomputing", key[:12])
            return None

    def write(self, key: str, text: str) -> None:
        self._call(self.client.set, self.key(key), text, ex=self.ttl_s)

    def touch(self, key: str) -> None:
        self._call(self.client.expire, self.key(key), self.ttl_s)

    def stored_bytes(self) -> int:
        """The total length of this prefix's entries (a SCAN: for tests and operators, not for requests)."""
        def total() -> int:
            keys = list(self.client.scan_iter(match=re.sub(r"([*?\[\]\\])", r"\\\1", self.key("")) + "*", count=1000))
            pipe = self.client.pipeline(transaction=False)
            for name in keys:
                pipe.strlen(name)
            return sum(pipe.execute()) if keys else 0

        return self._call(total) or 0

    def status(self) -> dict[str, Any]:
        """Asks Redis (PING) unless it is in its backoff after a failure."""
        if time.monotonic() >= self._retry_at:
            self._call(self.client.ping)
        if self._failures:
            detail = f"Redis at {self.url} unreachable ({self._problem}): derivations kept in memory, tried again shortly"
        else:
            detail = f"Redis at {self.url}, keys {self.key('')}…, each kept {self.ttl_s / 86400:g} days after its last use"
        return {"kind": "redis", "connected": not self._failures, "detail": detail}

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self.client.close()

    # -- failures -----------------------------------------------------------------------------------
    def _call(self, command, *args, **kwargs):
        """``command``'s answer; None when Redis is away (or in its backoff) or refuses it."""
        if self._failures and time.monotonic() < self._retry_at:
            return None
        try:
            answer = command(*args, **kwargs)
        except AWAY as error:
            self._away(error)
            return None
        except RedisError as error:  # answered, but refused: that command only
            log.warning("derivation cache: Redis refused %s (%s); kept in memory", getattr(command, "__name__", "a command"), error)
            self._back()
            return None
        self._back()
        return answer

    def _away(self, error: Exception) -> None:
        with self._lock:
            self._failures += 1
            first = self._failures == 1
            self._retry_at = time.monotonic() + min(BACKOFF_S[1], BACKOFF_S[0] * 2 ** (self._failures - 1))
            self._problem = str(error) or type(error).__name__
        if first:
            log.warning("derivation cache: Redis at %s unreachable (%s); derivations kept in memory, retrying with backoff",
                        self.url, self._problem)

    def _back(self) -> None:
        if not self._failures:
            return
        with self._lock:
            was_away, self._failures, self._retry_at = self._failures > 0, 0, 0.0
        if was_away:
            log.warning("derivation cache: Redis at %s answers again", self.url)
