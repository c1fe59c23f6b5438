"""Compiled kernels built in the background: the first evaluate of a robot asks, later ones run compiled code.

When :func:`app.numeric.evaluate.evaluate` meets a robot without a kernel it answers with the direct
algorithms and calls the listener registered here (:func:`app.numeric.kernels.listen`), from whatever
thread it runs in.  The builder then, on the event loop and one robot at a time:

1. reads the robot's kinematics and dynamics derivations from the derivation cache (it never derives just
   for a kernel: the built-in robots are warmed at start-up, a page derives what it shows; a robot not
   derived yet keeps the direct path and may ask again after :data:`RETRY_SECONDS`);
2. compiles and checks the kernel in a worker (:func:`app.numeric.kernels.build_kernel`, time-limited,
   outside the clients' queue limit, not counted as a client's computation);
3. installs it in this process, so the next evaluate of that robot (an API request, a page session, a
   classroom room) uses it.  The switch is invisible: same numbers to round-off, same shapes.

A robot whose kernel cannot be built keeps the direct path (logged, not retried); a build refused because
the workers were busy (503) is asked for again by a later evaluate.

The same builder compiles the inverse-kinematics solver of general position a compiled model asks for
(:func:`app.numeric.ik_closed.listen`, after its first targets): in a worker, since LLVM holds the GIL for
most of its 0.15–0.6 s, then handed to the model (the float solver answers meanwhile).
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable
from typing import Any

from app.api.problems import ProblemError
from app.api.workers import Workers
from app.model.robot import Robot
from app.numeric import ik_closed, kernels

log = logging.getLogger("dhlab.kernels")
BUILD_TIMEOUT = 120.0  # seconds for reading back, CSE, LLVM and the check in a worker (PUMA 560: 4-7 s loaded)
RETRY_SECONDS = 10.0  # a robot whose derivations were not cached yet may ask again after this
MAX_WAITING = 32  # robots waiting for a build; more (a class editing tables: every edit is a new robot) are not queued


class KernelBuilder:
    """Builds the kernels evaluate asks for, one at a time, with the derivation service's workers."""

    def __init__(self, workers: Workers):
        self.workers = workers
        self._loop: asyncio.AbstractEventLoop | None = None
        self._queue: asyncio.Queue[tuple[Any, tuple]] | None = None  # (the build coroutine, its arguments)
        self._task: asyncio.Task | None = None
        self.built: dict[str, str] = {}  # spec key -> "compiled" | the reason it was not (for tests, benchmarks)

    def start(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._queue = asyncio.Queue()
        self._task = asyncio.ensure_future(self._run())
        kernels.listen(self.request)
        ik_closed.listen(self.request_ik_solver)

    async def stop(self) -> None:
        kernels.unlisten(self.request)
        ik_closed.unlisten(self.request_ik_solver)
        if self._task is not None:
            self._task.cancel()
            try:
                await self._task
            except (asyncio.CancelledError, Exception):  # noqa: BLE001 - stopping
                pass
            self._task = None

    def request(self, robot: Robot, key: str) -> None:
        """Ask for the kernel of ``robot`` (any thread; :func:`app.numeric.kernels.request_kernel` deduplicates)."""
        if not self._enqueue(self.build, (robot, key)):
            kernels.forget(key)  # not queued: a later evaluate of this robot asks again

    def request_ik_solver(self, structure: Any, install: Callable[..., None]) -> None:
        """Ask for the compiled IK solver of ``structure`` (any thread; :func:`app.numeric.ik_closed.listen`)."""
        if not self._enqueue(self.build_ik_solver, (structure, install)):
            install(None, True)  # not queued: a later target of that model asks again

    def _enqueue(self, build: Any, args: tuple) -> bool:
        """Queue ``build(*args)`` on the loop (from any thread); False when the loop is gone or the queue is full."""
        loop = self._loop
        if loop is None or loop.is_closed() or self._queue.qsize() >= MAX_WAITING:
            return False
        try:
            loop.call_soon_threadsafe(self._queue.put_nowait, (build, args))
        except RuntimeError:  # the loop closed meanwhile
            return False
        return True

    async def _run(self) -> None:
        while True:
            build, args = await self._queue.get()
            try:
                await build(*args)
            except asyncio.CancelledError:
                if build == self.build:
                    kernels.forget(args[1])
                raise

    async def build_ik_solver(self, structure: Any, install: Callable[..., None]) -> None:
        """Compile the IK solver in a worker and hand it over; busy workers (503): a later target asks again."""
        try:
            solver = await self.workers.run_background("ik-solver", ik_closed.compiled_solver, (structure,), BUILD_TIMEOUT,
                                                       label="compiling the inverse-kinematics solver")
        except ProblemError as error:
            install(None, error.status == 503)
            log.info("no compiled IK solver (the float solver answers): %s", error.detail)
            return
        except Exception:  # noqa: BLE001 - best effort: the float solver keeps answering
            install(None, False)
            log.exception("compiling an IK solver failed")
            return
        install(solver, False)

    async def build(self, robot: Robot, key: str) -> None:
        """Read the cached derivations, compile in a worker, install; without them, ask again later."""
        from app.numeric.kernels import build_kernel

        try:
            kinematics = await self.workers.lookup("kinematics", robot)
            dynamics = await self.workers.lookup("dynamics", robot) if robot.has_dynamics else None
            if kinematics is None or (robot.has_dynamics and dynamics is None):
                # not derived yet (a page, a lesson or warming derives them): never derive just for a kernel,
                # but let an evaluate of this robot ask again in a while
                self.built[key] = "waiting for the derivations"
                self._loop.call_later(RETRY_SECONDS, kernels.forget, key)
                return
            if dynamics is not None and dynamics.get("status", "complete") != "complete":
                # a staged answer whose C, φ or τ did not finish within its budget: the direct path answers
                self.built[key] = "the dynamics derivation did not finish: " + "; ".join(
                    note for part in dynamics.get("parts", []) for note in part["unfinished"])
                return
            kernel = await self.workers.run_background("kernel", build_kernel, (robot, kinematics, dynamics), BUILD_TIMEOUT,
                                                           label="compiling the kernel")
        except ProblemError as error:
            if error.status == 503:  # stopping or the pool broke: a later evaluate asks again
                kernels.forget(key)
            self.built[key] = error.detail
            log.info("no compiled kernel for %s (direct path): %s", robot.name, error.detail)
            return
        except Exception as error:  # noqa: BLE001 - best effort: the direct path keeps answering
            self.built[key] = f"{type(error).__name__}: {error}"
            log.exception("compiling the kernel of %s failed", robot.name)
            return
        kernels.install(key, kernel)
        self.built[key] = "compiled"
        log.info("compiled kernel of %s installed", robot.name)
