"""Clearance of the robot disc to walls and static objects (distance transform) and to persons (analytic)."""

from __future__ import annotations

import math

import numpy as np

from ..grid_transforms import distance_transform_edt
from .raycast import PrismSet, pack_cylinders
from .shapes import rasterise
from .world import World


def blocking_mask(world: World, height: float) -> np.ndarray:
    """[row, col] cells blocked for a body of ``height`` [m]: walls and object parts starting below it (but the
    docks' arms, which the robot passes within centimetres: their distance is exact, see ``dock_clearance``)."""
    g = world.structure
    mask = world.wall_mask().copy()
    polys = [p for o in world.objects if o.z_min < height and o.kind != "dock" for p in o.polygons]
    return rasterise(mask, g.resolution, g.origin[:2], polys)


def prism_distance(ps: PrismSet, x: float, y: float) -> float:
    """Distance [m] from the point to the nearest of the convex footprints (0 inside one)."""
    if len(ps) == 0:
        return math.inf
    v, n = ps.verts, ps.normals
    px, py = x - v[..., 0], y - v[..., 1]
    inside = (n[..., 0] * px + n[..., 1] * py <= 0.0).all(axis=1)
    if inside.any():
        return 0.0
    ex, ey = -n[..., 1], n[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.minimum(np.maximum((px * ex + py * ey) / (ex * ex + ey * ey), 0.0), 1.0)  # np.clip's wrapper costs more
    return float(np.sqrt(((px - u * ex) ** 2 + (py - u * ey) ** 2).min()))


class CollisionModel:
    """Clearance [m] of a point (the robot centre) to everything that a body of ``height`` [m] would touch.

    Static rasters are built here (the first moving step would otherwise stall the loop ~12 ms for a home) and
    rebuilt only when the world's objects change, person geometry when persons change.
    """

    def __init__(self, world: World, height: float) -> None:
        self.world, self.height = world, height
        self._static_version = -1
        self._persons_version = -1
        self._refresh_static()
        self._refresh_persons()

    @property
    def built_for(self) -> tuple[int, int]:
        """The world's (static_version, persons_version) the rasters and person geometry were last built for."""
        return self._static_version, self._persons_version

    def _refresh_static(self) -> None:
        w = self.world
        if self._static_version == w.static_version:
            return
        mask = blocking_mask(w, self.height)
        docks = [q for o in w.objects if o.kind == "dock" and o.z_min < self.height for q in o.prisms()]
        self._docks = PrismSet.pack(docks)
        self._res = w.structure.resolution
        self._origin = w.structure.origin[:2]
        self._shape = mask.shape
        if mask.any():
            edt, (self._near_r, self._near_c) = distance_transform_edt(~mask, return_indices=True)
            self._centre_dist = edt * self._res
        else:
            self._centre_dist = np.full(mask.shape, np.inf)
        self._static_version = w.static_version

    def _refresh_persons(self) -> None:
        w = self.world
        if self._persons_version == w.persons_version:
            return
        self._persons: list[tuple[float, float, float, PrismSet, np.ndarray]] = []
        for p in w.persons:
            prisms, cylinders = p.primitives()
            prisms = [q for q in prisms if q[1] < self.height]
            cyl = pack_cylinders([c for c in cylinders if c[3] < self.height])
            pts = [q[0] for q in prisms] + [np.array([[c[0], c[1]]]) for c in cyl]
            reach = max((float(np.hypot(a[:, 0] - p.x, a[:, 1] - p.y).max()) for a in pts), default=0.0) + 0.1
            self._persons.append((p.x, p.y, reach, PrismSet.pack(prisms), cyl))
        self._persons_version = w.persons_version

    def static_clearance(self, x: float, y: float, near: float = 0.5) -> float:
        """Distance [m] to the nearest blocked cell; exact-ish (neighbourhood box distance) below ``near`` [m],
        a lower bound above it; 0 off the grid."""
        self._refresh_static()
        res, (ox, oy) = self._res, self._origin
        r, c = math.floor((y - oy) / res), math.floor((x - ox) / res)
        rows, cols = self._shape
        if not (0 <= r < rows and 0 <= c < cols):
            return 0.0
        d = float(self._centre_dist[r, c])
        if d > near + 3.0 * res:
            return d - 1.5 * res
        window = (slice(max(r - 1, 0), r + 2), slice(max(c - 1, 0), c + 2))
        best = math.inf
        half = 0.5 * res
        for nr, nc in zip(self._near_r[window].ravel().tolist(), self._near_c[window].ravel().tolist(), strict=True):
            ddx = max(abs(x - (ox + (nc + 0.5) * res)) - half, 0.0)
            ddy = max(abs(y - (oy + (nr + 0.5) * res)) - half, 0.0)
            best = min(best, ddx * ddx + ddy * ddy)
        return math.sqrt(best)

    def person_clearance(self, x: float, y: float, near: float = 0.5) -> float:
        """Distance [m] to the nearest person body part below ``height``; inf if none is within ``near`` [m]."""
        self._refresh_persons()
        best = math.inf
        for px, py, reach, prisms, cyl in self._persons:
            if math.hypot(x - px, y - py) > reach + near:
                continue
            best = min(best, prism_distance(prisms, x, y))
            if cyl.shape[0]:
                best = min(best, float(np.maximum(np.hypot(x - cyl[:, 0], y - cyl[:, 1]) - cyl[:, 2], 0.0).min()))
        return best

    def clearance(self, x: float, y: float, near: float = 0.5) -> float:
        """Distance [m] from (x, y) to the nearest obstacle of any kind (accurate below ``near`` [m])."""
        return min(self.static_clearance(x, y, near), self.person_clearance(x, y, near), self.dock_clearance(x, y))

    def dock_clearance(self, x: float, y: float) -> float:
        """Exact distance [m] to the nearest dock arm; inf without docks."""
        self._refresh_static()
        return prism_distance(self._docks, x, y)
