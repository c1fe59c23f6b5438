"""The derivation cache in Redis (DHLAB_CACHE_REDIS_URL), against the real Redis at 127.0.0.1:6379.

Each test has a key prefix of its own, removed afterwards.  What Redis holds is read and written with a plain
redis client; an answer served from Redis is told by ``computed`` (derivations run in the workers) of a fresh app,
whose memory is empty.  The outages are real too: a closed port, a peer that accepts and never answers, and a
private ``redis-server`` stopped and started again.  With ``CI=true`` a Redis that does not answer fails these
tests instead of skipping them (``tests/classroom/redis_support.py``).
"""

from __future__ import annotations

import contextlib
import json
import logging
import re
import socket
import time

import pytest
import redis

from app.api.cache import DerivationCache
from app.api.redis_cache import TIMEOUT_S, RedisStore
from app.api.settings import Settings, SettingsError
from tests.classroom.redis_support import (
    REDIS_URL,
    PrivateRedis,
    free_port,
    unique_prefix,
)

from .support import open_client, two_link_spec, wait_for
from .test_api_faults import planar_2r_T_is_right

DAY = 86400


def plain(url: str = REDIS_URL) -> redis.Redis:
    return redis.Redis.from_url(url, socket_timeout=5)


def entries(prefix: str, url: str = REDIS_URL) -> dict[str, bytes]:
    """Every derivation Redis holds under ``prefix``, by key."""
    client = plain(url)
    return {name.decode(): client.get(name) for name in client.scan_iter(match=prefix + "derivation:*")}


def written(prefix: str, count: int, url: str = REDIS_URL) -> dict[str, bytes]:
    """The entries once there are ``count`` (the answer may reach its client just before its write to the store ends)."""
    def ready() -> dict[str, bytes] | None:
        found = entries(prefix, url)
        return found if len(found) == count else None

    return wait_for(ready, 10.0, what=f"{count} entries in Redis")


def redis_app(prefix: str, tmp_path, url: str = REDIS_URL, **overrides):
    return open_client(tmp_path / "sqlite", cache_redis_url=url, redis_prefix=prefix, workers=1, **overrides)


def spec(i: int) -> dict:
    robot = two_link_spec()
    robot["parameters"]["l1"] = 1.0 + i / 8
    return robot


@contextlib.contextmanager
def silent_peer():
    """A TCP port that accepts connections (the kernel's backlog) and never answers: a hung Redis."""
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen(64)
        yield f"redis://127.0.0.1:{server.getsockname()[1]}/0"


def test_a_derivation_goes_to_redis_and_a_restarted_app_is_served_from_it(prefix, tmp_path):
    with redis_app(prefix, tmp_path, cache_ttl_days=2) as client:
        first = client.post("/api/kinematics", json={"robot": "planar-2r"})
        assert first.status_code == 200, first.text[:300]
        planar_2r_T_is_right(first.json())
        assert client.app.state.workers.computed == 1
        health = client.get("/healthz").json()
    assert health["status"] == "ok"
    assert health["derivation_cache"]["kind"] == "redis" and health["derivation_cache"]["connected"], health
    stored = written(prefix, 1)
    ((name, value),) = stored.items()
    assert re.fullmatch(re.escape(prefix) + "derivation:[0-9a-f]{64}", name)
    assert json.loads(value) == first.json()
    assert 2 * DAY - 60 < plain().ttl(name) <= 2 * DAY
    assert not (tmp_path / "sqlite" / "derivations.sqlite3").exists()  # SQLite is not used at all

    plain().expire(name, 100)
    with redis_app(prefix, tmp_path, cache_ttl_days=2) as client:  # a restart: nothing in memory
        second = client.post("/api/kinematics", json={"robot": "planar-2r"})
        assert second.status_code == 200
        assert second.json() == first.json()
        assert client.app.state.workers.computed == 0
        assert plain().ttl(name) > 2 * DAY - 60  # the read renewed the expiry
        plain().expire(name, 100)
        assert client.post("/api/kinematics", json={"robot": "planar-2r"}).json() == first.json()  # from memory
        assert plain().ttl(name) > 2 * DAY - 60  # a use from memory renews it too
        assert client.app.state.workers.computed == 0


def test_two_apps_sharing_one_redis_see_each_others_derivations(prefix, tmp_path):
    with redis_app(prefix, tmp_path / "a") as a, redis_app(prefix, tmp_path / "b") as b:
        from_a = a.post("/api/kinematics", json={"robot": "planar-2r"})
        assert from_a.status_code == 200
        from_b = b.post("/api/kinematics", json={"robot": "planar-3r"})
        assert from_b.status_code == 200
        written(prefix, 2)
        assert b.post("/api/kinematics", json={"robot": "planar-2r"}).json() == from_a.json()
        assert a.post("/api/kinematics", json={"robot": "planar-3r"}).json() == from_b.json()
        assert a.app.state.workers.computed == 1 and b.app.state.workers.computed == 1
    assert len(entries(prefix)) == 2


CORRUPT = {
    "truncated": b'{"joint_variables": ["q1", "q2"], "A": [',
    "text": b"not json at all",
    "null": b"null",
    "list": b"[]",
    "string": b'"a string"',
    "not-utf8": b"\xff\xfe{}",
    "a-hash": None,  # a key of another type where the string was
}


