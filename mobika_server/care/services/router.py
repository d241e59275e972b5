"""/api/v1/services: the kiosk's "Take me to…", answers to a service task's question, the service history."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query, Request

from ...api.deps import actor, allow, component
from ...api.v1 import V1
from ...auth import Role
from ...scopes import Scope
from .model import AnswerBody, TakeMeBody

router = APIRouter(prefix=V1 + "/services", tags=["services"])
ServicesRead = Annotated[Role, allow(Scope.SERVICES_READ)]
ServicesRequest = Annotated[Role, allow(Scope.SERVICES_REQUEST)]
ServicesDep = Annotated[Any, component("services")]


@router.post("/take-me", status_code=201, summary="Guide the person at the robot to a destination (the kiosk)")
async def take_me(body: TakeMeBody, services: ServicesDep, _: ServicesRequest) -> dict[str, Any]:
    return (await services.take_me(body.to)).as_dict()


@router.post("/tasks/{task_id}/answer", summary="Answer a transport's or drinks round's question")
async def answer(
    task_id: str, body: AnswerBody, services: ServicesDep, role: ServicesRequest, request: Request
) -> dict[str, Any]:
    return await services.answer(task_id, body.answer, actor(request, role))


@router.get("/history", summary="Guides, transports and drinks offered, newest first")
async def history(
    services: ServicesDep, _: ServicesRead, resident: Annotated[str | None, Query(max_length=64)] = None,
    limit: Annotated[int, Query(ge=1, le=2000)] = 200,
) -> list[dict[str, Any]]:
    return await services.history(resident, limit)

