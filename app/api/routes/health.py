"""GET /healthz."""

from fastapi import APIRouter, Request

from app import __version__
from app.api.schemas import Health

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=Health)
def healthz(request: Request) -> Health:
    """Up, the version, and whether the classroom's room bus (Redis, when replicas share rooms) and the derivation
    cache's store (SQLite or Redis) answer.  A sync route: the cache's Redis PING (≤ 1 s) runs in the threadpool."""
    rooms = getattr(request.app.state, "rooms", None)
    bus = rooms.bus.status() if rooms is not None else None
    service = getattr(request.app.state, "workers", None)
    cache = service.cache.status() if service is not None else None
    healthy = all(part is None or part["connected"] for part in (bus, cache))
    return Health(status="ok" if healthy else "degraded", version=__version__, room_bus=bus, derivation_cache=cache)
