"""The ASGI application (``app.main:app``), built by :func:`create_app`.

Routers live in ``app/api/routes`` (one per concern), thin layers over the
pure core.  Start-up opens the derivation cache, starts the worker pool and
warms the cache for the built-in robots in the background.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from pathlib import Path
from typing import Any

from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles
from fastapi_offline import FastAPIOffline

from app import __version__
from app.api.cache import DerivationCache
from app.api.kernels import KernelBuilder
from app.api.middleware import BodyLimitMiddleware, SecureHeadersMiddleware
from app.api.problems import install_problem_handlers
from app.api.routes import check, derivations, evaluate, export, health, ik, imports, robots, session, viewer
from app.api.routes import rooms as classroom_rooms
from app.api.routes import simulate as simulation
from app.api.settings import Settings
from app.api.spec_schema import publish_spec_schema
from app.api.wire import WireMiddleware
from app.api.workers import Workers
from app.classroom.rooms import RoomRegistry
from app.model.spec import builtin_robot_ids, load_robot
from app.numeric import kernels
from app.viewer.hub import ViewerHub

log = logging.getLogger("dhlab")
STATIC = Path(__file__).resolve().parents[1] / "static"
WARM_TIMEOUT = 600.0


async def warm_builtin_cache(service: Workers) -> None:
    """Derive every built-in robot once, one at a time, so the first students get cached answers; then ask for
    their compiled evaluate kernels.  The fewest joints first: the textbook arms are ready within seconds, the
    six- and seven-axis library arms (minutes of CPU on two cores) come last, in one worker, the other free."""
    for robot_id in sorted(builtin_robot_ids(), key=lambda robot_id: load_robot(robot_id).dof):
        robot = load_robot(robot_id)
        kinds = ["kinematics"] + (["dynamics"] if robot.has_dynamics else [])
        for kind in kinds:
            try:
                await service.derive(kind, robot, timeout=WARM_TIMEOUT)
            except asyncio.CancelledError:
                raise
            except Exception as error:  # warming is best effort; requests report their own errors
                log.info("warming %s %s skipped: %s", robot_id, kind, getattr(error, "detail", error))
    # then their compiled kernels, one at a time in the background (app.api.kernels), from the cached derivations
    for robot_id in builtin_robot_ids():
        robot = load_robot(robot_id)
        kernels.request_kernel(robot, kernels.robot_key(robot))


def room_bus(settings: Settings):
    """The classroom's bus: Redis when DHLAB_REDIS_URL is set (replicas share rooms), else this process's memory."""
    if not settings.redis_url:
        return None
    from app.classroom.redis_bus import RedisBus

    return RedisBus(settings.redis_url, settings.redis_prefix)


def derivation_cache(settings: Settings) -> DerivationCache:
    """The derivation cache: memory in front of Redis when DHLAB_CACHE_REDIS_URL is set, else of SQLite under DHLAB_CACHE_DIR."""
    if settings.cache_redis_url:
        from app.api.redis_cache import RedisStore

        store = RedisStore(settings.cache_redis_url, settings.redis_prefix, ttl_s=settings.cache_ttl_days * 86400)
        return DerivationCache(store=store)
    return DerivationCache(settings.cache_dir, max_bytes=int(settings.cache_max_mb * 2**20))


def create_app(settings: Settings | dict[str, Any] | None = None) -> FastAPIOffline:
    if isinstance(settings, dict):
        settings = Settings(**settings)
    settings = settings or Settings()

    @contextlib.asynccontextmanager
    async def lifespan(app):
        cache = derivation_cache(settings)
        service = Workers(settings, cache)
        service.start()
        app.state.workers = service
        kernel_builder = KernelBuilder(service)
        kernel_builder.start()
        app.state.kernels = kernel_builder
        hub = ViewerHub()
        hub.start()
        app.state.viewer = hub
        app.state.rooms = RoomRegistry(room_bus(settings), stages=classroom_rooms.stage_factory(app))
        await app.state.rooms.start()
        warming = asyncio.create_task(warm_builtin_cache(service)) if settings.warm_builtins else None
        try:
            yield
        finally:
            if warming is not None:
                warming.cancel()
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await warming
            await app.state.rooms.stop()
            await kernel_builder.stop()
            hub.stop()
            await service.shutdown()
            cache.close()

    app = FastAPIOffline(
        title="dhlab",
        version=__version__,
        description="Robot-arm kinematics and dynamics from DH tables, derived step by step in the textbook's notation.",
        lifespan=lifespan,
    )
    app.state.settings = settings
    install_problem_handlers(app)
    publish_spec_schema(app)
    for module in (health, robots, derivations, evaluate, ik, check, session, viewer, export, imports, classroom_rooms, simulation):
        app.include_router(module.router)

    @app.get("/", include_in_schema=False)
    def index() -> FileResponse:
        return FileResponse(STATIC / "index.html", media_type="text/html", headers={"cache-control": "no-cache"})

    @app.get("/favicon.ico", include_in_schema=False)
    def favicon() -> FileResponse:
        return FileResponse(STATIC / "favicon.svg", media_type="image/svg+xml")

    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    app.mount("/viser", StaticFiles(directory=viewer.VISER_CLIENT, html=True), name="viser")

    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins, allow_methods=["GET", "POST"], allow_headers=["content-type"])
    app.add_middleware(SecureHeadersMiddleware)
    app.add_middleware(BodyLimitMiddleware, max_bytes=settings.max_body_bytes)
    app.add_middleware(WireMiddleware)  # outermost: it sees the server's own websocket send (app.api.wire)
    return app


app = create_app()
