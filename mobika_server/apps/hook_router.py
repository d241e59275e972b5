"""/api/v1/apps/{app_id}/webhooks: an app registers its own webhooks (URL, event types) and reads, replays and
re-enables their deliveries; staff (apps:admin) may do the same for any app."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from fastapi import APIRouter, HTTPException, Path, Query, Request
from pydantic import Field

from ..api.deps import allow, component
from ..api.schemas import Strict
from ..api.v1 import V1
from ..auth import Role
from ..scopes import Scope
from .events import EVENT_TYPES
from .owned import owned_app
from .registry import APP_ID

router = APIRouter(prefix=V1 + "/apps/{app_id}/webhooks", tags=["apps"])
HooksAllowed = Annotated[Role, allow(Scope.APPS_ADMIN, Scope.APPS_WEBHOOKS)]
AppsDep = Annotated[Any, component("apps")]
AppId = Annotated[str, Path(pattern=APP_ID, description="the app's id (an app token: its own)")]
HookId = Annotated[int, Path(ge=1, le=2**63 - 1, description="the id POST /apps/{app_id}/webhooks answered")]
DeliveryId = Annotated[int, Path(ge=1, le=2**63 - 1, description="a delivery's id")]
families = sorted({t.split(".")[0] + ".*" for t in EVENT_TYPES})
EventPattern = Literal[tuple(["*", *families, *sorted(EVENT_TYPES)])]  # type: ignore[valid-type]


class HookBody(Strict):
    url: str = Field(..., min_length=8, max_length=2000,
                     description="http(s) URL the events are POSTed to; its host must be in [apps.webhooks] hosts")
    events: list[EventPattern] = Field(..., min_length=1, max_length=64,
                                       description="event types ('alert.raised'), families ('alert.*') or '*'")


def _app(request: Request, apps: Any, app_id: str) -> Any:
    return owned_app(request, apps, app_id, "manages only its own webhooks")


def _found(value: Any, what: str) -> Any:
    if value is None:
        raise HTTPException(404, f"no {what}")
    return value


@router.post("", status_code=201, summary="Register a webhook of the app; its signing secret is in the answer, once")
async def create_webhook(app_id: AppId, body: HookBody, request: Request, apps: AppsDep, _: HooksAllowed
                         ) -> dict[str, Any]:
    return await apps.hooks.register(_app(request, apps, app_id), body.url, list(body.events))


@router.get("", summary="The app's webhooks (never a secret)")
async def list_webhooks(app_id: AppId, request: Request, apps: AppsDep, _: HooksAllowed) -> list[dict[str, Any]]:
    return apps.hooks.list(_app(request, apps, app_id).id)


@router.delete("/{hook_id}", summary="Delete a webhook and its deliveries")
async def delete_webhook(app_id: AppId, hook_id: HookId, request: Request, apps: AppsDep, _: HooksAllowed
                         ) -> dict[str, Any]:
    return _found(await apps.hooks.remove(_app(request, apps, app_id).id, hook_id), f"webhook {hook_id}")


@router.post("/{hook_id}/enable", summary="Deliver to a webhook again after a 410 Gone disabled it")
async def enable_webhook(app_id: AppId, hook_id: HookId, request: Request, apps: AppsDep, _: HooksAllowed
                         ) -> dict[str, Any]:
    return _found(await apps.hooks.enable(_app(request, apps, app_id).id, hook_id), f"webhook {hook_id}")


@router.get("/{hook_id}/deliveries", summary="A webhook's deliveries, newest first")
async def webhook_deliveries(
    app_id: AppId, hook_id: HookId, request: Request, apps: AppsDep, _: HooksAllowed,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
) -> list[dict[str, Any]]:
    found = await apps.hooks.deliveries(_app(request, apps, app_id).id, hook_id, limit)
    return _found(found, f"webhook {hook_id}")


@router.get("/{hook_id}/deliveries/{delivery_id}", summary="A delivery with every attempt and the response it got")
async def webhook_delivery(app_id: AppId, hook_id: HookId, delivery_id: DeliveryId, request: Request,
                           apps: AppsDep, _: HooksAllowed) -> dict[str, Any]:
    found = await apps.hooks.delivery(_app(request, apps, app_id).id, hook_id, delivery_id)
    return _found(found, f"delivery {delivery_id} of webhook {hook_id}")


@router.post("/{hook_id}/deliveries/{delivery_id}/replay", status_code=202,
             summary="Send a delivery again: the same webhook-id and body, a fresh round of attempts")
async def replay_delivery(app_id: AppId, hook_id: HookId, delivery_id: DeliveryId, request: Request,
                          apps: AppsDep, _: HooksAllowed) -> dict[str, Any]:
    found = await apps.hooks.replay(_app(request, apps, app_id).id, hook_id, delivery_id)
    return _found(found, f"delivery {delivery_id} of webhook {hook_id}")
