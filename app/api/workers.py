"""The worker processes: symbolic derivations (cached, deduplicated) and the other heavy tasks, guarded.

* never on the event loop: a ``pebble`` process pool, each worker with an
  address-space limit (``RLIMIT_AS``), each task with a time limit; a task over
  it ends its worker (pebble starts a new one) and answers 504;
* back-pressure: at most ``queue_size`` derivations waiting or running, then 503
  with ``Retry-After``;
* single-flight: identical concurrent requests share one computation;
* staged answers: a derivation is a job of stages (:data:`app.symbolic.derivation.STAGES`), each its own
  worker task, the sympy state of one passed pickled to the next; an answer waits for the first part
  (A_i, T, J; D: over its time limit, 504) and then, up to the request's budget, for the others, and
  reports each part's status; the job goes on in the workers after the answer, so asking again gets more;
  the singularity analysis and the dynamics after D run under their own budgets
  (``singularity_budget``, ``dynamics_budget``) and a part over its budget is reported as unfinished;
* a content-addressed cache (:mod:`app.api.cache`) of the final answers in front of all of it;
* answer checks take dhlab's value of the target from the cached derivation
  when there is one (read back by the whitelisting parser, not derived again);
  when there is none, the check derives the value itself and the derivation is
  started in the background (:meth:`Workers.prepare`), so the next
  check of that robot is fast;
* other CPU-heavy tasks (simulations) run in the same pool with their own time
  limit (:meth:`Workers.run_task`).
"""

from __future__ import annotations

import asyncio
import functools
import logging
import multiprocessing
import time
from collections import Counter
from concurrent.futures import TimeoutError as FutureTimeout
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any

from pebble import ProcessExpired, ProcessPool

from app.api.cache import DerivationCache, cache_key
from app.api.problems import ProblemError
from app.api.settings import Settings
from app.model.robot import Robot
from app.model.spec import spec_key

log = logging.getLogger("dhlab.workers")
KINDS = ("kinematics", "dynamics")
STAGE_GRACE = 3.0  # seconds past its budget before a stage is ended (one that stops itself reports what it reached)
BACKGROUND_TIMEOUT = 300.0  # seconds a built-in robot's derivation started in the background may take (no client waits)


@functools.lru_cache(maxsize=1)
def _builtin_keys() -> frozenset[str]:
    from app.model.spec import builtin_robot_ids, load_robot

    return frozenset(spec_key(load_robot(robot_id)) for robot_id in builtin_robot_ids())


def _init_worker(megabytes: int) -> None:
    """Limit the worker's address space and import the symbolic core before the first task arrives."""
    import resource

    limit = megabytes * 1024 * 1024
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    import app.symbolic.derivation  # noqa: F401  (warm import: the first request should not pay for it)


def run_stage_task(kind: str, name: str, robot: Robot, state: Any, budget: float | None) -> tuple[dict, Any]:
    """In a worker: one stage of a derivation.  The validated Robot and the previous stage's sympy state come
    pickled from the parent (our own processes, not a file); anything that goes wrong comes back as a plain
    ValueError, which always unpickles."""
    from app.symbolic.derivation import run_stage

    try:
        return run_stage(kind, name, robot, state, budget)
    except MemoryError:
        raise
    except Exception as error:  # noqa: BLE001 - reported to the client as a 422 with this message
        raise ValueError(f"the {kind} derivation failed: {type(error).__name__}: {error}") from None


@dataclass
class _Job:
    """One derivation under way: the parts that have arrived, and an event set on each change."""

    kind: str
    key: str
    parts: dict[str, dict] = field(default_factory=dict)
    final: bool = False  # every stage has ended (finished, over its budget, or failed)
    error: ProblemError | None = None  # the first stage failed: there is no answer
    started: float = field(default_factory=time.monotonic)
    changed: asyncio.Event = field(default_factory=asyncio.Event)
    task: asyncio.Task | None = None  # the job's own task (a strong reference: the loop keeps weak ones)

    def add(self, name: str, part: dict) -> None:
        self.parts[name] = part
        self.notify()

    def notify(self) -> None:
        self.changed.set()
        self.changed = asyncio.Event()

    def answer(self) -> dict[str, Any]:
        from app.symbolic.derivation import assemble

        return assemble(self.kind, self.parts, running=not self.final)

    async def wait(self, ready, seconds: float | None) -> None:
        """Until ``ready()`` or ``seconds`` have passed (None: no limit)."""
        deadline = None if seconds is None else time.monotonic() + seconds
        while not ready():
            event = self.changed
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                return
            try:
                await asyncio.wait_for(event.wait(), left)
            except TimeoutError:
                return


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


