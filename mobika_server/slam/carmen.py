"""CARMEN log reader: FLASER, RLASER, ROBOTLASER1/2 and ODOM lines, read with the log's own PARAM geometry."""

from __future__ import annotations

import gzip
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..messages import LaserScan, MountPose
from .carmen_geometry import LaserParams, LogError, apply_param, beam_geometry, line_geometry
from .se2 import between

__all__ = ["LASERS", "CarmenLog", "LogError", "read_carmen"]

LASERS = {"FLASER": "front", "RLASER": "rear", "ROBOTLASER1": "front", "ROBOTLASER2": "rear"}


@dataclass(frozen=True, slots=True)
class CarmenLog:
    """One laser's scans with, for each, the robot pose the line gives (the log's odometry; in a corrected log the
    corrected pose) and its time; the ODOM lines as (M, 4) t [s], x, y [m], θ [rad]."""

    laser: str
    scans: list[LaserScan]
    poses: np.ndarray  # (N, 3) [m, m, rad] robot pose of each scan in the log's odometry frame
    stamps: np.ndarray  # (N,) [s]
    odom: np.ndarray  # (M, 4)
    geometry: list[str] = field(default_factory=list)  # each distinct beam geometry, described


def read_carmen(path: str | os.PathLike[str], laser: str | None = None) -> CarmenLog:
    """Read a (gzipped) CARMEN log's ``laser`` lines (default: ROBOTLASER1 if the log has any, else FLASER).

    ``FLASER n r1..rn x y θ odom_x odom_y odom_θ t host t_log`` (RLASER alike) takes its beam geometry from the PARAM
    lines before it (``laser_front_laser_fov``/``_resolution``, ``robot_front_laser_max``; ``rear`` for RLASER),
    checked against n; the robot pose is the odometry fields, x y θ is the laser's pose, so the laser's mount is
    where that lies from the robot's (``robot_frontlaser_offset`` only when the line's laser pose is all zero). A
    ROBOTLASER line carries its own start angle, field of view, resolution, max range, laser and robot pose.
    Readings ≥ the max range become +inf (no return)."""
    p = Path(path)
    lines = _lines(p)
    if laser is None:
        laser = "ROBOTLASER1" if any(ln.startswith("ROBOTLASER1 ") for ln in lines) else "FLASER"
    if laser not in LASERS:
        raise LogError(f"unknown laser {laser!r}: one of {', '.join(LASERS)}")
    params = LaserParams()
    scans, poses, stamps, odom, geometry = [], [], [], [], []
    for lineno, line in enumerate(lines, 1):
        f = line.split()
        where = f"{p}:{lineno}"
        if not f:
            continue
        if f[0] == "PARAM" and len(f) >= 3:
            params = apply_param(params, LASERS[laser], f[1], f[2], where)
        elif f[0] == "ODOM":
            odom.append(_odom(f, where))
        elif f[0] == laser:
            read = _robotlaser if laser.startswith("ROBOTLASER") else _flaser
            scan, pose, desc = read(f, params, LASERS[laser], where)
            scans.append(scan)
            poses.append(pose)
            stamps.append(scan.stamp)
            if desc not in geometry:
                geometry.append(desc)
    if not scans:
        raise LogError(f"{p}: no {laser} lines (is it a CARMEN log? --laser picks FLASER, RLASER or ROBOTLASER1/2)")
    return CarmenLog(laser, scans, np.array(poses), np.array(stamps), np.array(odom).reshape(-1, 4), geometry)


def _lines(p: Path) -> list[str]:
    opener = gzip.open if p.suffix == ".gz" else open
    try:
        with opener(p, "rt", encoding="ascii") as fh:
            return fh.readlines()
    except (OSError, UnicodeDecodeError, EOFError) as err:
        raise LogError(f"cannot read CARMEN log {p}: {err}") from err


def _numbers(f: list[str], a: int, b: int, where: str, what: str) -> np.ndarray:
    if len(f) < b:
        raise LogError(f"{where}: malformed {f[0]} line: {len(f)} fields, {what} needs {b}")
    try:
        v = np.array([float(x) for x in f[a:b]])
    except ValueError as err:
        raise LogError(f"{where}: malformed {f[0]} line ({err})") from err
    if not np.isfinite(v).all():
        raise LogError(f"{where}: non-finite value in a {f[0]} line")
    return v


def _count(f: list[str], k: int, where: str) -> int:
    try:
        n = int(f[k])
    except (ValueError, IndexError) as err:
        raise LogError(f"{where}: malformed {f[0]} line: no beam count ({err})") from err
    if n < 2:
        raise LogError(f"{where}: {f[0]} announces {n} readings")
    return n


def _flaser(f: list[str], params: LaserParams, side: str, where: str):
    n = _count(f, 1, where)
    v = _numbers(f, 2, 2 + n + 7, where, f"{n} readings, two poses and a time")
    geo = beam_geometry(params, n, where)
    laser_pose, robot_pose = v[n : n + 3], v[n + 3 : n + 6]
    yaw = 0.0 if side == "front" else math.pi
    if laser_pose.any():  # the line's own laser pose: where the laser was (a corrected log writes one pose twice)
        rel = np.round(between(robot_pose, laser_pose), 9)  # one pose written twice: 0, not round-off
        mount = MountPose(x=float(rel[0]), y=float(rel[1]), yaw=yaw)
    else:
        mount = MountPose(x=params.offset if side == "front" else -params.offset, yaw=yaw)
    return _scan(v[:n], geo, v[n + 6], mount), robot_pose, geo.describe()


def _robotlaser(f: list[str], params: LaserParams, side: str, where: str):
    n = _count(f, 8, where)
    head = _numbers(f, 2, 7, where, "the geometry")
    ranges = _numbers(f, 9, 9 + n, where, f"{n} readings")
    m = int(_numbers(f, 9 + n, 10 + n, where, "a remission count")[0])
    tail = _numbers(f, 10 + n + m, 10 + n + m + 12, where, "the laser and robot poses and a time")
    geo = line_geometry(head[0], head[1], head[2], head[3], n, where)
    laser_pose, robot_pose = tail[0:3], tail[3:6]
    rel = between(robot_pose, laser_pose)
    mount = MountPose(x=float(rel[0]), y=float(rel[1]), yaw=float(rel[2]))
    return _scan(ranges, geo, tail[11], mount), robot_pose, geo.describe()


def _scan(ranges: np.ndarray, geo, stamp: float, mount: MountPose) -> LaserScan:
    ranges = np.where(ranges >= geo.max_range, np.inf, ranges)
    return LaserScan(float(stamp), geo.angle_min, geo.increment, 0.02, geo.max_range, ranges, mount, scan_time=0.0)


def _odom(f: list[str], where: str) -> tuple[float, float, float, float]:
    v = _numbers(f, 1, 8, where, "x y θ tv rv accel t")
    return float(v[6]), float(v[0]), float(v[1]), float(v[2])
