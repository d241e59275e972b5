"""Simulation only: ground truth of the simulated world."""

from typing import Annotated, Any

from fastapi import APIRouter, HTTPException

from ...auth import Role
from ...scopes import Scope
from ..deps import RobotDep, allow
from ..v1 import V1

router = APIRouter(prefix=V1 + "/sim", tags=["simulation"])
SimTruth = Annotated[Role, allow(Scope.SIM_TRUTH)]


@router.get("/truth", summary="True robot pose, persons and objects of the simulated world")
async def truth(robot: RobotDep, _: SimTruth) -> dict[str, Any]:
    if not robot.simulated:
        raise HTTPException(404, "not running in simulation")
    return robot.sim_truth()
