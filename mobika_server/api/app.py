"""The FastAPI application: its lifespan owns the robot; routers under /api/v1; the ward view at /."""

from __future__ import annotations

from collections.abc import AsyncIterator, Callable, Sequence
from contextlib import asynccontextmanager
from pathlib import Path

import fastapi_offline
from fastapi import FastAPI
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import HTMLResponse, RedirectResponse
from fastapi.staticfiles import StaticFiles

from .. import __version__
from ..auth import Role
from ..component import Component
from ..components import COMPONENTS
from ..config import PACKAGE_ROOT, Config
from ..runtime import Robot
from .errors import install_error_handlers
from .guard import RequestGuard
from .head import HeadCheck
from .hosts import HostCheck
from .lane import SlowLane
from .openapi import install_openapi
from .rpc import setup as rpc_setup
from .routers import (
    approach,
    auth,
    costmap,
    localization,
    locations,
    map,
    mapping,
    motion,
    persons,
    sim,
    status,
    tasks,
    ws,
)
from .streams import ScanCache
from .v1 import add_routes

STATIC_DIR = PACKAGE_ROOT / "static"
# Swagger UI's files from a maintained package, so /docs works on a robot without internet
DOCS_ASSETS = Path(fastapi_offline.__file__).parent / "static"
DOCS_ASSETS_URL = "/static-docs"


def create_app(
    cfg: Config,
    robot_factory: Callable[[Config], Robot] | None = None,
    components: Sequence[type[Component]] = COMPONENTS,
) -> FastAPI:
    """Build the app; the robot is created and started in the lifespan, and stopped when it ends.

    The routers of every configured component are included beside the core's; ``robot_factory`` (tests) must build
    a robot with the same components.
    """
    if robot_factory is None:
        def robot_factory(c: Config) -> Robot:
            return Robot(c, components=components)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        robot = robot_factory(cfg)
        await robot.start()
        app.state.robot = robot
        try:
            yield
        finally:
            app.state.robot = None
            await robot.stop()

    app = FastAPI(
        title="mobika-server",
        version=__version__,
        summary="API of the MobiKa care robot: status, teleop, e-stop, tablet axis, map, streams",
        lifespan=lifespan,
        docs_url=None,
        redoc_url=None,
    )
    app.state.robot = None
    app.state.listen_host = None  # serve() tells: the kiosk URL uses the LAN address if it is a wildcard

    def role_of(token: str) -> Role | None:
        robot = app.state.robot
        return None if robot is None else robot.tokens.role_of(token)

    public = [auth.LOGIN_PATH] + [p for cls in components if cls.section(cfg) is not None for p in cls.public_paths]
    hosts = HostCheck(cfg.server.allowed_hosts)
    app.state.slow_lane = SlowLane(cfg.server.slow_lane_per_turn)
    # the guard's checks of a request's head, shared with the connection protocol (serve), which runs them first
    app.state.head_check = HeadCheck(
        limits=lambda: cfg.server, hosts=hosts, public=public, frame_src=cfg.apps.page_origins if cfg.apps.enabled else ()
    )
    app.add_middleware(RequestGuard, role_of=role_of, head=app.state.head_check, lane=app.state.slow_lane)
    app.state.scan_cache = ScanCache()
    install_error_handlers(app)
    routers = (status, map, mapping, costmap, motion, localization, locations, persons, approach, tasks, auth, sim, ws)
    add_routes(app, [m.router for m in routers])
    add_routes(app, [r for cls in components if cls.section(cfg) is not None for r in cls.routers])

    @app.get("/", include_in_schema=False)
    def index() -> RedirectResponse:
        return RedirectResponse("/ward/")

    @app.get("/docs", include_in_schema=False)
    def docs() -> HTMLResponse:
        return get_swagger_ui_html(
            openapi_url=app.openapi_url,
            title="mobika-server API",
            swagger_js_url=f"{DOCS_ASSETS_URL}/swagger-ui-bundle.js",
            swagger_css_url=f"{DOCS_ASSETS_URL}/swagger-ui.css",
            swagger_favicon_url=f"{DOCS_ASSETS_URL}/favicon.png",
        )

    app.mount(DOCS_ASSETS_URL, StaticFiles(directory=DOCS_ASSETS), name="docs-assets")

    install_openapi(app)
    if (STATIC_DIR / "tablet").is_dir():  # the resident's kiosk (before the dashboard: its files are in static/)
        app.mount("/tablet", StaticFiles(directory=STATIC_DIR / "tablet", html=True), name="tablet")
    if (STATIC_DIR / "ward").is_dir():  # the staff's first screen (it imports shared modules from /dashboard/js)
        app.mount("/ward", StaticFiles(directory=STATIC_DIR / "ward", html=True), name="ward")
    if (STATIC_DIR / "call").is_dir():  # the caller's page of telepresence (a guest link's token)
        app.mount("/call", StaticFiles(directory=STATIC_DIR / "call", html=True), name="call")
    if STATIC_DIR.is_dir():
        app.mount("/dashboard", StaticFiles(directory=STATIC_DIR, html=True), name="dashboard")
    rpc_setup.install(app)
    return app
