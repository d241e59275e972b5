"""The simulated 360° 2D lidar: exact ray casting of walls, object parts and persons at the mount height."""

from __future__ import annotations

import math
from functools import partial

import numpy as np

from ..config import LidarConfig
from ..messages import LaserScan, Pose2D
from .still import RenderJob, StillFrame
from .raycast import PrismSet, RayFan, WallGrid, cylinder_hits, pack_cylinders, prism_hits
from .world import World


class SimLidar:
    """Casts ``beams`` rays over 360° (angle_min = -pi, CCW) from the mount pose; adds relative noise and dropouts."""

    def __init__(self, world: World, lidar: LidarConfig, range_noise: float, dropout: float, rng: np.random.Generator):
        self.world, self.cfg = world, lidar
        self.mount = lidar.mount.pose()
        self.range_noise, self.dropout, self.rng = range_noise, dropout, rng
        self.increment = 2.0 * math.pi / lidar.beams
        self.angles = -math.pi + self.increment * np.arange(lidar.beams)
        self._fan = RayFan(np.cos(self.angles), np.sin(self.angles))
        g = world.structure
        self._walls = WallGrid(world.wall_mask(), g.resolution, g.origin[:2])
        self._static_version = -1
        self._persons_version = -1
        self._still = StillFrame()

    def _objects(self) -> PrismSet:
        if self._static_version != self.world.static_version:
            z = self.mount.z
            self._prisms = PrismSet.pack([q for o in self.world.objects if o.spans(z) for q in o.prisms()])
            self._static_version = self.world.static_version
        return self._prisms

    def _persons(self) -> tuple[PrismSet, np.ndarray]:
        if self._persons_version != self.world.persons_version:
            z = self.mount.z
            prisms, cylinders = [], []
            for p in self.world.persons:
                ps, cs = p.primitives()
                prisms += [q for q in ps if q[1] <= z <= q[2]]
                cylinders += [c for c in cs if c[3] <= z <= c[4]]
            self._person_geometry = (PrismSet.pack(prisms), pack_cylinders(cylinders))
            self._persons_version = self.world.persons_version
        return self._person_geometry

    def geometry(self) -> tuple[PrismSet, PrismSet, np.ndarray]:
        """The world's objects, person prisms and person cylinders at the laser's height, packed (immutable)."""
        return (self._objects(), *self._persons())

    def true_ranges(self, pose: Pose2D, geometry: tuple[PrismSet, PrismSet, np.ndarray] | None = None) -> np.ndarray:
        """Noise-free distances [m] per beam from the laser at robot pose ``pose``; inf beyond range_max."""
        objects, prisms, cyl = self.geometry() if geometry is None else geometry
        m = self.mount
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        ox, oy = pose.x + c * m.x - s * m.y, pose.y + s * m.x + c * m.y
        a = self.angles + (pose.theta + m.yaw)
        dx, dy = np.cos(a), np.sin(a)
        rmax = self.cfg.range_max
        r = np.minimum(self._walls.first_hit(ox, oy, dx, dy, rmax), rmax)
        origin, heading = (ox, oy, m.z), pose.theta + m.yaw
        for ps in (objects, prisms):
            r = np.minimum(r, prism_hits(ps, origin, dx, dy, None, r, self._fan.pairs(ps, ox, oy, heading, r)))
        r = np.minimum(r, cylinder_hits(cyl, origin, dx, dy, None, r))
        return np.where(r <= rmax, r, np.inf)

    def scan(self, pose: Pose2D, stamp: float) -> LaserScan:
        """One scan at robot pose ``pose`` [map frame]; stamp [s]. Too-close returns are nan, none is +inf."""
        return self.scan_job(pose, stamp)()

    def scan_job(self, pose: Pose2D, stamp: float) -> RenderJob[LaserScan]:
        """``scan`` as a call that reads no world state: the geometry is packed now, the rays cast when called
        (in a worker thread while the world moves on). Calls must not overlap: they draw from the sensor's noise."""
        geometry = self.geometry()
        return RenderJob(partial(self._render, pose, stamp, geometry), self._still.holds(pose, geometry))

    def _render(self, pose: Pose2D, stamp: float, geometry: tuple[PrismSet, PrismSet, np.ndarray]) -> LaserScan:
        r = self._still.get(pose, geometry, partial(self.true_ranges, pose, geometry))
        noise = self.rng.standard_normal(r.shape[0])
        lost = self.rng.random(r.shape[0]) < self.dropout
        with np.errstate(invalid="ignore"):
            r = r * (1.0 + self.range_noise * noise)
        r = np.where(r > self.cfg.range_max, np.inf, r)
        r = np.where(r < self.cfg.range_min, np.nan, r)
        r[lost] = np.inf
        return LaserScan(
            stamp=stamp,
            angle_min=-math.pi,
            angle_increment=self.increment,
            range_min=self.cfg.range_min,
            range_max=self.cfg.range_max,
            ranges=r,
            mount=self.mount,
            scan_time=1.0 / self.cfg.rate,
        )