def test_corrupt_entries_in_redis_are_recomputed_and_replaced(prefix, tmp_path):
    good, keys = {}, {}
    with redis_app(prefix, tmp_path) as writer:
        for i, label in enumerate(CORRUPT):
            before = set(entries(prefix))
            response = writer.post("/api/kinematics", json={"robot": spec(i)})
            assert response.status_code == 200, response.text[:300]
            (keys[label],) = set(written(prefix, len(before) + 1)) - before
            good[label] = response.json()
    client = plain()
    for label, garbage in CORRUPT.items():
        if garbage is None:
            client.delete(keys[label])
            client.hset(keys[label], "value", "{}")
        else:
            client.set(keys[label], garbage)
    with redis_app(prefix, tmp_path) as reader:
        for i, label in enumerate(CORRUPT):
            response = reader.post("/api/kinematics", json={"robot": spec(i)})
            assert response.status_code == 200, (label, response.text[:300])
            assert response.json() == good[label], label
        assert reader.app.state.workers.computed == len(CORRUPT)  # every one recomputed
    stored = entries(prefix)
    for label in CORRUPT:
        assert json.loads(stored[keys[label]]) == good[label], label  # and the good answer written back


def test_redis_on_a_closed_port_degrades_to_memory_quickly_and_says_so(tmp_path, caplog):
    url = f"redis://127.0.0.1:{free_port()}/0"  # nothing listens there
    caplog.set_level(logging.WARNING, logger="dhlab.cache")
    with open_client(tmp_path / "sqlite", cache_redis_url=url, workers=1) as client:
        for _ in range(2):
            response = client.post("/api/kinematics", json={"robot": "planar-2r"})
            assert response.status_code == 200, response.text[:300]
            planar_2r_T_is_right(response.json())
        started = time.monotonic()
        assert client.post("/api/kinematics", json={"robot": "planar-2r"}).status_code == 200
        health = client.get("/healthz").json()
        assert time.monotonic() - started < 2.0
        assert client.app.state.workers.computed == 1  # kept in memory
    assert health["status"] == "degraded"
    assert health["derivation_cache"]["kind"] == "redis" and not health["derivation_cache"]["connected"], health
    assert "unreachable" in health["derivation_cache"]["detail"]
    unreachable = [r for r in caplog.records if "unreachable" in r.getMessage()]
    assert len(unreachable) == 1, [r.getMessage() for r in caplog.records]  # logged once, not per request


def test_a_redis_that_never_answers_costs_one_timeout_then_memory_only(tmp_path):
    with silent_peer() as url:
        cache = DerivationCache(store=RedisStore(url, unique_prefix()))
        started = time.monotonic()
        assert cache.get("k") is None
        assert time.monotonic() - started < TIMEOUT_S + 1.0  # one socket timeout, no retries
        started = time.monotonic()
        for i in range(50):
            cache.put(f"k{i}", {"i": i})
            assert cache.get(f"k{i}") == {"i": i}  # from memory
        assert cache.status()["connected"] is False
        assert time.monotonic() - started < 1.0  # Redis is left alone during its backoff
        with open_client(tmp_path / "sqlite", cache_redis_url=url, workers=1) as client:
            started = time.monotonic()
            for _ in range(2):
                response = client.post("/api/kinematics", json={"robot": "planar-2r"})
                assert response.status_code == 200, response.text[:300]
            assert client.get("/healthz").json()["derivation_cache"]["connected"] is False
            assert client.app.state.workers.computed == 1
            assert time.monotonic() - started < 60.0


def test_a_redis_that_goes_away_and_comes_back_is_used_again(tmp_path):
    server = PrivateRedis()
    server.start()
    try:
        with open_client(tmp_path / "sqlite", cache_redis_url=server.url, workers=1) as client:
            assert client.post("/api/kinematics", json={"robot": "planar-2r"}).status_code == 200
            written("dhlab:", 1, server.url)
            server.stop()
            response = client.post("/api/kinematics", json={"robot": "planar-3r"})
            assert response.status_code == 200, response.text[:300]
            assert client.get("/healthz").json()["derivation_cache"]["connected"] is False
            assert client.post("/api/kinematics", json={"robot": "planar-3r"}).json() == response.json()  # memory
            server.start()  # empty: no persistence
            wait_for(lambda: client.get("/healthz").json()["derivation_cache"]["connected"], 40.0, "the cache's Redis back", interval=0.2)
            assert client.post("/api/kinematics", json={"robot": "scara"}).status_code == 200
            written("dhlab:", 1, server.url)  # written to Redis again
            assert client.app.state.workers.computed == 3
    finally:
        server.stop()


def test_the_cache_redis_url_is_checked(monkeypatch):
    monkeypatch.setenv("DHLAB_CACHE_REDIS_URL", "cache-host:6379")
    with pytest.raises(SettingsError, match="DHLAB_CACHE_REDIS_URL"):
        Settings()
    monkeypatch.setenv("DHLAB_CACHE_REDIS_URL", "redis://cache-host:6379/1")
    monkeypatch.setenv("DHLAB_CACHE_TTL_DAYS", "0")
    with pytest.raises(SettingsError, match="DHLAB_CACHE_TTL_DAYS"):
        Settings()
    monkeypatch.setenv("DHLAB_CACHE_TTL_DAYS", "")
    assert (Settings().cache_redis_url, Settings().cache_ttl_days) == ("redis://cache-host:6379/1", 7.0)
