"""/api/v1/pairing (codes: operator; redeem: no token, rate-limited) and /api/v1/tablet (home, activation log)."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Query, Request
from fastapi.responses import JSONResponse

from ...api.deps import RobotDep, allow, bearer_token, component
from ...api.hosts import kiosk_base, this_lan_address
from ...api.v1 import V1
from ...auth import Role
from ...errors import InvalidRequest
from ...scopes import Scope
from ..reminders.model import NotFound
from .model import ActivityBody, CodeRequest, RedeemBody, SeenBody
from .pairing import BadCode, RateLimited

router = APIRouter(prefix=V1, tags=["tablet"])
TabletDisplay = Annotated[Role, allow(Scope.TABLET_DISPLAY)]
TabletHome = Annotated[Role, allow(Scope.TABLET_HOME)]
TabletKiosk = Annotated[Role, allow(Scope.TABLET_KIOSK)]
TabletsAdmin = Annotated[Role, allow(Scope.TABLETS_ADMIN)]
TabletDep = Annotated[Any, component("tablet")]


@router.post("/pairing/codes", status_code=201, summary="A six-digit pairing code and its QR code (operator)")
async def create_code(
    request: Request, tablet: TabletDep, _: TabletsAdmin, body: CodeRequest | None = None
) -> dict[str, Any]:
    label = "tablet" if body is None else body.label
    base = kiosk_base(request.scope.get("server"), request.app.state.listen_host, this_lan_address())
    return tablet.create_code(label, base)


LIMITED = {
    429: {
        "description": "too many pairing attempts from this address or from all (sliding window)",
        "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}},
        "headers": {"Retry-After": {"description": "[s] until an attempt is allowed", "schema": {"type": "integer"}}},
    }
}


@router.post(
    "/pairing/redeem", status_code=201, responses=LIMITED, summary="Trade a pairing code for a tablet token (no token needed)"
)
async def redeem(request: Request, body: RedeemBody, tablet: TabletDep) -> Any:
    client = request.client.host if request.client else "unknown"
    try:
        return tablet.redeem(body.code, client)
    except RateLimited as err:
        headers = {"Retry-After": str(max(1, round(err.retry_after)))}
        body = {"error": {"code": "rate_limited", "message": str(err)}}
        return JSONResponse(status_code=429, content=body, headers=headers)
    except BadCode as err:
        raise HTTPException(403, str(err)) from err


@router.get("/pairing/tablets", summary="Paired tablets (operator)")
async def list_tablets(tablet: TabletDep, _: TabletsAdmin) -> list[dict[str, Any]]:
    return tablet.tablets()


@router.delete("/pairing/tablets/{device_id}", status_code=204, summary="Revoke a paired tablet's token (operator)")
async def revoke_tablet(device_id: str, tablet: TabletDep, _: TabletsAdmin) -> None:
    if tablet.revoke(device_id) is None:
        raise HTTPException(404, f"no paired tablet {device_id!r}")


@router.get("/tablet/home", summary="What the kiosk's home screen shows: resident, next appointment, battery, buttons")
async def home(tablet: TabletDep, _: TabletHome) -> dict[str, Any]:
    return await tablet.home()


@router.post("/tablet/seen", summary="The kiosk shows a reminder: only now does it count as shown (tablet)")
async def seen(
    request: Request, body: SeenBody, tablet: TabletDep, robot: RobotDep, _: TabletKiosk
) -> dict[str, Any]:
    if "reminders" not in robot.components:
        raise HTTPException(503, "the reminders service is not running")
    try:
        return await tablet.seen(body.occurrence_id, body.ask, robot.tokens.device_of(bearer_token(request)))
    except NotFound as err:
        raise HTTPException(404, str(err)) from err


@router.post("/tablet/activities", status_code=201, summary="Store a game's result in the activation log")
async def post_activity(body: ActivityBody, tablet: TabletDep, role: TabletDisplay) -> dict[str, Any]:
    return await tablet.record_activity(body, role.value)


@router.get("/tablet/activities", summary="The activation log, newest first (operator)")
async def get_activities(
    tablet: TabletDep,
    _: TabletsAdmin,
    resident: Annotated[str | None, Query(max_length=64, description="one resident; '' for games with nobody known")] = None,
    since: Annotated[str | None, Query(max_length=40, description="ISO 8601 with offset: played at or after")] = None,
) -> list[dict[str, Any]]:
    t0 = None
    if since is not None:
        try:
            dt = datetime.fromisoformat(since)
        except ValueError as err:
            raise InvalidRequest("since", f"not an ISO 8601 date-time: {since!r}") from err
        if dt.tzinfo is None:
            raise InvalidRequest("since", f"give an offset or Z: {since!r}")
        t0 = dt.timestamp()
    return await tablet.activities(resident, t0)
