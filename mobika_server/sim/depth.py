"""The simulated depth camera: per-pixel rays against the floor, walls, object prisms and persons."""

from __future__ import annotations

import math
from functools import partial

import numpy as np

from ..config import CameraConfig
from ..messages import CameraIntrinsics, DepthFrame, Pose2D
from .still import RenderJob, StillFrame
from .raycast import PrismSet, RayFan, WallGrid, cylinder_hits, pack_cylinders, prism_hits
from .world import World

OPTICAL_TO_BODY = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


class SimDepthCamera:
    """Renders depth along the optical axis [m] (0 = no return) with noise sigma = depth_noise * z^2."""

    def __init__(self, world: World, camera: CameraConfig, depth_noise: float, rng: np.random.Generator) -> None:
        self.world, self.cfg = world, camera
        self.mount = camera.mount.pose()
        self.intrinsics = CameraIntrinsics.from_fov(
            camera.width, camera.height, math.radians(camera.hfov_deg), math.radians(camera.vfov_deg)
        )
        self.noise, self.rng = depth_noise, rng
        k = self.intrinsics
        v, u = np.mgrid[0 : k.height, 0 : k.width]
        rays = np.stack(((u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones(u.shape)), axis=-1).reshape(-1, 3)
        self._rays = rays @ (self.mount.rotation() @ OPTICAL_TO_BODY).T  # base_link, optical z = 1 per unit t
        self._fan = RayFan(self._rays[:, 0], self._rays[:, 1])
        g = world.structure
        self._walls = WallGrid(world.wall_mask(), g.resolution, g.origin[:2])
        self._static_version = -1
        self._persons_version = -1
        self._still = StillFrame()

    def _objects(self) -> PrismSet:
        if self._static_version != self.world.static_version:
            self._prisms = PrismSet.pack([q for o in self.world.objects for q in o.prisms()])
            self._static_version = self.world.static_version
        return self._prisms

    def _persons(self) -> tuple[PrismSet, np.ndarray]:
        if self._persons_version != self.world.persons_version:
            prisms, cylinders = [], []
            for p in self.world.persons:
                ps, cs = p.primitives()
                prisms += ps
                cylinders += cs
            self._person_geometry = (PrismSet.pack(prisms), pack_cylinders(cylinders))
            self._persons_version = self.world.persons_version
        return self._person_geometry

    def geometry(self) -> tuple[PrismSet, PrismSet, np.ndarray]:
        """The world's object prisms, person prisms and person cylinders, packed (immutable)."""
        return (self._objects(), *self._persons())

    def true_depth(self, pose: Pose2D, geometry: tuple[PrismSet, PrismSet, np.ndarray] | None = None) -> np.ndarray:
        """Noise-free depth image (height, width) [m] at robot pose ``pose``; 0 where nothing is within range."""
        objects, prisms, cyl = self.geometry() if geometry is None else geometry
        m = self.mount
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        ox, oy, oz = pose.x + c * m.x - s * m.y, pose.y + s * m.x + c * m.y, m.z
        bx, by, dz = self._rays[:, 0], self._rays[:, 1], self._rays[:, 2]
        dx, dy = c * bx - s * by, s * bx + c * by
        rmax = self.cfg.range_max
        with np.errstate(divide="ignore"):
            t = np.where(dz < 0.0, -oz / dz, np.inf)
        limit = np.minimum(t, rmax)
        t = np.minimum(t, self._walls.first_hit(ox, oy, dx, dy, limit))
        limit = np.minimum(t, rmax)
        origin = (ox, oy, oz)
        for ps in (objects, prisms):
            hits = prism_hits(ps, origin, dx, dy, dz, limit, self._fan.pairs(ps, ox, oy, pose.theta, limit))
            t = limit = np.minimum(t, hits)
        t = np.minimum(t, cylinder_hits(cyl, origin, dx, dy, dz, limit))
        t = np.where(t <= rmax, t, 0.0)
        return t.reshape(self.intrinsics.height, self.intrinsics.width)

    def render(self, pose: Pose2D, stamp: float) -> DepthFrame:
        """One depth frame at robot pose ``pose`` [map frame]; stamp [s]."""
        return self.render_job(pose, stamp)()

    def render_job(self, pose: Pose2D, stamp: float) -> RenderJob[DepthFrame]:
        """``render`` as a call that reads no world state: the geometry is packed now, the rays cast when called
        (in a worker thread while the world moves on). Calls must not overlap: they draw from the camera's noise."""
        geometry = self.geometry()
        return RenderJob(partial(self._render, pose, stamp, geometry), self._still.holds(pose, geometry))

    def _render(self, pose: Pose2D, stamp: float, geometry: tuple[PrismSet, PrismSet, np.ndarray]) -> DepthFrame:
        z = self._still.get(pose, geometry, partial(self.true_depth, pose, geometry))
        noise = self.rng.standard_normal(z.shape)
        noisy = z + self.noise * z * z * noise
        depth = np.where((z > 0.0) & (noisy > 0.0), noisy, 0.0).astype(np.float32)
        return DepthFrame(stamp, depth, self.intrinsics, self.mount)
