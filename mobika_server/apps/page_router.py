"""An app's page in the kiosk's Activities: the app (or staff) sets its URL, titles and icon; the kiosk asks for a
stream ticket as that app, so the page's JSON-RPC calls (through the kiosk's bridge) have the app's scopes only."""

from __future__ import annotations

from typing import Annotated, Any
from urllib.parse import urlsplit

from fastapi import APIRouter, HTTPException, Path, Request
from pydantic import Field

from ..api.deps import RobotDep, allow, component
from ..api.schemas import Strict
from ..api.v1 import V1
from ..auth import Role
from ..errors import InvalidRequest
from ..scopes import Scope
from .owned import owned_app
from .registry import APP_ID

router = APIRouter(prefix=V1, tags=["apps"])
PageAllowed = Annotated[Role, allow(Scope.APPS_ADMIN, Scope.TABLET_PAGE)]
KioskOnly = Annotated[Role, allow(Scope.TABLET_KIOSK)]
AppsDep = Annotated[Any, component("apps")]
AppId = Annotated[str, Path(pattern=APP_ID, description="the app's id (an app token: its own)")]
ICON = r"^data:image/(png|jpeg|svg\+xml);base64,[A-Za-z0-9+/]+={0,2}$"


class Titles(Strict):
    de: str = Field(..., min_length=1, max_length=40, description="the tile's title in German")
    en: str = Field(..., min_length=1, max_length=40, description="the tile's title in English")


class PageBody(Strict):
    url: str = Field(..., min_length=8, max_length=2000,
                     description="the page (http or https), from one of [apps] page_origins")
    title: Titles
    icon: str | None = Field(None, max_length=65536, pattern=ICON,
                             description="the tile's picture: a data: URI of a PNG, JPEG or SVG image (≤ 64 KiB)")


def check_page_url(url: str, origins: list[str]) -> str:
    """``url`` if it is served from one of the allowed origins (the kiosk frames only those)."""
    try:
        parts = urlsplit(url)
        port = parts.port
    except ValueError as err:
        raise InvalidRequest("url", f"not a URL: {err}") from err
    if parts.scheme not in ("http", "https") or not parts.hostname or parts.username or parts.password:
        raise InvalidRequest("url", "must be an http:// or https:// URL with a host and no credentials")
    origin = f"{parts.scheme}://{parts.netloc.lower()}" if port is not None else f"{parts.scheme}://{parts.hostname}"
    if origin not in origins:
        allowed = ", ".join(origins) or "none: staff allow origins in [apps] page_origins"
        raise InvalidRequest("url", f"origin {origin!r} is not allowed for app pages (allowed: {allowed})")
    return url


def _app(request: Request, apps: Any, app_id: str) -> Any:
    return owned_app(request, apps, app_id, "sets only its own page")


@router.put("/apps/{app_id}/page", summary="Show the app's page in the kiosk's Activities (URL, titles, icon)")
async def set_page(app_id: AppId, body: PageBody, request: Request, apps: AppsDep, _: PageAllowed
                   ) -> dict[str, Any]:
    app = _app(request, apps, app_id)
    check_page_url(body.url, apps.cfg.page_origins)
    return apps.set_page(app.id, body.model_dump())


@router.delete("/apps/{app_id}/page", summary="Take the app's page off the kiosk")
async def delete_page(app_id: AppId, request: Request, apps: AppsDep, _: PageAllowed) -> dict[str, Any]:
    return apps.set_page(_app(request, apps, app_id).id, None)


@router.post("/tablet/apps/{app_id}/ticket",
             summary="The kiosk's stream ticket as an app with a page: its bridge calls with the app's scopes")
async def app_ticket(app_id: AppId, robot: RobotDep, apps: AppsDep, _: KioskOnly) -> dict[str, Any]:
    app = apps.file.by_id(app_id)
    if app is None or app.page is None:
        raise HTTPException(404, f"no app {app_id!r} with a kiosk page")
    ticket = robot.tokens.issue_ticket(Role.APP, app=app.id)
    return {"ticket": ticket, "expires_in": robot.tokens.ticket_ttl, "app": app.id, "scopes": sorted(app.scopes)}
