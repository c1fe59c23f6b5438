"""The derivation cache on disk: bounded by DHLAB_CACHE_MAX_MB, least recently used pruned, old files upgraded; its status."""

from __future__ import annotations

import json
import sqlite3

from app.api.cache import DerivationCache


def _entry(i: int, size: int) -> dict:
    return {"i": i, "pad": "x" * size}


def _keys_on_disk(directory) -> set[str]:
    with sqlite3.connect(directory / "derivations.sqlite3") as db:
        return {row[0] for row in db.execute("SELECT key FROM derivation")}


def test_a_write_over_the_bound_removes_the_least_recently_used(tmp_path):
    cache = DerivationCache(tmp_path, max_bytes=10_000)
    for i in range(4):
        cache.put(f"k{i}", _entry(i, 2_000))  # ~2 kB each: 8 kB in all, under the bound
    assert _keys_on_disk(tmp_path) == {"k0", "k1", "k2", "k3"}
    assert cache.get("k0")["i"] == 0  # k0 is now the most recently used; k1 the least
    cache.put("k4", _entry(4, 2_000))  # ~10 kB: over the bound
    assert _keys_on_disk(tmp_path) == {"k0", "k2", "k3", "k4"}
    assert cache.stored_bytes() <= 10_000
    cache.put("k5", _entry(5, 5_000))
    assert _keys_on_disk(tmp_path) == {"k0", "k4", "k5"}  # k2 and k3 go: ~5 + 2 + 2 kB remain
    assert cache.stored_bytes() <= 10_000


def test_an_entry_larger_than_the_bound_is_kept_alone(tmp_path):
    cache = DerivationCache(tmp_path, max_bytes=1_000)
    cache.put("small", _entry(0, 100))
    cache.put("big", _entry(1, 5_000))
    assert _keys_on_disk(tmp_path) == {"big"}
    assert DerivationCache(tmp_path, max_bytes=1_000).get("big")["i"] == 1  # a new process reads it back


def test_a_cache_file_from_before_the_bound_is_upgraded(tmp_path):
    with sqlite3.connect(tmp_path / "derivations.sqlite3") as db:
        db.execute("CREATE TABLE derivation (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
        db.executemany("INSERT INTO derivation VALUES (?, ?)", [(f"old{i}", json.dumps(_entry(i, 3_000))) for i in range(3)])
    cache = DerivationCache(tmp_path, max_bytes=8_000)
    assert cache.stored_bytes() > 9_000  # sized on opening, nothing pruned until a write
    assert cache.get("old2")["i"] == 2
    cache.put("new", _entry(9, 10))
    kept = _keys_on_disk(tmp_path)
    assert {"old2", "new"} <= kept and len(kept & {"old0", "old1"}) == 1  # one of the two never-used rows goes
    assert cache.stored_bytes() <= 8_000


def test_the_cache_says_which_store_it_uses_and_whether_it_answers(tmp_path):
    assert DerivationCache(None).status()["kind"] == "memory"
    on_disk = DerivationCache(tmp_path / "ok").status()
    assert on_disk == {"kind": "sqlite", "connected": True, "detail": str(tmp_path / "ok" / "derivations.sqlite3")}
    (tmp_path / "file").write_text("a regular file where the directory should be")
    unusable = DerivationCache(tmp_path / "file" / "cache")
    assert not unusable.persistent
    status = unusable.status()
    assert status["kind"] == "sqlite" and status["connected"] is False and "kept in memory" in status["detail"]


def test_healthz_reports_the_cache(tmp_path):
    from .support import open_client

    with open_client(tmp_path / "cache", workers=1) as client:
        health = client.get("/healthz").json()
    assert health["status"] == "ok"
    assert health["derivation_cache"] == {"kind": "sqlite", "connected": True, "detail": str(tmp_path / "cache" / "derivations.sqlite3")}
    (tmp_path / "file").write_text("not a directory")
    with open_client(tmp_path / "file", workers=1) as client:
        health = client.get("/healthz").json()
    assert health["status"] == "degraded" and health["derivation_cache"]["connected"] is False
