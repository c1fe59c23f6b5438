"""Settings from the environment (documented in the README), with safe defaults."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path


def _default_cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "dhlab"


def _env_float(name: str, default: float) -> float:
    value = os.environ.get(name)
    return float(value) if value else default


def _env_int(name: str, default: int) -> int:
    value = os.environ.get(name)
    return int(value) if value else default


@dataclass
class Settings:
    derive_timeout: float = field(default_factory=lambda: _env_float("DHLAB_DERIVE_TIMEOUT", 20.0))
    cache_dir: Path = field(default_factory=lambda: Path(os.environ.get("DHLAB_CACHE_DIR") or _default_cache_dir()))
    workers: int = field(default_factory=lambda: _env_int("DHLAB_WORKERS", 2))
    queue_size: int = field(default_factory=lambda: _env_int("DHLAB_QUEUE_SIZE", 16))
    worker_memory_mb: int = field(default_factory=lambda: _env_int("DHLAB_WORKER_MEMORY_MB", 3072))
    max_body_bytes: int = field(default_factory=lambda: _env_int("DHLAB_MAX_BODY_BYTES", 64 * 1024))
    cors_origins: list[str] = field(default_factory=lambda: [o for o in os.environ.get("DHLAB_CORS_ORIGINS", "").split(",") if o])
    warm_builtins: bool = field(default_factory=lambda: os.environ.get("DHLAB_WARM", "1") != "0")
