"""REST API of alerts (list, one with its ladder, ack, resolve) and of webhook deliveries (list, replay)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from fastapi import APIRouter, HTTPException, Path, Query, Request
from pydantic import Field

from ...api.deps import actor, allow, component
from ...api.params import Instant, RowId
from ...api.schemas import Strict
from ...api.v1 import V1
from ...auth import Role
from ...scopes import Scope
from .errors import AlertNotFound
from .model import Kind, State

router = APIRouter(prefix=V1 + "/alerts", tags=["alerts"])
AlertsAck = Annotated[Role, allow(Scope.ALERTS_ACK)]
AlertsAdmin = Annotated[Role, allow(Scope.ALERTS_ADMIN)]
AlertsRead = Annotated[Role, allow(Scope.ALERTS_READ)]
webhooks_router = APIRouter(prefix=V1 + "/webhooks", tags=["alerts"])
Alerts = Annotated[Any, component("alerts")]
AlertId = Annotated[RowId, Path(description="the alert's id")]
DeliveryId = Annotated[RowId, Path(description="the delivery's id")]
TargetName = Annotated[str, Path(pattern=r"^[a-z][a-z0-9_\-]{0,31}$", description="a webhook target's name")]


class ActionBody(Strict):
    by: str | None = Field(
        None, min_length=1, max_length=80,
        description="who acts (a name) for a role token; a staff login is named by its account; else the role",
    )


def _not_found(err: AlertNotFound) -> HTTPException:
    return HTTPException(404, str(err))


@router.get("", summary="Alerts, newest first (filters: state, kind, since)")
async def list_alerts(
    alerts: Alerts, _: AlertsRead,
    state: Annotated[list[State] | None, Query(description="open, acknowledged, resolved (repeatable)")] = None,
    kind: Annotated[list[Kind] | None, Query(description="alert kinds (repeatable)")] = None,
    since: Annotated[Instant | None, Query(description="ISO 8601 with a UTC offset: alerts raised at or after")] = None,
) -> list[dict[str, Any]]:
    states = [s.value for s in state or ()]
    kinds = [k.value for k in kind or ()]
    return await alerts.list(states, kinds, None if since is None else since.timestamp())


@router.get("/targets", summary="The ladder's targets and how they fare (operator; URLs redacted)")
async def targets(alerts: Alerts, _: AlertsAdmin) -> dict[str, Any]:
    return alerts.diagnostics()


@router.get("/{alert_id}", summary="One alert with its escalation steps and deliveries")
async def get_alert(alert_id: AlertId, alerts: Alerts, _: AlertsRead) -> dict[str, Any]:
    try:
        return await alerts.get(alert_id)
    except AlertNotFound as err:
        raise _not_found(err) from err


async def _act(
    request: Request, alerts: Any, alert_id: int, action: str, role: Role, body: ActionBody | None
) -> dict[str, Any]:
    who = actor(request, role, body.by if body is not None else None)
    try:
        return await (alerts.acknowledge if action == "ack" else alerts.resolve)(alert_id, who)
    except AlertNotFound as err:
        raise _not_found(err) from err


@router.post("/{alert_id}/ack", summary="Acknowledge an open alert: its escalation stops")
async def acknowledge(
    request: Request, alert_id: AlertId, alerts: Alerts, role: AlertsAck, body: ActionBody | None = None
) -> dict[str, Any]:
    return await _act(request, alerts, alert_id, "ack", role, body)


@router.post("/{alert_id}/resolve", summary="Resolve an alert")
async def resolve(
    request: Request, alert_id: AlertId, alerts: Alerts, role: AlertsAck, body: ActionBody | None = None
) -> dict[str, Any]:
    return await _act(request, alerts, alert_id, "resolve", role, body)


@webhooks_router.get("/deliveries", summary="Webhook deliveries, newest first")
async def list_deliveries(
    alerts: Alerts, _: AlertsRead,
    state: Literal["pending", "delivered", "failed", "skipped"] | None = None,
    target: Annotated[str | None, Query(max_length=32)] = None,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
) -> list[dict[str, Any]]:
    return await alerts.webhook_deliveries(state, target, limit)


@webhooks_router.get("/deliveries/{delivery_id}", summary="One webhook delivery with every attempt and response")
async def get_delivery(delivery_id: DeliveryId, alerts: Alerts, _: AlertsRead) -> dict[str, Any]:
    try:
        return await alerts.webhook_delivery(delivery_id)
    except AlertNotFound as err:
        raise _not_found(err) from err


@webhooks_router.post("/deliveries/{delivery_id}/replay", status_code=202, summary="Send a delivery again (same id)")
async def replay(delivery_id: DeliveryId, alerts: Alerts, _: AlertsAdmin) -> dict[str, Any]:
    try:
        return await alerts.replay(delivery_id, webhook_only=True)
    except AlertNotFound as err:
        raise _not_found(err) from err


@webhooks_router.get("/endpoints", summary="Webhook endpoints (URLs redacted) and whether a 410 disabled them")
async def endpoints(alerts: Alerts, _: AlertsAdmin) -> list[dict[str, Any]]:
    return await alerts.webhook_endpoints()


@webhooks_router.post("/endpoints/{name}/enable", summary="Deliver to an endpoint again after a 410")
async def enable(name: TargetName, alerts: Alerts, _: AlertsAdmin) -> dict[str, Any]:
    try:
        return await alerts.enable_endpoint(name)
    except AlertNotFound as err:
        raise _not_found(err) from err
