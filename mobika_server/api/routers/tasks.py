"""Motion tasks: create (201), list, read, cancel."""

from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Request, Response
from pydantic import Field

from ...auth import Role
from ...care.services.model import DrinksRoundRequest, GuideRequest, TransportRequest
from ...errors import InvalidRequest
from ...scopes import Scope
from ..deps import RobotDep, actor, allow
from ..schemas import ApproachRequest, NavigateRequest
from ..v1 import V1

AnyTask = Annotated[
    NavigateRequest | ApproachRequest | GuideRequest | TransportRequest | DrinksRoundRequest,
    Field(discriminator="type"),
]

router = APIRouter(prefix=V1 + "/tasks", tags=["tasks"])
RobotRead = Annotated[Role, allow(Scope.ROBOT_READ)]
TasksWrite = Annotated[Role, allow(Scope.TASKS_WRITE)]


@router.post("", status_code=201, summary="Start a task: navigate, approach a person, guide, transport, drinks round")
async def create_task(
    request: Request, body: AnyTask, robot: RobotDep, role: TasksWrite, response: Response
) -> dict[str, Any]:
    needed = robot.task_scopes.get(body.type, Scope.TASKS_WRITE)
    if needed not in request.state.principal.scopes:
        raise HTTPException(403, f"{request.state.principal.who()} may not start {body.type!r} tasks (needs scope: "
                                 f"{needed})")
    by = actor(request, role)  # the staff member's name for a staff login, else the role
    if isinstance(body, ApproachRequest):
        task = robot.submit_approach(body.person_id, body.mode, body.preferred_distance, body.priority, by)
    elif isinstance(body, NavigateRequest):
        task = robot.submit_navigate(body.goal, body.location, body.priority, by)
    elif "services" not in robot.components:
        raise InvalidRequest("type", f"{body.type!r} needs the services component ([services] enabled = false)")
    else:
        task = robot.components["services"].submit(body, by)
    accepted = task.as_dict()
    await robot.task_journal.flush()  # answered once a crash can no longer lose it
    response.headers["Location"] = f"/api/v1/tasks/{task.id}"
    return accepted


@router.get("", summary="Tasks, newest first")
async def list_tasks(robot: RobotDep, _: RobotRead) -> dict[str, Any]:
    return {"tasks": [t.as_dict() for t in robot.tasks.list()]}


@router.get("/{task_id}", summary="One task")
async def get_task(task_id: str, robot: RobotDep, _: RobotRead) -> dict[str, Any]:
    task = robot.tasks.get(task_id)
    if task is None:
        raise HTTPException(404, f"no task {task_id!r}")
    return task.as_dict()


@router.delete("/{task_id}", summary="Cancel a queued or running task")
async def cancel_task(task_id: str, robot: RobotDep, _: TasksWrite) -> dict[str, Any]:
    task = robot.tasks.get(task_id)
    if task is None:
        raise HTTPException(404, f"no task {task_id!r}")
    if task.state.final:
        raise HTTPException(409, f"task {task_id} is already {task.state.value}")
    robot.tasks.cancel(task_id)
    return task.as_dict()
