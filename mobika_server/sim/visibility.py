"""Line of sight from a camera to simulated persons: rays to points on each body against walls, furniture, people."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..geometry import wrap_angles
from ..mapping.traverse import segment_cells
from .body import Cylinder
from .raycast import PrismSet, WallGrid, prism_hits
from .shapes import convex_contains
from .world import SimObject, SimPerson, World

SUPPORT_MAX = 1.0  # [m] a lying person on a bed at most this high lies on its mattress (not inside it)
LEG_SIDES = 8  # a leg cylinder is cast as the regular octagon around it

# Points on the body (forward, left, up) [m] in the person's frame; the visible share of the rays is the visibility.
BODY_POINTS = {
    "standing": np.array([
        (0.0, 0.0, 1.6), (0.0, 0.16, 1.4), (0.0, -0.16, 1.4), (0.0, 0.0, 1.15), (0.0, 0.12, 0.95),
        (0.0, -0.12, 0.95), (0.0, 0.1, 0.6), (0.0, -0.1, 0.6), (0.0, 0.1, 0.25), (0.0, -0.1, 0.25),
    ]),
    "sitting": np.array([
        (0.0, 0.0, 1.25), (0.0, 0.16, 1.1), (0.0, -0.16, 1.1), (0.0, 0.0, 0.85), (0.0, 0.14, 0.65),
        (0.0, -0.14, 0.65), (0.3, 0.1, 0.55), (0.3, -0.1, 0.55), (0.5, 0.1, 0.3), (0.5, -0.1, 0.3),
    ]),
    "lying": np.array([
        (0.75, 0.0, 0.2), (0.45, 0.12, 0.2), (0.45, -0.12, 0.2), (0.1, 0.0, 0.25), (-0.2, 0.1, 0.2),
        (-0.2, -0.1, 0.2), (-0.5, 0.08, 0.15), (-0.5, -0.08, 0.15), (-0.8, 0.0, 0.1),
    ]),
}


@dataclass(frozen=True, slots=True)
class View:
    """A camera in the map frame: position [m], optical axis yaw [rad], half the horizontal FOV [rad], range [m]."""

    x: float
    y: float
    z: float
    yaw: float
    half_fov: float
    range_min: float
    range_max: float


def octagon(cyl: Cylinder) -> tuple[np.ndarray, float, float]:
    """The CCW regular octagon circumscribing a vertical cylinder, as a prism."""
    cx, cy, r, z0, z1 = cyl
    a = 2.0 * math.pi * np.arange(LEG_SIDES) / LEG_SIDES
    rr = r / math.cos(math.pi / LEG_SIDES)
    return np.column_stack((cx + rr * np.cos(a), cy + rr * np.sin(a))), z0, z1


def _in_footprint(ps: PrismSet, pid: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Whether each point (K, 2) lies inside the footprint of prism pid (K,)."""
    side = (ps.normals[pid] * (xy[:, None, :] - ps.verts[pid])).sum(axis=2)
    return (side <= 1e-9).all(axis=1)