def run_check(robot: Robot, target: str, answer: str, expected: str | None = None) -> dict[str, Any]:
    """In a worker: check one answer against ``expected`` (the cached derivation's text) or, without it, a value
    derived here (CheckError is a ValueError: a 422 with its message)."""
    from app.symbolic.checker import CheckError, check_answer

    try:
        return check_answer(robot, target, answer, expected)
    except CheckError as error:
        raise ValueError(str(error)) from None
    except MemoryError:
        raise
    except Exception as error:  # noqa: BLE001
        raise ValueError(f"the answer could not be checked: {type(error).__name__}: {error}") from None


class Workers:
    def __init__(self, settings: Settings, cache: DerivationCache):
        self.settings = settings
        self.cache = cache
        self._pool: ProcessPool | None = None
        self._stopping = False
        self._inflight: dict[str, _Job] = {}  # derivations under way, by cache key (single-flight)
        self._tasks = 0  # answer checks and other tasks waiting or running (they share the pool and its queue limit)
        self._background: dict[str, asyncio.Task] = {}  # derivations started by prepare() and still running
        self._failed: set[str] = set()  # keys whose background derivation failed: not started again
        self.computed = 0  # derivations (each once, however many stages) and other tasks run in the workers (tests, benchmarks)
        self.runs: Counter[str] = Counter()  # the same, by kind ("kinematics", "dynamics", "check", "simulate", …)

    def start(self) -> None:
        self._stopping = False
        self._pool = ProcessPool(
            max_workers=self.settings.workers,
            initializer=_init_worker,
            initargs=(self.settings.worker_memory_mb,),
            context=multiprocessing.get_context("spawn"),
        )

    async def shutdown(self) -> None:
        """At the server's end: the pool stops and the jobs still deriving end with it (their clients are gone)."""
        self.stop()
        tasks = [job.task for job in self._inflight.values() if job.task is not None]
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)

    def stop(self) -> None:
        self._stopping = True  # a task that sees the pool break now must not start a new one
        for task in list(self._background.values()):
            task.cancel()
        if self._pool is not None:
            self._pool.stop()
            self._pool.join(timeout=5)
            self._pool = None

    async def lookup(self, kind: str, robot: Robot) -> dict[str, Any] | None:
        """The cached derivation, or None; never computes."""
        key = cache_key(kind, spec_key(robot))

        def read() -> dict[str, Any] | None:  # SQLite, JSON and the shape check: off the event loop
            cached = self.cache.get(key)
            return cached if cached is not None and _has_shape(kind, cached) else None

        return await asyncio.to_thread(read)

    def prepare(self, kind: str, robot: Robot) -> bool:
        """Start the derivation in the background, to be cached for the next request; True if one is (now) running.

        One background derivation at a time (others are not queued: a later request asks again); one that
        failed is not started again.  Its time limit is the usual one for a robot spec (as if its derivation
        had been asked for), and a long one (:data:`BACKGROUND_TIMEOUT`) for a built-in robot (the PUMA's
        dynamics take 25–65 s), as when the cache is warmed at start-up.  Call it after :meth:`lookup` found
        nothing.
        """
        key = cache_key(kind, spec_key(robot))
        if key in self._inflight:
            return True
        if self._background or key in self._failed or self._pool is None:
            return False

        def time_limit() -> float:  # loading the built-in robots the first time takes a moment: off the event loop
            builtin = spec_key(robot) in _builtin_keys()
            return max(self.settings.derive_timeout, BACKGROUND_TIMEOUT) if builtin else self.settings.derive_timeout

        async def background() -> None:
            try:
                await self.derive(kind, robot, timeout=await asyncio.to_thread(time_limit))
            except ProblemError as error:
                if error.status != 503:
                    if len(self._failed) > 1000:
                        self._failed.clear()
                    self._failed.add(key)
                log.info("background %s derivation not cached: %s", kind, error.detail)
            except Exception:  # noqa: BLE001 - best effort; the requests report their own errors
                self._failed.add(key)
                log.exception("background %s derivation failed", kind)
            finally:
                self._background.pop(key, None)

        self._background[key] = asyncio.ensure_future(background())  # a strong reference: the loop keeps weak ones
        return True

    async def derive(self, kind: str, robot: Robot, timeout: float | None = None, budget: float | None = None) -> dict[str, Any]:
        """The answer of ``kind``: from the cache, or from the job deriving it (started if there is none).

        Waits for the first part (A_i, T, J; D), then for the others up to ``budget`` seconds (None: until
        every part has ended); the job goes on after the answer.  ``timeout`` is the first part's time limit and
        the budget of each later part (default: the settings'); a job already running keeps its own.
        """
        cached = await self.lookup(kind, robot)
        if cached is not None:
            return cached
        key = cache_key(kind, spec_key(robot))
        job = self._inflight.get(key)
        if job is None:
            self._admit()
            job = _Job(kind, key)
            self._inflight[key] = job
            # the computation is its own task: a client that goes away does not cancel it for the others
            job.task = asyncio.ensure_future(self._run_job(job, robot, timeout))
            job.task.add_done_callback(lambda _: self._inflight.pop(key, None) if self._inflight.get(key) is job else None)
        await job.wait(lambda: job.final or job.error is not None or bool(job.parts), None)
        if job.error is not None:
            raise job.error
        await job.wait(lambda: job.final, budget)
        return job.answer()

    def progress(self, kind: str, robot: Robot) -> dict[str, Any] | None:
        """The answer so far of a job deriving ``kind`` for ``robot`` (None when there is none, or no part yet)."""
        job = self._inflight.get(cache_key(kind, spec_key(robot)))
        return job.answer() if job is not None and job.parts and job.error is None else None

    async def _run_job(self, job: _Job, robot: Robot, timeout: float | None) -> None:
        """Run the stages of ``job`` one after another in the workers; cache the final answer."""
        from app.symbolic.derivation import STAGES, unfinished_part

        first_limit = timeout or self.settings.derive_timeout
        budget = timeout or (self.settings.singularity_budget if job.kind == "kinematics" else self.settings.dynamics_budget)
        state = None
        transient = False  # a part lost to a stopping pool or a dead worker: not cached, the next request tries again
        later_started = None
        try:
            for index, (name, _) in enumerate(STAGES[job.kind]):
                if index == 0:
                    limit, seconds = first_limit, None
                else:
                    later_started = later_started or time.monotonic()
                    seconds = budget - (time.monotonic() - later_started)
                    if seconds <= 0:
                        job.add(name, unfinished_part(name, f"not started within the budget of {budget:g} s"))
                        break
                    limit = seconds + STAGE_GRACE  # a stage that can stop itself at its deadline gets the time to say so
                try:
                    part, state = await self._run(job.kind, limit, run_stage_task, (job.kind, name, robot, state, seconds),
                                                  label=f"the {job.kind} derivation", limit=first_limit if index == 0 else budget)
                except ProblemError as error:
                    if index == 0:
                        job.error = error
                        return
                    transient = error.status == 503
                    reason = (f"did not finish within its budget of {budget:g} s" if error.status == 504 else error.detail)
                    job.add(name, unfinished_part(name, reason))
                    break
                if index == 0:
                    self.computed += 1
                    self.runs[job.kind] += 1
                job.add(name, part)
                if state is None:
                    break
            job.final = True
            if not transient:
                await asyncio.to_thread(self.cache.put, job.key, job.answer())
        except Exception as error:  # noqa: BLE001 - a job never dies silently: its waiters get an answer
            log.exception("%s derivation job failed", job.kind)
            if not job.parts:
                job.error = (
                    error
                    if isinstance(error, ProblemError)
                    else ProblemError(503, "the derivation failed unexpectedly; try again", headers={"Retry-After": "1"})
                )
        finally:
            job.final = True
            job.notify()

    def _admit(self) -> None:
        """Back-pressure shared by derivations and checks: 503 with Retry-After once the queue is full."""
        if len(self._inflight) + self._tasks >= self.settings.queue_size:
            raise ProblemError(503, "too many derivations are waiting; try again shortly", headers={"Retry-After": "2"})

    async def check(self, robot: Robot, target: str, answer: str) -> dict[str, Any]:
        """Check an answer in a worker (not cached: answers vary), against the cached derivation or the parts of one
        under way when they hold the target; 504 when the derivation ended without the part holding it."""
        from app.symbolic.checker import expected_text, missing_part, target_kind

        expected = None
        kind = target_kind(target)
        if kind is not None and (kind == "kinematics" or robot.has_dynamics):
            derivation = await self.lookup(kind, robot) or self.progress(kind, robot)
            if derivation is not None:
                missing = missing_part(robot, target, derivation)
                if missing is not None:
                    raise ProblemError(504, missing, [{"loc": ["target"], "msg": missing}])
                expected = expected_text(robot, target, derivation)
            else:
                self.prepare(kind, robot)
        return await self.run_task("check", run_check, (robot, target, answer, expected), self.settings.derive_timeout)

    async def run_task(self, kind: str, function, args: tuple, timeout: float, label: str | None = None, limit: float | None = None) -> Any:
        """Run ``function(*args)`` in a worker under the shared queue limit; ``timeout`` ends it (504 with ``label``,
        "the {kind} derivation" by default, and ``limit``, the limit to name, by default ``timeout``)."""
        self._admit()
        self._tasks += 1
        try:
            result = await self._run(kind, timeout, function, args, label, limit)
        finally:
            self._tasks -= 1
        self.computed += 1
        self.runs[kind] += 1
        return result

    async def run_background(self, kind: str, function, args: tuple, timeout: float, label: str | None = None) -> Any:
        """Like :meth:`run_task` for the server's own background work (compiling evaluate kernels, one at a time):
        outside the clients' queue limit and not in :attr:`computed` (counted in ``runs[kind]`` only)."""
        result = await self._run(kind, timeout, function, args, label)
        self.runs[kind] += 1
        return result

    async def _run(self, kind: str, timeout: float, function, args: tuple, label: str | None = None, limit: float | None = None) -> Any:
        if self._pool is None:
            raise ProblemError(503, "the derivation workers are not running", headers={"Retry-After": "2"})
        label = label or f"the {kind} derivation"
        for attempt in range(2):
            try:
                task = self._pool.schedule(function, args=args, timeout=timeout)
            except RuntimeError:  # pebble's pool is in an error state (e.g. every worker was killed at once)
                if self._stopping:
                    raise ProblemError(503, "the derivation workers are stopping", headers={"Retry-After": "2"}) from None
                log.warning("derivation pool unusable; restarting it")
                self.stop()
                self.start()
                continue
            try:
                return await asyncio.wrap_future(task)
            except FutureTimeout:
                raise ProblemError(504, f"{label} took longer than its limit of {limit or timeout:g} s") from None
            except BrokenProcessPool:
                if self._stopping:
                    raise ProblemError(503, "the derivation workers are stopping", headers={"Retry-After": "2"}) from None
                log.warning("derivation pool broken; restarting it")
                self.stop()
                self.start()
                continue
            except ProcessExpired as error:
                # the worker died (killed, or over its memory limit at C level): pebble replaces it
                log.warning("derivation worker died (%s); attempt %d", error, attempt + 1)
                continue
            except MemoryError:
                raise ProblemError(422, f"{label} needs more memory than its limit") from None
            except ValueError as error:
                if kind == "check":
                    where = "answer" if "answer" in str(error) else "target"
                else:
                    where = "robot" if kind in KINDS else "body"
                raise ProblemError(422, str(error), [{"loc": [where], "msg": str(error)}]) from None
        raise ProblemError(503, "the derivation worker stopped unexpectedly; try again", headers={"Retry-After": "1"})
