"""Routes under /api/v1: each router is declared with its full prefix and served as built, never rebuilt."""

from __future__ import annotations

from collections.abc import Iterable

from fastapi import APIRouter, FastAPI
from fastapi.routing import APIRoute, APIWebSocketRoute

from . import fastapi_v1_check  # noqa: F401  (in place before any route is built: every router imports V1 from here)

V1 = "/api/v1"


def add_routes(app: FastAPI, routers: Iterable[APIRouter]) -> None:
    """Serve the routers' routes from the app's own router, the route objects their decorators built.

    ``include_router`` would build every route a second time: FastAPI 0.168 derives an included router's routes
    afresh (dependency analysis, response fields), half the start-up's route work, and routes each request through
    one more router per level. A router's prefix must start with ``/api/v1`` (``APIRouter(prefix=V1 + "/x")``).
    """
    for r in routers:
        if r.prefix != V1 and not r.prefix.startswith(V1 + "/"):
            raise ValueError(f"router with prefix {r.prefix!r}: its routes must be under {V1} (prefix=V1 + ...)")
        for route in r.routes:
            if not isinstance(route, APIRoute | APIWebSocketRoute):
                raise ValueError(f"router {r.prefix!r}: {route!r} is not a path operation (include_router is not used)")
        app.router.routes.extend(r.routes)
