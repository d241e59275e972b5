"""The camera detector model: reports only persons a camera sees, with range- and occlusion-dependent errors."""

from __future__ import annotations

import math

import numpy as np

from ..errors import WorldError
from ..geometry import wrap_angle
from ..messages import Pose2D
from .detector_config import CameraSpec, SimDetectorConfig
from .visibility import View, Visibility
from .world import World

HEAD_FROM_CENTRE = 0.75  # [m] a lying person's head centre ahead of the simulated body centre, along theta
PHANTOM_WALL_GAP = 0.3  # [m] a phantom stands at least this far in front of the wall its camera looks at
SWAP = {"standing": "sitting", "sitting": "standing", "lying": "lying"}


def detection_probability(
    dist: np.ndarray, visible: np.ndarray, camera: CameraSpec, cfg: SimDetectorConfig
) -> np.ndarray:
    """Per person: 1 - miss_rate near and in full view, falling linearly to far_detection times that at range_max,
    and in proportion to the visible share of the body; 0 below min_visible (or out of view)."""
    span = camera.range_max - camera.range_min
    along = np.clip((dist - camera.range_min) / span, 0.0, 1.0)
    by_range = 1.0 - (1.0 - cfg.far_detection) * along
    return np.where(visible >= max(cfg.min_visible, 1e-9), (1.0 - cfg.miss_rate) * by_range * visible, 0.0)


def robot_camera_view(rc: CameraSpec, robot: Pose2D) -> View:
    """The robot camera ``rc`` in the map frame, the robot at ``robot``."""
    c, s = math.cos(robot.theta), math.sin(robot.theta)
    return View(robot.x + c * rc.x - s * rc.y, robot.y + s * rc.x + c * rc.y, rc.z,
                robot.theta + math.radians(rc.yaw_deg), math.radians(rc.hfov_deg) / 2, rc.range_min, rc.range_max)


class CameraDetector:
    """The robot's camera and the room cameras; one seeded random stream, drawn in a fixed order per batch."""

    def __init__(self, world: World, cfg: SimDetectorConfig, rng: np.random.Generator) -> None:
        self.world, self.cfg, self.rng = world, cfg, rng
        self.visibility = Visibility(world)
        self._aliases: dict[str, tuple[str, float]] = {}  # true id -> (reported id, until stamp [s])
        self._switches = 0
        self._phantoms = 0
        walls, g = world.wall_mask(), world.structure
        for cam in cfg.room_cameras:
            r = math.floor((cam.y - g.origin[1]) / g.resolution)
            c = math.floor((cam.x - g.origin[0]) / g.resolution)
            if 0 <= r < walls.shape[0] and 0 <= c < walls.shape[1] and walls[r, c]:
                raise WorldError(f"[sim.detector] room camera {cam.name!r} at ({cam.x}, {cam.y}) lies in a wall")

    def views(self, robot: Pose2D) -> list[tuple[View, CameraSpec]]:
        """Every camera in the map frame with its config, the robot's first (at its true pose ``robot``)."""
        out = []
        rc = self.cfg.robot_camera
        if rc.enabled:
            out.append((robot_camera_view(rc, robot), rc))
        for cam in self.cfg.room_cameras:
            out.append((View(cam.x, cam.y, cam.z, math.radians(cam.yaw_deg), math.radians(cam.hfov_deg) / 2,
                             cam.range_min, cam.range_max), cam))
        return out

    def batch(self, robot: Pose2D, stamp: float) -> dict:
        """A detector batch (the JSON the external server would POST) at the robot's true pose, stamp [s epoch].

        A lying person is reported by the head position, theta pointing from the feet to the head.
        """
        cfg, rng = self.cfg, self.rng
        persons = self.world.persons
        views = self.views(robot)
        n = len(persons)
        prob, dist, visible = np.zeros(n), np.zeros(n), np.zeros(n)
        for view, cam in views:
            d, v = self.visibility.observe(view)
            p = detection_probability(d, v, cam, cfg)
            better = p > prob
            prob, dist, visible = np.where(better, p, prob), np.where(better, d, dist), np.where(better, v, visible)
        draw = rng.random((n, 4))  # detection, posture error, id switch, confidence jitter
        noise = rng.standard_normal((n, 3))
        self._aliases = {k: a for k, a in self._aliases.items() if a[1] > stamp}
        out = []
        for i, p in enumerate(persons):
            if draw[i, 0] >= prob[i]:
                continue
            sigma = cfg.position_noise + cfg.position_noise_per_m * dist[i]
            x, y = p.x + sigma * noise[i, 0], p.y + sigma * noise[i, 1]
            if p.posture == "lying":
                x += HEAD_FROM_CENTRE * math.cos(p.theta)
                y += HEAD_FROM_CENTRE * math.sin(p.theta)
            out.append({
                "id": self._reported_id(p.id, draw[i, 2] < cfg.id_switch_rate, stamp),
                "x": float(x),
                "y": float(y),
                "theta": wrap_angle(p.theta + math.radians(cfg.heading_noise_deg) * noise[i, 2]),
                "posture": SWAP[p.posture] if draw[i, 1] < cfg.posture_error_rate else p.posture,
                "confidence": round(0.5 + 0.45 * float(visible[i]) * (1.0 - 0.2 * draw[i, 3]), 3),
            })
        if views and rng.random() < cfg.false_positive_rate:
            phantom = self._phantom(views)
            if phantom is not None:
                out.append(phantom)
        return {"stamp": stamp, "frame": "map", "persons": out}

    def _reported_id(self, pid: str, switch: bool, stamp: float) -> str:
        """The id reported for true id ``pid``: a new one after a switch, held until re-identification."""
        if pid in self._aliases:
            return self._aliases[pid][0]
        if not switch:
            return pid
        self._switches += 1
        alias = f"{pid[:48]}~{self._switches}"
        self._aliases[pid] = (alias, stamp + self.cfg.id_switch_duration)
        return alias

    def _phantom(self, views: list[tuple[View, CameraSpec]]) -> dict | None:
        """A false detection at a plausible spot: in a camera's view, in front of the wall it looks at."""
        rng = self.rng
        view, _ = views[int(rng.integers(len(views)))]
        bearing = view.yaw + rng.uniform(-view.half_fov, view.half_fov)
        far = min(view.range_max, self.visibility.free_range(view, bearing) - PHANTOM_WALL_GAP)
        u, heading, posture, confidence = rng.random(4)
        if far <= view.range_min:
            return None
        r = view.range_min + u * (far - view.range_min)
        self._phantoms += 1
        return {
            "id": f"phantom-{self._phantoms}",
            "x": float(view.x + r * math.cos(bearing)),
            "y": float(view.y + r * math.sin(bearing)),
            "theta": wrap_angle(2.0 * math.pi * heading),
            "posture": "standing" if posture < 0.5 else "sitting",
            "confidence": round(0.35 + 0.25 * confidence, 3),
        }
