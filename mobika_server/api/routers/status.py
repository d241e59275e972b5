"""GET status and diagnostics."""

from typing import Annotated, Any

from fastapi import APIRouter, Query, Request

from ...auth import Role
from ...scopes import Scope
from ..deps import RobotDep, allow
from ..v1 import V1

router = APIRouter(prefix=V1, tags=["status"])
DiagnosticsRead = Annotated[Role, allow(Scope.DIAGNOSTICS_READ)]
RobotRead = Annotated[Role, allow(Scope.ROBOT_READ)]


@router.get("/status", summary="Pose, velocity, battery, axis, bumper, e-stop and mode")
async def get_status(robot: RobotDep, _: RobotRead) -> dict[str, Any]:
    return robot.status()


@router.get("/diagnostics", summary="Tasks, devices, loop lag and message counts")
async def get_diagnostics(
    robot: RobotDep,
    _: DiagnosticsRead,
    request: Request,
    lag_window: Annotated[float | None, Query(gt=0, le=60, description="[s] loop lag over the last seconds only")] = None,
) -> dict[str, Any]:
    table = getattr(request.app.state, "connections", None)
    lane = request.app.state.slow_lane
    reads = getattr(request.app.state, "read_lane", None)
    gate = getattr(request.app.state, "accept_gate", None)
    return {
        **robot.diagnostics(lag_window),
        "connections": None if table is None else {**table.stats(), **({} if gate is None else gate.stats())},
        "slow_lane": {"waiting": len(lane), "waited": lane.waited, "per_turn": lane.per_turn},
        "read_lane": None if reads is None else {
            "waiting": len(reads), "deferred": reads.deferred, "most_waiting": reads.most_waiting,
            "per_turn": reads.per_turn,
        },
    }
