"""Named locations (e.g. "dining room", "charger"), persisted in the store."""

from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Path

from ...auth import Role
from ...scopes import Scope
from ..deps import RobotDep, allow
from ..schemas import LOCATION_NAME, LocationBody
from ..v1 import V1

router = APIRouter(prefix=V1 + "/locations", tags=["locations"])
MapRead = Annotated[Role, allow(Scope.MAP_READ)]
MapWrite = Annotated[Role, allow(Scope.MAP_WRITE)]

Name = Annotated[str, Path(pattern=LOCATION_NAME, description="letters, digits, space, _ . - (≤ 64)")]


@router.get("", summary="All named locations")
async def list_locations(robot: RobotDep, _: MapRead) -> dict[str, Any]:
    return {"locations": robot.locations_view()}


@router.get("/{name}", summary="One named location")
async def get_location(name: Name, robot: RobotDep, _: MapRead) -> dict[str, Any]:
    loc = robot.locations_view().get(name)
    if loc is None:
        raise HTTPException(404, f"no location named {name!r}")
    return {"name": name, **loc}


@router.put("/{name}", summary="Create or replace a named location (map frame)")
async def put_location(name: Name, body: LocationBody, robot: RobotDep, _: MapWrite) -> dict[str, Any]:
    robot.check_on_map(body.x, body.y, "body")
    labels = None if body.labels is None else {k: v.strip() for k, v in body.labels.items() if v.strip()}
    await robot.put_location(name, body.x, body.y, body.theta, labels)
    return {"name": name, **robot.locations_view()[name]}


@router.delete("/{name}", summary="Delete a named location")
async def delete_location(name: Name, robot: RobotDep, _: MapWrite) -> dict[str, Any]:
    if not await robot.delete_location(name):
        raise HTTPException(404, f"no location named {name!r}")
    return {"deleted": name}
