"""Symbolic derivations in guarded worker processes, cached and deduplicated.

* never on the event loop: a ``pebble`` process pool, each worker with an
  address-space limit (``RLIMIT_AS``), each task with a time limit; a task over
  it ends its worker (pebble starts a new one) and answers 504;
* back-pressure: at most ``queue_size`` derivations waiting or running, then 503
  with ``Retry-After``;
* single-flight: identical concurrent requests share one computation;
* a content-addressed cache (:mod:`app.api.cache`) in front of all of it.
"""

from __future__ import annotations

import asyncio
import logging
import multiprocessing
from concurrent.futures import TimeoutError as FutureTimeout
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from pebble import ProcessExpired, ProcessPool

from app.api.cache import DerivationCache, cache_key
from app.api.problems import ProblemError
from app.api.settings import Settings
from app.model.robot import Robot
from app.model.spec import spec_key

log = logging.getLogger("dhlab.workers")
KINDS = ("kinematics", "dynamics")


def _init_worker(megabytes: int) -> None:
    """Limit the worker's address space and import the symbolic core before the first task arrives."""
    import resource

    limit = megabytes * 1024 * 1024
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    import app.symbolic.derivation  # noqa: F401  (warm import: the first request should not pay for it)


def run_derivation(kind: str, robot: Robot) -> dict[str, Any]:
    """In a worker: derive.  The validated Robot comes pickled from the parent (our own process, not a file);
    anything that goes wrong comes back as a plain ValueError, which always unpickles."""
    from app.symbolic.derivation import derive_dynamics, derive_kinematics

    try:
        return derive_kinematics(robot) if kind == "kinematics" else derive_dynamics(robot)
    except MemoryError:
        raise
    except Exception as error:  # noqa: BLE001 - reported to the client as a 422 with this message
        raise ValueError(f"the {kind} derivation failed: {type(error).__name__}: {error}") from None


def _has_shape(kind: str, value: dict[str, Any]) -> bool:
    """A cached answer is served only if it still has the answer's shape (else: recompute)."""
    from pydantic import ValidationError

    from app.api.schemas import DynamicsResponse, KinematicsResponse

    model = KinematicsResponse if kind == "kinematics" else DynamicsResponse
    try:
        model.model_validate(value)
    except ValidationError:
        log.warning("cached %s answer has the wrong shape; recomputing", kind)
        return False
    return True


def run_check(robot: Robot, target: str, answer: str) -> dict[str, Any]:
    """In a worker: check one answer (CheckError is a ValueError: a 422 with its message)."""
    from app.symbolic.checker import CheckError, check_answer

    try:
        return check_answer(robot, target, answer)
    except CheckError as error:
        raise ValueError(str(error)) from None
    except MemoryError:
        raise
    except Exception as error:  # noqa: BLE001
        raise ValueError(f"the answer could not be checked: {type(error).__name__}: {error}") from None


class DerivationService:
    def __init__(self, settings: Settings, cache: DerivationCache):
        self.settings = settings
        self.cache = cache
        self._pool: ProcessPool | None = None
        self._inflight: dict[str, asyncio.Task] = {}
        self._checks = 0  # answer checks waiting or running (they share the pool and its queue limit)
        self.computed = 0  # derivations actually run (for tests and benchmarks)

    def start(self) -> None:
        self._pool = ProcessPool(
            max_workers=self.settings.workers,
            initializer=_init_worker,
            initargs=(self.settings.worker_memory_mb,),
            context=multiprocessing.get_context("spawn"),
        )

    def stop(self) -> None:
        if self._pool is not None:
            self._pool.stop()
            self._pool.join(timeout=5)
            self._pool = None

    async def derive(self, kind: str, robot: Robot, timeout: float | None = None) -> dict[str, Any]:
        key = cache_key(kind, spec_key(robot))
        cached = await asyncio.to_thread(self.cache.get, key)  # SQLite and JSON: off the event loop
        if cached is not None and _has_shape(kind, cached):
            return cached
        task = self._inflight.get(key)
        if task is None:
            self._admit()
            # the computation is its own task: a client that goes away does not cancel it for the others
            task = asyncio.ensure_future(self._compute(kind, robot, key, timeout or self.settings.derive_timeout))
            self._inflight[key] = task
            task.add_done_callback(lambda _: self._inflight.pop(key, None))
        return await asyncio.shield(task)

    async def _compute(self, kind: str, robot: Robot, key: str, timeout: float) -> dict[str, Any]:
        result = await self._run(kind, robot, timeout)
        await asyncio.to_thread(self.cache.put, key, result)
        return result

    def _admit(self) -> None:
        """Back-pressure shared by derivations and checks: 503 with Retry-After once the queue is full."""
        if len(self._inflight) + self._checks >= self.settings.queue_size:
            raise ProblemError(503, "too many derivations are waiting; try again shortly", headers={"Retry-After": "2"})

    async def check(self, robot: Robot, target: str, answer: str) -> dict[str, Any]:
        """Check an answer in a worker (not cached: answers vary; the worker's own sympy cache helps repeats)."""
        self._admit()
        self._checks += 1
        try:
            return await self._run("check", robot, self.settings.derive_timeout, run_check, (robot, target, answer))
        finally:
            self._checks -= 1

    async def _run(self, kind: str, robot: Robot, timeout: float, function=run_derivation, args=None) -> dict[str, Any]:
        if self._pool is None:
            raise ProblemError(503, "the derivation workers are not running", headers={"Retry-After": "2"})
        for attempt in range(2):
            task = self._pool.schedule(function, args=args or (kind, robot), timeout=timeout)
            try:
                result = await asyncio.wrap_future(task)
            except FutureTimeout:
                raise ProblemError(504, f"the {kind} derivation took longer than its limit of {timeout:g} s") from None
            except BrokenProcessPool:
                log.warning("derivation pool broken; restarting it")
                self.stop()
                self.start()
                continue
            except ProcessExpired as error:
                # the worker died (killed, or over its memory limit at C level): pebble replaces it
                log.warning("derivation worker died (%s); attempt %d", error, attempt + 1)
                continue
            except MemoryError:
                raise ProblemError(422, f"the {kind} derivation needs more memory than its limit") from None
            except ValueError as error:
                where = "answer" if kind == "check" and "answer" in str(error) else ("target" if kind == "check" else "robot")
                raise ProblemError(422, str(error), [{"loc": [where], "msg": str(error)}]) from None
            self.computed += 1
            return result
        raise ProblemError(503, "the derivation worker stopped unexpectedly; try again", headers={"Retry-After": "1"})
