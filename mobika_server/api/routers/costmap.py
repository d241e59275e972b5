"""The costmaps as the planner and controller see them: metadata and transparent PNG overlays."""

from typing import Annotated, Any, Literal

from fastapi import APIRouter, Query, Response

from ...auth import Role
from ...mapping.png import render_costmap_png
from ...scopes import Scope
from ..deps import RobotDep, allow
from ..v1 import V1

router = APIRouter(prefix=V1 + "/costmap", tags=["map"])
MapRead = Annotated[Role, allow(Scope.MAP_READ)]

Layer = Literal["global", "local"]


@router.get("", summary="Costmap metadata (global: the whole map; local: the rolling window around the robot)")
async def get_costmap(robot: RobotDep, _: MapRead, layer: Layer = Query("global")) -> dict[str, Any]:
    cm = robot.costmap.global_costmap() if layer == "global" else robot.costmap.local_costmap(robot.pose())
    return {
        "layer": layer,
        "width": cm.width,
        "height": cm.height,
        "resolution": cm.resolution,
        "origin": {"x": cm.origin[0], "y": cm.origin[1]},
        "depth_layer": robot.costmap.costmap.depth_enabled,
        "png": f"/api/v1/costmap.png?layer={layer}",
    }


@router.get(".png", summary="The costmap as a transparent overlay, north up", response_class=Response)
async def get_costmap_png(robot: RobotDep, _: MapRead, layer: Layer = Query("global")) -> Response:
    cm = robot.costmap.global_costmap() if layer == "global" else robot.costmap.local_costmap(robot.pose())
    origin = f"{cm.origin[0]:.4f},{cm.origin[1]:.4f}"
    return Response(
        render_costmap_png(cm), media_type="image/png", headers={"Cache-Control": "no-store", "X-Costmap-Origin": origin}
    )
