"""Persons: the external detector posts batches; everyone else reads the tracks."""

from typing import Annotated, Any

from fastapi import APIRouter

from ...auth import Role
from ...scopes import Scope
from ..deps import RobotDep, allow
from ..schemas import PersonsBatch
from ..v1 import V1

router = APIRouter(prefix=V1 + "/persons", tags=["persons"])
PersonsRead = Annotated[Role, allow(Scope.PERSONS_READ)]
PersonsReport = allow(Scope.PERSONS_REPORT)


@router.post("", summary="A batch of detected persons (map or base_link frame, UNIX-time stamp)",
             dependencies=[PersonsReport])
async def post_persons(body: PersonsBatch, robot: RobotDep) -> dict[str, Any]:
    accepted = robot.persons.ingest(body)
    return {"accepted": accepted, "tracks": len(robot.persons.tracks())}


@router.get("", summary="Tracked persons (id, pose, posture, confidence, first/last seen)")
async def get_persons(robot: RobotDep, _: PersonsRead) -> dict[str, Any]:
    return {"persons": robot.persons.tracks(), "timeout_s": robot.cfg.persons.timeout}
