"""Mapping a new home: record a drive, watch the live map, build it, make it active, edit keep-out zones."""

from __future__ import annotations

import asyncio
import math
from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Response
from pydantic import Field

from ...auth import Role
from ...errors import InvalidRequest, MapError
from ...mapping.keepout import KeepOut, load_keepout, save_keepout
from ...mapping.png import render_map_png
from ...messages import Pose2D
from ...scopes import Scope
from ...slam.recording_check import RecordingError
from ...slam.service import NAME_RE, MappingBusy, MappingComponent
from ..deps import RobotDep, allow, component
from ..schemas import PoseBody, Strict
from ..v1 import V1

router = APIRouter(prefix=V1, tags=["mapping"])
MapRead = Annotated[Role, allow(Scope.MAP_READ)]
MapWrite = Annotated[Role, allow(Scope.MAP_WRITE)]
Mapping = Annotated[MappingComponent, component("mapping")]
XY = Annotated[list[float], Field(min_length=2, max_length=2)]


class StartBody(Strict):
    name: str | None = Field(None, pattern=NAME_RE.pattern, description="recording and map name")
    overwrite: bool = Field(False, description="replace a recording of that name (else 409)")


class StopBody(Strict):
    build: bool = Field(True, description="build the map from the recording afterwards")


class ActivateBody(Strict):
    map: str = Field(..., pattern=NAME_RE.pattern, description="a built map's name")
    pose: PoseBody | None = Field(None, description="the robot's pose in that map (default: where mapping left it)")


class KeepOutBody(Strict):
    zones: list[Annotated[list[XY], Field(min_length=3, max_length=200)]] = Field(default_factory=list, max_length=100)
    walls: list[Annotated[list[XY], Field(min_length=2, max_length=200)]] = Field(default_factory=list, max_length=100)
    wall_width: float = Field(0.1, gt=0.0, le=1.0, description="[m] thickness of a virtual wall")


def _conflict(err: Exception) -> HTTPException:
    return HTTPException(409, str(err))


@router.get("/mapping", summary="Mapping state: recording counts, live map progress, build progress, built maps, "
            "recordings interrupted by a crash (what is usable in them)")
async def status(mapping: Mapping, _: MapRead) -> dict[str, Any]:
    return mapping.status()


@router.post("/mapping/start", summary="Start recording scans, odometry and virtual scans to MCAP; map live")
async def start(mapping: Mapping, _: MapWrite, body: StartBody | None = None) -> dict[str, Any]:
    try:
        return await mapping.start_recording(body.name if body else None, overwrite=bool(body and body.overwrite))
    except (MappingBusy, RecordingError) as err:
        raise _conflict(err) from err


@router.post("/mapping/stop", summary="Stop recording; build the map from the recording (default)")
async def stop(mapping: Mapping, _: MapWrite, body: StopBody | None = None) -> dict[str, Any]:
    try:
        return await mapping.stop_recording(body.build if body else True)
    except MappingBusy as err:
        raise _conflict(err) from err


@router.get("/mapping/live", summary="The live map's geometry and the robot's pose in it")
async def live(mapping: Mapping, _: MapRead) -> dict[str, Any]:
    got = mapping.live_grid()
    if got is None:
        raise HTTPException(404, "no live map: start mapping and drive")
    version, g = got
    st = mapping.status()["online"]
    return {"version": version, "width": g.width, "height": g.height, "resolution": g.resolution,
            "origin": {"x": g.origin[0], "y": g.origin[1]}, "pose": st["pose"], "png": "/api/v1/mapping/live.png"}


@router.get("/mapping/live.png", summary="The live map as a PNG, north up", response_class=Response)
async def live_png(mapping: Mapping, _: MapRead) -> Response:
    got = mapping.live_grid()
    if got is None:
        raise HTTPException(404, "no live map: start mapping and drive")
    png = await asyncio.to_thread(render_map_png, got[1])
    return Response(png, media_type="image/png", headers={"Cache-Control": "no-store"})


@router.get("/mapping/maps/{name}.png", summary="A built map as a PNG", response_class=Response)
async def map_png(name: str, mapping: Mapping, _: MapRead) -> Response:
    from ...mapping.map_io import load_map

    try:
        grid = await asyncio.to_thread(load_map, mapping.map_path(name))
    except KeyError as err:
        raise HTTPException(404, f"no built map {name!r}") from err
    return Response(await asyncio.to_thread(render_map_png, grid), media_type="image/png")


@router.post("/mapping/activate", summary="Make a built map the active one (localization restarts on it)")
async def activate(body: ActivateBody, robot: RobotDep, mapping: Mapping, _: MapWrite) -> dict[str, Any]:
    try:
        path = mapping.map_path(body.map)
    except KeyError as err:
        raise InvalidRequest("map", f"no built map {body.map!r} (built: {', '.join(mapping.maps()) or 'none'})") from err
    pose = Pose2D(body.pose.x, body.pose.y, body.pose.theta) if body.pose else mapping.pose_in(body.map)
    if pose is None:
        raise InvalidRequest("pose", f"the robot's pose in {body.map!r} is unknown: give it")
    try:
        await robot.activate_map(path, pose)
    except MapError as err:
        raise InvalidRequest("map", str(err)) from err
    return {"map": body.map, "pose": {"x": pose.x, "y": pose.y, "theta": pose.theta}}


@router.get("/mapping/keepout", summary="Keep-out zones and virtual walls of the active map")
async def get_keepout(robot: RobotDep, _: MapRead) -> dict[str, Any]:
    try:
        zones, _mask = await asyncio.to_thread(load_keepout, robot.map_path, robot.grid, robot.cfg.data_dir())
    except MapError as err:
        raise HTTPException(409, str(err)) from err
    return zones.as_dict()


@router.put("/mapping/keepout", summary="Replace the keep-out zones (lethal in the costmap), saved as a Nav2 keepout mask")
async def put_keepout(body: KeepOutBody, robot: RobotDep, _: MapWrite) -> dict[str, Any]:
    for kind, shapes in (("zones", body.zones), ("walls", body.walls)):
        for i, shape in enumerate(shapes):
            for k, (x, y) in enumerate(shape):
                if not (math.isfinite(x) and math.isfinite(y)) or not robot.grid.contains(x, y):
                    raise InvalidRequest(f"{kind}.{i}.{k}", f"({x}, {y}) m is not on the map")
    keepout = KeepOut([[(p[0], p[1]) for p in z] for z in body.zones], [[(p[0], p[1]) for p in w] for w in body.walls],
                      body.wall_width)
    grid, costmap = robot.grid, robot.costmap
    try:
        mask = await asyncio.to_thread(save_keepout, keepout, grid, robot.map_path, robot.cfg.data_dir())
    except MapError as err:
        raise HTTPException(409, f"cannot save the keep-out mask: {err}") from err
    await asyncio.to_thread(costmap.costmap.set_keepout, mask)
    return {**keepout.as_dict(), "cells": int(mask.sum())}
