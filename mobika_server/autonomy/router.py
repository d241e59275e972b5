"""/api/v1/autonomy (docking, rounds, the battery plan) and /api/v1/plan (the staff's day plan)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from fastapi import APIRouter, HTTPException, Query
from pydantic import Field

from ..api.deps import allow, component
from ..api.schemas import Strict
from ..api.v1 import V1
from ..auth import Role
from ..errors import MobikaError
from ..scopes import Scope
from .model import JobBody

router = APIRouter(prefix=V1, tags=["autonomy"])
PlanRead = Annotated[Role, allow(Scope.PLAN_READ)]
PlanWrite = Annotated[Role, allow(Scope.PLAN_WRITE)]
RobotRead = Annotated[Role, allow(Scope.ROBOT_READ)]
TasksWrite = Annotated[Role, allow(Scope.TASKS_WRITE)]
AutonomyDep = Annotated[Any, component("autonomy")]


class AutonomyTask(Strict):
    type: Literal["dock", "undock", "patrol"]
    locations: list[Annotated[str, Field(min_length=1, max_length=64)]] | None = Field(
        None, max_length=50, description="patrol: named locations, visited in this order")
    look_around: bool = Field(True, description="patrol: turn once on the spot at each location")
    priority: int | None = Field(None, ge=0, le=100, description="default by type (the priority table)")


@router.get("/autonomy")
async def status(autonomy: AutonomyDep, _: RobotRead) -> dict[str, Any]:
    return autonomy.status()


@router.post("/autonomy/tasks", status_code=201)
async def submit(body: AutonomyTask, autonomy: AutonomyDep, _: TasksWrite) -> dict[str, Any]:
    params: dict[str, Any] = {}
    if body.type == "patrol":
        params = {"locations": body.locations or [], "look_around": body.look_around}
    return autonomy.submit(body.type, params, body.priority).as_dict()


@router.get("/plan/jobs")
async def jobs(autonomy: AutonomyDep, _: PlanRead) -> list[dict[str, Any]]:
    return autonomy.jobs()


@router.post("/plan/jobs", status_code=201)
async def create_job(body: JobBody, autonomy: AutonomyDep, _: PlanWrite) -> dict[str, Any]:
    return await autonomy.create_job(body)


@router.delete("/plan/jobs/{job_id}", status_code=204)
async def delete_job(job_id: str, autonomy: AutonomyDep, _: PlanWrite) -> None:
    try:
        await autonomy.delete_job(job_id)
    except MobikaError as err:
        raise HTTPException(404, str(err)) from err


@router.get("/plan/today")
async def today(
    autonomy: AutonomyDep, _: PlanRead,
    date: Annotated[str | None, Query(description="a local date YYYY-MM-DD; default today")] = None,
) -> dict[str, Any]:
    return autonomy.today(date)
