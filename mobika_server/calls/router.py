"""/api/v1/calls and /api/v1/guests: place, answer and end calls; staff's guest links; a guest's own routes."""

from __future__ import annotations

from collections.abc import Awaitable
from typing import Annotated, Any, TypeVar

from fastapi import APIRouter, HTTPException, Request, Response

from ..api.deps import RobotDep, allow, bearer_token, component
from ..api.v1 import V1
from ..auth import Role
from ..scopes import Scope
from .guests import GuestConflict, GuestDenied
from .model import CallBody, EndBody, GuestAxisBody, GuestGoBody, GuestLinkBody

router = APIRouter(prefix=V1, tags=["calls"])
CallsAnswer = Annotated[Role, allow(Scope.CALLS_ANSWER)]
CallsCreate = Annotated[Role, allow(Scope.CALLS_CREATE)]
CallsGuest = Annotated[Role, allow(Scope.CALLS_GUEST)]
CallsRead = Annotated[Role, allow(Scope.CALLS_READ)]
GuestsAdmin = Annotated[Role, allow(Scope.GUESTS_ADMIN)]
CallsDep = Annotated[Any, component("calls")]
T = TypeVar("T")


def _device(request: Request) -> str | None:
    return request.app.state.robot.tokens.device_of(bearer_token(request))


class ReasonedHTTPException(HTTPException):
    """An HTTP error with the stable reason a guest's page words in its language: ``{"code", "params"}``, sent as
    the error's ``reason`` beside the engineers' ``message``."""

    def __init__(self, status: int, message: str, reason: dict[str, Any]) -> None:
        super().__init__(status, message)
        self.reason = reason


async def _denied(coro: Awaitable[T]) -> T:
    try:
        return await coro
    except (GuestDenied, GuestConflict) as err:
        raise ReasonedHTTPException(err.status, str(err), err.reason) from err


def _now(fn: Any, *args: Any) -> Any:
    try:
        return fn(*args)
    except (GuestDenied, GuestConflict) as err:
        raise ReasonedHTTPException(err.status, str(err), err.reason) from err


@router.post("/calls", status_code=201, summary="Place a call: staff to the robot, the resident to staff or a "
             "guest, a guest to the robot")
async def place(body: CallBody, request: Request, calls: CallsDep, role: CallsCreate) -> dict[str, Any]:
    return await _denied(calls.place(body, role, _device(request)))


@router.get("/calls", summary="The call log, newest first, each with its transitions (who, when, why)")
async def list_calls(calls: CallsDep, _: CallsRead) -> list[dict[str, Any]]:
    return await calls.list()


@router.get("/calls/contacts", summary="Whom the tablet can call: the nurse, the resident's guests online now")
async def contacts(calls: CallsDep, _: CallsRead, resident_id: str | None = None) -> list[dict[str, Any]]:
    return calls.guests.contacts(resident_id)


@router.get("/calls/{call_id}")
async def get_call(call_id: str, calls: CallsDep, _: CallsRead) -> dict[str, Any]:
    return await calls.get(call_id)


@router.post("/calls/{call_id}/accept", summary="Accept a ringing call (its callee's side)")
async def accept(call_id: str, request: Request, calls: CallsDep, role: CallsAnswer) -> dict[str, Any]:
    return await _denied(calls.answer(call_id, True, role, _device(request)))


@router.post("/calls/{call_id}/decline", summary="Decline a ringing call (its callee's side)")
async def decline(call_id: str, request: Request, calls: CallsDep, role: CallsAnswer) -> dict[str, Any]:
    return await _denied(calls.answer(call_id, False, role, _device(request)))


@router.post("/calls/{call_id}/hangup", summary="End a call (either party; staff may end any)")
async def hang_up(
    call_id: str, request: Request, calls: CallsDep, role: CallsAnswer, body: EndBody | None = None
) -> dict[str, Any]:
    return await _denied(calls.hang_up(call_id, role, _device(request), body.reason if body else ""))


@router.post("/guests", status_code=201, summary="Make a guest link for a resident; the token is shown once")
async def create_link(body: GuestLinkBody, request: Request, calls: CallsDep, _: GuestsAdmin) -> dict[str, Any]:
    return await calls.guests.create(body, str(request.base_url))


@router.get("/guests", summary="Guest links (without PINs and tokens)")
async def list_links(calls: CallsDep, _: GuestsAdmin, resident_id: str | None = None) -> list[dict[str, Any]]:
    return calls.guests.all(resident_id)


@router.delete("/guests/{link_id}", summary="Revoke a guest link: its token gets 401, its call ends")
async def revoke(link_id: str, calls: CallsDep, _: GuestsAdmin) -> dict[str, Any]:
    return await calls.revoke(link_id)


@router.get("/guests/{link_id}/uses", summary="Every use of a guest link")
async def uses(link_id: str, calls: CallsDep, _: GuestsAdmin) -> list[dict[str, Any]]:
    return await calls.guests.uses(link_id)


@router.get("/guest", summary="A guest's own link: name, window, permissions (401 revoked, 403 expired)")
async def own_link(request: Request, calls: CallsDep, _: CallsGuest) -> dict[str, Any]:
    return calls.guests.guest_view(_now(calls.guests.of_device, _device(request)))


@router.post("/guest/go", summary="During a connected call: send the robot to one of the link's locations")
async def go(body: GuestGoBody, request: Request, calls: CallsDep, _: CallsGuest) -> dict[str, Any]:
    link = _now(calls.guests.of_device, _device(request))
    return await _denied(calls.go(link, body.location))


@router.put("/guest/axis", summary="During a connected call: move the tablet to a preset, if the link allows it")
async def axis(body: GuestAxisBody, request: Request, calls: CallsDep, _: CallsGuest) -> dict[str, Any]:
    link = _now(calls.guests.of_device, _device(request))
    return await _denied(calls.axis(link, body.preset))


@router.get("/guest/map", summary="The map for the guest's page: size [cells], resolution [m], origin")
async def guest_map(request: Request, robot: RobotDep, calls: CallsDep, _: CallsGuest) -> dict[str, Any]:
    _now(calls.guests.of_device, _device(request))
    g = robot.grid
    return {"width": g.width, "height": g.height, "resolution": g.resolution,
            "origin": {"x": g.origin[0], "y": g.origin[1], "theta": g.origin[2]}, "png": "/api/v1/guest/map.png"}


@router.get("/guest/map.png", summary="The map as a PNG, north (+y) up", response_class=Response)
async def guest_map_png(request: Request, robot: RobotDep, calls: CallsDep, _: CallsGuest) -> Response:
    _now(calls.guests.of_device, _device(request))
    return Response(robot.map_png(), media_type="image/png", headers={"Cache-Control": "private, max-age=60"})


@router.get("/guest/where", summary="During a connected call: the robot's pose [m, rad] and its task, for the map")
async def where(request: Request, calls: CallsDep, _: CallsGuest) -> dict[str, Any]:
    return await _denied(calls.where(_now(calls.guests.of_device, _device(request))))
