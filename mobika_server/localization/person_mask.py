"""Scan beams ending on a tracked person's body are not map evidence: left out (no return) before localization."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..messages import LaserScan, Pose2D

# the body each posture puts in the lidar plane, as a capsule: from the reported (x, y) along theta [m], radius [m]
# (standing: the legs; sitting: the torso to the lower legs ahead; lying: the head back to the feet)
BODY = {"standing": (0.0, 0.0, 0.35), "sitting": (0.0, 0.55, 0.35), "lying": (-1.75, 0.0, 0.35)}


def mask_persons(scan: LaserScan, pose: Pose2D, persons: list[dict]) -> LaserScan:
    """``scan`` with +inf (no return) for the beams whose end lies on a tracked person's body (a capsule per
    posture, BODY), the robot at ``pose`` [map]; the same scan when no beam ends on anyone.

    A fallen resident lying along a wall hides that wall behind a 1.7 m edge 0.3–0.5 m in front of it: matched
    to the map, it slid the pose 0.2 m towards the wall and the robot was lost beside them (issue 24)."""
    if not persons:
        return scan
    r = np.asarray(scan.ranges, dtype=float)
    angles = scan.angle_min + scan.angle_increment * np.arange(r.size)
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    lx, ly = pose.x + c * scan.mount.x - s * scan.mount.y, pose.y + s * scan.mount.x + c * scan.mount.y
    heading = pose.theta + scan.mount.yaw + angles
    ok = np.isfinite(r)
    ex, ey = lx + np.where(ok, r, 0.0) * np.cos(heading), ly + np.where(ok, r, 0.0) * np.sin(heading)
    on_body = np.zeros(r.size, dtype=bool)
    for p in persons:
        a0, a1, radius = BODY.get(p["posture"], BODY["standing"])
        d = _capsule_distance(ex, ey, p["x"], p["y"], p["theta"], a0, a1)
        on_body |= ok & (d <= radius)
    if not on_body.any():
        return scan
    return replace(scan, ranges=np.where(on_body, np.inf, r))


def _capsule_distance(
    x: np.ndarray, y: np.ndarray, px: float, py: float, theta: float, a0: float, a1: float
) -> np.ndarray:
    """Distance [m] of the points to the segment from (px, py) + a0 · dir to (px, py) + a1 · dir, dir = theta."""
    ux, uy = math.cos(theta), math.sin(theta)
    lo, hi = min(a0, a1), max(a0, a1)
    along = np.clip((x - px) * ux + (y - py) * uy, lo, hi)
    return np.hypot(x - (px + along * ux), y - (py + along * uy))