def _inside(ps: PrismSet, pid: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Whether each point (K, 3) lies inside prism pid (K,): then the prism carries the body, it does not hide it."""
    return _in_footprint(ps, pid, pts[:, :2]) & (ps.z0[pid] <= pts[:, 2]) & (pts[:, 2] <= ps.z1[pid])


def blocked_by(
    ps: PrismSet, origin: tuple[float, float, float], pts: np.ndarray, ray_owner: np.ndarray | None = None,
    prism_owner: np.ndarray | None = None,
) -> np.ndarray:
    """Which rays from ``origin`` to the points (R, 3) enter a prism before reaching the point.

    A prism whose bounding circle is farther than its radius from the ray's segment, a prism holding the point and
    a prism of the ray's own person (same owner) are not tested.
    """
    r = pts.shape[0]
    if len(ps) == 0 or r == 0:
        return np.zeros(r, dtype=bool)
    o = np.array(origin[:2])
    seg = pts[:, :2] - o
    length2 = np.maximum((seg * seg).sum(axis=1), 1e-12)
    rel = ps.centre[None, :, :] - o
    s = np.clip((rel * seg[:, None, :]).sum(axis=2) / length2[:, None], 0.0, 1.0)
    gap = rel - s[:, :, None] * seg[:, None, :]
    near = (gap * gap).sum(axis=2) <= ps.radius[None, :] ** 2
    if ray_owner is not None and prism_owner is not None:
        near &= ray_owner[:, None] != prism_owner[None, :]
    rid, pid = np.nonzero(near)
    keep = ~_inside(ps, pid, pts[rid])
    rid, pid = rid[keep], pid[keep]
    d = pts - np.array(origin)
    return prism_hits(ps, origin, d[:, 0], d[:, 1], d[:, 2], 1.0, (rid, pid)) < 1.0


class Visibility:
    """Casts rays from cameras to the world's persons; caches packed geometry per world version."""

    def __init__(self, world: World) -> None:
        self.world = world
        g = world.structure
        self.walls = WallGrid(world.wall_mask(), g.resolution, g.origin[:2])
        self._static_version = self._persons_version = -1
        self._seen: dict[View, tuple[np.ndarray, np.ndarray]] = {}  # per view, while the world is unchanged

    def _objects(self) -> PrismSet:
        if self._static_version != self.world.static_version:
            self._prisms = PrismSet.pack([q for o in self.world.objects for q in o.prisms()])
            self._static_version = self.world.static_version
            self._persons_version = -1  # the supports under lying persons may have changed
        return self._prisms

    def _persons(self) -> tuple[PrismSet, np.ndarray, np.ndarray, np.ndarray]:
        """Packed person prisms with their owners' indices; all body points (R, 3) with theirs."""
        self._objects()
        if self._persons_version != self.world.persons_version:
            prisms, owners, points, point_owner = [], [], [], []
            for i, p in enumerate(self.world.persons):
                ps, cs = p.primitives()
                body = ps + [octagon(c) for c in cs]
                prisms += body
                owners += [i] * len(body)
                pts = body_points(p, support_height(self.world.objects, p) if p.posture == "lying" else 0.0)
                points.append(pts)
                point_owner.append(np.full(len(pts), i))
            self._geometry = (
                PrismSet.pack(prisms), np.array(owners, dtype=np.intp),
                np.concatenate(points) if points else np.zeros((0, 3)),
                np.concatenate(point_owner) if point_owner else np.zeros(0, dtype=np.intp),
            )
            self._persons_version = self.world.persons_version
        return self._geometry

    def observe(self, view: View) -> tuple[np.ndarray, np.ndarray]:
        """Per world person: horizontal distance [m] from the camera to the body centre, and the visible share of
        the body's rays (of a lying body's rays in view; 0 outside the field of view or the range). Read-only
        arrays, the same for the same view while nothing in the world moves (a standing robot, the building's
        fixed cameras)."""
        versions = (self._static_version, self._persons_version)
        self._persons()
        if versions != (self._static_version, self._persons_version):
            self._seen.clear()
        if (known := self._seen.get(view)) is not None:
            return known
        if len(self._seen) >= 16:
            self._seen.clear()
        dist, frac = self._observe(view)
        dist.setflags(write=False)
        frac.setflags(write=False)
        self._seen[view] = (dist, frac)
        return dist, frac

    def _observe(self, view: View) -> tuple[np.ndarray, np.ndarray]:
        persons = self.world.persons
        objects = self._objects()
        prisms, prism_owner, points, point_owner = self._persons()
        n = len(persons)
        px = np.array([p.x for p in persons], dtype=float)
        py = np.array([p.y for p in persons], dtype=float)
        dist = np.hypot(px - view.x, py - view.y)
        seen = _in_frustum(view, px, py)
        # a lying body is 1.7 m long: from beside the chest its centre is out of view while the head and shoulders
        # are in it, as a person detector needs them; in view too with the head in view, and the visible share is
        # of the body's points in view (those out of the frame are no occlusion)
        lying = np.array([p.posture == "lying" for p in persons], dtype=bool)
        part = lying[point_owner]
        outside = np.zeros(len(points), dtype=bool)
        outside[part] = ~_in_frustum(view, points[part, 0], points[part, 1])
        heads = np.searchsorted(point_owner, np.arange(n))  # each body's first point: a lying one's head
        seen |= lying & ~outside[heads]
        frac = np.zeros(n)
        if not seen.any():
            return dist, frac
        sel = seen[point_owner] & ~outside
        pts, owner = points[sel], point_owner[sel]
        origin = (view.x, view.y, view.z)
        blocked = self._wall_blocked(view, pts)
        near = np.hypot(objects.centre[:, 0] - view.x, objects.centre[:, 1] - view.y) - objects.radius
        blocked |= blocked_by(objects.select(near <= view.range_max + 1.0), origin, pts)
        blocked |= blocked_by(prisms, origin, pts, owner, prism_owner)
        total = np.bincount(owner, minlength=n)
        clear = np.bincount(owner[~blocked], minlength=n)
        frac[seen] = clear[seen] / total[seen]
        return dist, frac

    def _wall_blocked(self, view: View, pts: np.ndarray) -> np.ndarray:
        """Which horizontal segments from the camera to the points (R, 3) enter a wall cell: every cell each one
        passes through, however short (a corner's sliver included)."""
        w = self.walls
        ox, oy, res = w.origin[0], w.origin[1], w.resolution
        n = pts.shape[0]
        cells = segment_cells(np.full(n, (view.x - ox) / res), np.full(n, (view.y - oy) / res),
                              (pts[:, 0] - ox) / res, (pts[:, 1] - oy) / res)
        return cells.hits(w.occ)

    def free_range(self, view: View, bearing: float) -> float:
        """Horizontal distance [m] from the camera to the first wall along map bearing [rad] (inf if none)."""
        hit = self.walls.first_hit(view.x, view.y, np.array([math.cos(bearing)]), np.array([math.sin(bearing)]),
                                   view.range_max)
        return float(hit[0])


def _in_frustum(view: View, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Whether points (x, y) [m] lie within the view's range and horizontal field of view."""
    d = np.hypot(xs - view.x, ys - view.y)
    rel = wrap_angles(np.arctan2(ys - view.y, xs - view.x) - view.yaw)
    return (d >= view.range_min) & (d <= view.range_max) & (np.abs(rel) <= view.half_fov)


def support_height(objects: tuple[SimObject, ...], person: SimPerson) -> float:
    """Top [m] of the bed under a person's centre (they lie on its mattress), 0 on the floor."""
    tops = [o.z_max for o in objects if o.kind == "bed" and o.z_max <= SUPPORT_MAX
            and any(convex_contains(p, np.array(person.x), np.array(person.y)) for p in o.polygons)]
    return max(tops, default=0.0)


def body_points(person: SimPerson, support: float = 0.0) -> np.ndarray:
    """The person's body points (K, 3) in the map frame [m]; a lying person's raised onto ``support`` [m]."""
    local = BODY_POINTS[person.posture]
    c, s = math.cos(person.theta), math.sin(person.theta)
    x = person.x + c * local[:, 0] - s * local[:, 1]
    y = person.y + s * local[:, 0] + c * local[:, 1]
    return np.column_stack((x, y, local[:, 2] + support))
