"""Settings from the environment (documented in docs/api.md, docs/rooms.md and docs/deploy.md), with safe defaults."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path


def _default_cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "dhlab"


class SettingsError(ValueError):
    """A DHLAB_* variable that cannot be used; the message names it and says what it accepts."""


def _env_number(name: str, default: float, kind: type, minimum: float):
    """The variable ``name`` as ``kind`` (int or float) ≥ ``minimum``, or ``default`` when unset or empty.

    >>> os.environ["DHLAB_EXAMPLE"] = "two"
    >>> _env_number("DHLAB_EXAMPLE", 2, int, 1)
    Traceback (most recent call last):
    ...
    app.api.settings.SettingsError: DHLAB_EXAMPLE='two': expected a whole number ≥ 1
    """
    text = os.environ.get(name, "").strip()
    if not text:
        return default
    what = f"{'a whole number' if kind is int else 'a number'} ≥ {minimum:g}"
    try:
        value = kind(text)
    except ValueError:
        raise SettingsError(f"{name}={text!r}: expected {what}") from None
    if not value >= minimum or (kind is float and value == float("inf")):
        raise SettingsError(f"{name}={text!r}: expected {what}")
    return value


def _env_float(name: str, default: float, minimum: float = 0.0) -> float:
    return _env_number(name, default, float, minimum)


def _env_int(name: str, default: int, minimum: int = 1) -> int:
    return _env_number(name, default, int, minimum)


def _env_redis_url(name: str) -> str | None:
    text = os.environ.get(name, "").strip()
    if text and not text.startswith(("redis://", "rediss://", "unix://")):
        raise SettingsError(f"{name}={text!r}: expected a Redis URL (redis://host:port/db, rediss://… or unix://…)")
    return text or None


def _env_switch(name: str, default: bool) -> bool:
    text = os.environ.get(name, "").strip().lower()
    if not text:
        return default
    if text not in ("0", "1", "true", "false", "yes", "no", "on", "off"):
        raise SettingsError(f"{name}={text!r}: expected 1 or 0 (true/false, yes/no, on/off)")
    return text in ("1", "true", "yes", "on")


@dataclass
class Settings:
    derive_timeout: float = field(default_factory=lambda: _env_float("DHLAB_DERIVE_TIMEOUT", 20.0, minimum=0.1))
    # the later parts of a staged derivation (docs/contract.md, "Staged answers"); default: from derive_timeout
    singularity_budget: float | None = field(default_factory=lambda: _env_float("DHLAB_SINGULARITY_BUDGET", None, minimum=0.1))
    dynamics_budget: float | None = field(default_factory=lambda: _env_float("DHLAB_DYNAMICS_BUDGET", None, minimum=0.1))
    cache_dir: Path = field(default_factory=lambda: Path(os.environ.get("DHLAB_CACHE_DIR") or _default_cache_dir()))
    cache_max_mb: float = field(default_factory=lambda: _env_float("DHLAB_CACHE_MAX_MB", 512.0, minimum=1.0))
    #: the derivation cache in this Redis (keys under redis_prefix) instead of SQLite under cache_dir; unset: SQLite
    cache_redis_url: str | None = field(default_factory=lambda: _env_redis_url("DHLAB_CACHE_REDIS_URL"))
    #: how long a cache entry stays in Redis after its last use
    cache_ttl_days: float = field(default_factory=lambda: _env_float("DHLAB_CACHE_TTL_DAYS", 7.0, minimum=0.01))
    workers: int = field(default_factory=lambda: _env_int("DHLAB_WORKERS", 2))
    queue_size: int = field(default_factory=lambda: _env_int("DHLAB_QUEUE_SIZE", 16))
    worker_memory_mb: int = field(default_factory=lambda: _env_int("DHLAB_WORKER_MEMORY_MB", 3072, minimum=256))
    max_body_bytes: int = field(default_factory=lambda: _env_int("DHLAB_MAX_BODY_BYTES", 64 * 1024, minimum=1024))
    cors_origins: list[str] = field(default_factory=lambda: [o for o in os.environ.get("DHLAB_CORS_ORIGINS", "").split(",") if o])
    warm_builtins: bool = field(default_factory=lambda: _env_switch("DHLAB_WARM", True))
    #: rooms shared by replicas through this Redis (redis://host:port/db); unset: rooms live in this process
    redis_url: str | None = field(default_factory=lambda: _env_redis_url("DHLAB_REDIS_URL"))
    redis_prefix: str = field(default_factory=lambda: os.environ.get("DHLAB_REDIS_PREFIX", "dhlab:"))

    def __post_init__(self) -> None:
        if self.singularity_budget is None:
            self.singularity_budget = self.derive_timeout
        if self.dynamics_budget is None:
            self.dynamics_budget = 2 * self.derive_timeout
