"""What a simulated contact touched: the nearest person body part, object part or wall cell to the robot's disc."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..messages import Pose2D
from .raycast import PrismSet
from .world import World

WALL_WINDOW = 0.6  # [m] wall cells are looked for this far round the robot's centre


@dataclass(frozen=True)
class Contact:
    """One contact event: when [s, simulated], the robot's true pose, and what it touched (kind, name, part)."""

    t: float
    pose: Pose2D
    kind: str  # "person", "object", "wall" or "unknown"
    name: str  # the person's id, the object's name, "" for a wall
    part: str  # the body part ("torso", "leg", "thighs", "body"), the object's kind, "" for a wall
    point: tuple[float, float]  # [m] the obstacle's point nearest to the robot's centre
    clearance: float  # [m] from the robot's centre to that point

    def as_dict(self) -> dict:
        return {
            "t": round(self.t, 2), "pose": [round(self.pose.x, 3), round(self.pose.y, 3),
                                            round(math.degrees(self.pose.theta), 1)],
            "kind": self.kind, "name": self.name, "part": self.part,
            "point": [round(self.point[0], 3), round(self.point[1], 3)], "clearance": round(self.clearance, 3),
        }


def _prism_nearest(poly: np.ndarray, x: float, y: float) -> tuple[float, tuple[float, float]]:
    """Distance [m] from (x, y) to a convex CCW polygon and its nearest point (the point itself inside)."""
    ps = PrismSet.pack([(poly, 0.0, 1.0)])
    v, n = ps.verts[0], ps.normals[0]
    px, py = x - v[:, 0], y - v[:, 1]
    if (n[:, 0] * px + n[:, 1] * py <= 0.0).all():
        return 0.0, (x, y)
    ex, ey = -n[:, 1], n[:, 0]
    u = np.clip((px * ex + py * ey) / (ex * ex + ey * ey), 0.0, 1.0)
    qx, qy = v[:, 0] + u * ex, v[:, 1] + u * ey
    i = int(np.argmin(np.hypot(x - qx, y - qy)))
    return float(math.hypot(x - qx[i], y - qy[i])), (float(qx[i]), float(qy[i]))


def _person_part(posture: str, index: int, cylinder: bool) -> str:
    if cylinder:
        return "leg"
    if posture == "lying":
        return "body"
    return "torso" if index == 0 else "thighs"


def touched(world: World, pose: Pose2D, height: float, t: float) -> Contact:
    """The obstacle a body of ``height`` [m] at ``pose`` is nearest to (what it touches when in contact)."""
    x, y = pose.x, pose.y
    best: tuple[float, str, str, str, tuple[float, float]] = (math.inf, "unknown", "", "", (x, y))
    for p in world.persons:
        prisms, cylinders = p.primitives()
        for i, (poly, z0, _z1) in enumerate(prisms):
            if z0 < height:
                d, q = _prism_nearest(poly, x, y)
                best = min(best, (d, "person", p.id, _person_part(p.posture, i, False), q), key=lambda b: b[0])
        for cx, cy, r, z0, _z1 in cylinders:
            if z0 < height:
                c = math.hypot(x - cx, y - cy)
                d = max(c - r, 0.0)
                q = (cx + (x - cx) * r / c, cy + (y - cy) * r / c) if c > 0 else (cx, cy)
                best = min(best, (d, "person", p.id, "leg", q), key=lambda b: b[0])
    for o in world.objects:
        if o.z_min < height:
            for poly in o.polygons:
                d, q = _prism_nearest(poly, x, y)
                best = min(best, (d, "object", o.name, o.kind, q), key=lambda b: b[0])
    wall = _nearest_wall(world, x, y)
    if wall is not None:
        best = min(best, (wall[0], "wall", "", "", wall[1]), key=lambda b: b[0])
    d, kind, name, part, q = best
    return Contact(t, pose, kind, name, part, q, d)


def _nearest_wall(world: World, x: float, y: float) -> tuple[float, tuple[float, float]] | None:
    """Distance [m] to the edge of the nearest wall cell within WALL_WINDOW and that edge's point, else None."""
    g = world.structure
    res, (ox, oy) = g.resolution, g.origin[:2]
    mask = world.wall_mask()
    r0, c0 = math.floor((y - WALL_WINDOW - oy) / res), math.floor((x - WALL_WINDOW - ox) / res)
    r1, c1 = math.floor((y + WALL_WINDOW - oy) / res) + 1, math.floor((x + WALL_WINDOW - ox) / res) + 1
    r0, c0, r1, c1 = max(r0, 0), max(c0, 0), min(r1, mask.shape[0]), min(c1, mask.shape[1])
    if r0 >= r1 or c0 >= c1:
        return None
    rows, cols = np.nonzero(mask[r0:r1, c0:c1])
    if not rows.size:
        return None
    lo_x, lo_y = ox + (cols + c0) * res, oy + (rows + r0) * res
    qx, qy = np.clip(x, lo_x, lo_x + res), np.clip(y, lo_y, lo_y + res)
    d = np.hypot(x - qx, y - qy)
    i = int(np.argmin(d))
    return float(d[i]), (float(qx[i]), float(qy[i]))
