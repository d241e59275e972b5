"""The static map: metadata and a PNG for the dashboard."""

from typing import Annotated, Any

from fastapi import APIRouter, Response

from ...auth import Role
from ...scopes import Scope
from ..deps import RobotDep, allow
from ..v1 import V1

router = APIRouter(prefix=V1, tags=["map"])
MapRead = Annotated[Role, allow(Scope.MAP_READ)]


@router.get("/map", summary="Map metadata: size [cells], resolution [m], origin, extent")
async def get_map(robot: RobotDep, _: MapRead) -> dict[str, Any]:
    g = robot.grid
    x0, y0, x1, y1 = g.extent()
    return {
        "width": g.width,
        "height": g.height,
        "resolution": g.resolution,
        "origin": {"x": g.origin[0], "y": g.origin[1], "theta": g.origin[2]},
        "extent": {"x_min": x0, "y_min": y0, "x_max": x1, "y_max": y1},
        "fractions": g.fractions(),
        "png": "/api/v1/map.png",
    }


@router.get("/map.png", summary="The map as a PNG, north (+y) up", response_class=Response)
async def get_map_png(robot: RobotDep, _: MapRead) -> Response:
    return Response(robot.map_png(), media_type="image/png", headers={"Cache-Control": "private, max-age=60"})
