"""Set the robot's pose in the map (initial pose, or after it was carried elsewhere)."""

from typing import Annotated, Any

from fastapi import APIRouter

from ...auth import Role
from ...messages import Pose2D
from ...scopes import Scope
from ..deps import RobotDep, allow
from ..schemas import PoseBody
from ..v1 import V1

router = APIRouter(prefix=V1 + "/localization", tags=["localization"])
LocalizationWrite = Annotated[Role, allow(Scope.LOCALIZATION_WRITE)]
RobotRead = Annotated[Role, allow(Scope.ROBOT_READ)]


@router.post("/pose", summary="Declare the robot's pose {x, y [m], theta [rad]} in the map frame")
async def set_pose(body: PoseBody, robot: RobotDep, _: LocalizationWrite) -> dict[str, Any]:
    robot.check_on_map(body.x, body.y, "body")
    robot.set_pose(Pose2D(body.x, body.y, body.theta))
    return {"pose": {"x": body.x, "y": body.y, "theta": robot.pose().theta}, "localization": robot.status()["localization"]}


@router.get("", summary="Localization quality and its signals")
async def get_localization(robot: RobotDep, _: RobotRead) -> dict[str, Any]:
    return {"pose": robot.status()["pose"], **robot.localization.diagnostics()}
