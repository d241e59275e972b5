"""Teleop, the latched e-stop and the tablet axis."""

from typing import Annotated, Any

from fastapi import APIRouter, Request
from fastapi.exceptions import RequestValidationError

from ...auth import Role
from ...scopes import Scope
from ..deps import RobotDep, allow, staff_name
from ..schemas import AxisRequest, ReleaseRequest, StopRequest, TeleopRequest
from ..v1 import V1

router = APIRouter(prefix=V1, tags=["motion"])
AxisMove = Annotated[Role, allow(Scope.AXIS_MOVE)]
DriveTeleop = Annotated[Role, allow(Scope.DRIVE_TELEOP)]
EstopRelease = Annotated[Role, allow(Scope.ESTOP_RELEASE)]
EstopTrigger = Annotated[Role, allow(Scope.ESTOP_TRIGGER)]


def _out_of_range(field: str, value: float, lo: float, hi: float, unit: str) -> RequestValidationError:
    return RequestValidationError(
        [{"loc": ("body", field), "type": "out_of_range", "msg": f"{value} {unit} is outside [{lo}, {hi}] {unit}"}]
    )


@router.post("/teleop", summary="Drive for the next 0.5 s (deadman); repeat to keep moving")
async def teleop(body: TeleopRequest, robot: RobotDep, _: DriveTeleop) -> dict[str, Any]:
    r = robot.cfg.robot
    if abs(body.linear) > r.max_linear:
        raise _out_of_range("linear", body.linear, -r.max_linear, r.max_linear, "m/s")
    if abs(body.angular) > r.max_angular:
        raise _out_of_range("angular", body.angular, -r.max_angular, r.max_angular, "rad/s")
    cmd = robot.teleop(body.linear, body.angular)
    accepted, reason = robot.gate.teleop_verdict(cmd)
    return {
        "accepted": accepted,
        "linear": cmd.linear,
        "angular": 0.0 if reason is not None and accepted else cmd.angular,
        "deadman_s": r.teleop_deadman,
        "estop": robot.gate.estop_latched,
        "reason": reason,
    }


def _who(request: Request, role: Role, name: str | None) -> str:
    """"Schwester Maria (operator)": the staff login's name, else the body's ``by``, with the role."""
    name = staff_name(request) or name
    return role.value if name is None else f"{name} ({role.value})"


@router.post(
    "/stop", summary="Latch the emergency stop (motors to zero at once); it is stored and survives restarts",
)
async def stop(
    request: Request, robot: RobotDep, role: EstopTrigger, body: StopRequest | None = None
) -> dict[str, Any]:
    who = _who(request, role, body.by if body else None)
    stored = await robot.estop((body.reason if body else "api") or "api", who)
    latch = robot.latch.last
    return {"estop": True, "reason": latch.reason, "by": latch.by, "since": latch.at, "stored": stored}


@router.post("/stop/release", summary="Release the latched emergency stop")
async def release(
    request: Request, robot: RobotDep, role: EstopRelease, body: ReleaseRequest | None = None
) -> dict[str, Any]:
    stored = await robot.release_estop(_who(request, role, body.by if body else None))
    return {"estop": False, "by": robot.latch.last.by, "stored": stored}


@router.put("/axis", summary="Move the tablet to a height [m] or a posture preset")
async def put_axis(body: AxisRequest, robot: RobotDep, _: AxisMove) -> dict[str, Any]:
    ax = robot.cfg.axis
    if body.preset is not None:
        height = getattr(ax.presets, body.preset)
    else:
        height = float(body.height)
        if not ax.min_height <= height <= ax.max_height:
            raise _out_of_range("height", height, ax.min_height, ax.max_height, "m")
    target = await robot.set_axis_height(height)
    return {"target": target, "preset": body.preset}


@router.post("/axis/home", summary="Home the tablet axis against its lower limit switch")
async def home_axis(robot: RobotDep, _: AxisMove) -> dict[str, Any]:
    await robot.home_axis()
    return {"homing": True}
