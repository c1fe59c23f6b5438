"""The ASGI application (``app.main:app``), built by :func:`create_app`.

The API routes live in ``app/api`` (one router per concern); this module only
assembles them.  The full REST service of CONTRACT.md is the API issue's work;
until then the app serves the health check and the built-in robots.
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI

from app import __version__
from app.api.robots import router as robots_router


def create_app(settings: dict[str, Any] | None = None) -> FastAPI:
    app = FastAPI(title="dhlab", version=__version__, description="Robot-arm kinematics and dynamics from DH tables, derived step by step.")

    @app.get("/healthz")
    def healthz() -> dict[str, str]:
        return {"status": "ok", "version": __version__}

    app.include_router(robots_router)
    return app


app = create_app()
