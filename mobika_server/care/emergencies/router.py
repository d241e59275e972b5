"""/api/v1/emergencies: reports (sensor, detector, tablet, operator), reads, the dialogue's answers, staff actions."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from fastapi import APIRouter, HTTPException, Request, Response

from ...api.deps import actor, allow, component
from ...api.v1 import V1
from ...auth import Role
from ...scopes import Scope
from .model import AnswerBody, EmergencyBody

router = APIRouter(prefix=V1 + "/emergencies", tags=["emergencies"])
EmergenciesAnswer = Annotated[Role, allow(Scope.EMERGENCIES_ANSWER)]
EmergenciesManage = Annotated[Role, allow(Scope.EMERGENCIES_MANAGE)]
EmergenciesRead = Annotated[Role, allow(Scope.EMERGENCIES_READ)]
EmergenciesReport = Annotated[Role, allow(Scope.EMERGENCIES_REPORT)]
EmergenciesDep = Annotated[Any, component("emergencies")]


async def _call(coro: Any) -> Any:
    from .component import EmergencyNotFound

    try:
        return await coro
    except EmergencyNotFound as err:
        raise HTTPException(404, str(err)) from err


@router.post(
    "", status_code=201, summary="Report an emergency (201 new; 200 when merged into an open one)",
    responses={200: {"description": "a report of an open emergency's event: merged into it, which is returned"}},
)
async def report(
    body: EmergencyBody, emergencies: EmergenciesDep, role: EmergenciesReport, response: Response
) -> dict[str, Any]:
    emergency, created = await emergencies.report(body, role)
    if not created:
        response.status_code = 200
    return emergency


@router.get("")
async def list_emergencies(
    emergencies: EmergenciesDep, _: EmergenciesRead, state: Literal["open", "closed"] | None = None
) -> list[dict[str, Any]]:
    return await emergencies.list(state)


@router.get("/{eid}")
async def get_emergency(eid: str, emergencies: EmergenciesDep, _: EmergenciesRead) -> dict[str, Any]:
    return await _call(emergencies.get(eid))


@router.post("/{eid}/answer", summary="The resident's answer on the tablet (409 when no question is open)")
async def answer(eid: str, body: AnswerBody, emergencies: EmergenciesDep, role: EmergenciesAnswer) -> dict[str, Any]:
    return await _call(emergencies.answer(eid, body.answer, role.value))


@router.post("/{eid}/on_site", summary="Staff are with the person: the robot returns")
async def on_site(request: Request, eid: str, emergencies: EmergenciesDep, role: EmergenciesManage) -> dict[str, Any]:
    return await _call(emergencies.on_site(eid, actor(request, role)))


@router.post("/{eid}/resolve")
async def resolve(request: Request, eid: str, emergencies: EmergenciesDep, role: EmergenciesManage) -> dict[str, Any]:
    return await _call(emergencies.resolve(eid, actor(request, role)))
