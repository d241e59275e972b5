"""Typed messages passed between devices, algorithms and the API (SI units, REP-103/105 frames)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .geometry import rotation_rpy


@dataclass(frozen=True, slots=True)
class Pose2D:
    """A planar pose: x [m], y [m], theta [rad] (yaw, CCW from +x)."""

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0

    def as_tuple(self) -> tuple[float, float, float]:
        return (self.x, self.y, self.theta)


@dataclass(frozen=True, slots=True)
class Twist:
    """A planar velocity in base_link: linear [m/s] along +x, angular [rad/s] about +z."""

    linear: float = 0.0
    angular: float = 0.0


@dataclass(frozen=True, slots=True)
class MountPose:
    """Pose of a sensor frame in base_link: x, y, z [m]; roll, pitch, yaw [rad] (pitch > 0 looks down)."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0

    def rotation(self) -> np.ndarray:
        return rotation_rpy(self.roll, self.pitch, self.yaw)

    def translation(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z])


@dataclass(frozen=True, slots=True)
class Odometry:
    """Wheel odometry: pose of base_link in the odom frame and its velocity; stamp [s, monotonic/sim]."""

    stamp: float
    pose: Pose2D
    twist: Twist


@dataclass(frozen=True, slots=True)
class LaserScan:
    """A 2D scan in the laser frame (sensor_msgs/LaserScan semantics; +inf = no return, nan = invalid).

    ranges[i] is measured at angle_min + i * angle_increment [rad], CCW positive (REP-103).
    """

    stamp: float
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    ranges: np.ndarray
    mount: MountPose = field(default_factory=MountPose)
    scan_time: float = 0.1
    frame_id: str = "laser"

    @property
    def angle_max(self) -> float:
        return self.angle_min + (len(self.ranges) - 1) * self.angle_increment

    def angles(self) -> np.ndarray:
        return self.angle_min + self.angle_increment * np.arange(len(self.ranges))

    def points_base(self) -> np.ndarray:
        """Valid returns as an (N, 2) array of x, y [m] in base_link."""
        r = self.ranges
        ok = np.isfinite(r) & (r >= self.range_min) & (r <= self.range_max)
        a = self.angles()[ok] + self.mount.yaw
        return np.column_stack((self.mount.x + r[ok] * np.cos(a), self.mount.y + r[ok] * np.sin(a)))


@dataclass(frozen=True, slots=True)
class CameraIntrinsics:
    """Pinhole intrinsics of a depth image: size [px], focal lengths and principal point [px]."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_fov(cls, width: int, height: int, hfov: float, vfov: float) -> CameraIntrinsics:
        """Intrinsics from image size [px] and horizontal/vertical field of view [rad]."""
        fx = (width / 2.0) / math.tan(hfov / 2.0)
        fy = (height / 2.0) / math.tan(vfov / 2.0)
        return cls(width, height, fx, fy, (width - 1) / 2.0, (height - 1) / 2.0)


@dataclass(frozen=True, slots=True)
class DepthFrame:
    """A depth image along the optical axis [m] (0 = no data), optical frame z forward, x right, y down."""

    stamp: float
    depth: np.ndarray
    intrinsics: CameraIntrinsics
    mount: MountPose

    def points_optical(self) -> np.ndarray:
        """Valid pixels back-projected to an (N, 3) array in the optical frame [m]."""
        k = self.intrinsics
        v, u = np.nonzero(self.depth > 0.0)
        z = self.depth[v, u].astype(np.float64)
        return np.column_stack(((u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z))

    def to_point_cloud(self) -> PointCloud:
        """The frame as a point cloud in base_link (camera mount pose applied)."""
        p_opt = self.points_optical()
        # optical (x right, y down, z forward) -> camera body (x forward, y left, z up)
        opt_to_body = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
        p_body = p_opt @ (self.mount.rotation() @ opt_to_body).T + self.mount.translation()
        return PointCloud(self.stamp, p_body)


@dataclass(frozen=True, slots=True)
class PointCloud:
    """An (N, 3) array of points x, y, z [m] in base_link."""

    stamp: float
    points: np.ndarray
    frame_id: str = "base_link"


@dataclass(frozen=True, slots=True)
class AxisState:
    """The tablet axis: height of the tablet carriage [m] above its lower limit reference (None = unknown)."""

    stamp: float
    height: float | None
    target: float | None
    homed: bool
    moving: bool
    lower_limit: bool
    upper_limit: bool
    fault: str | None = None


@dataclass(frozen=True, slots=True)
class BumperState:
    """The bumper contact switch; ``pressed`` None = unknown (the link to it failed or it was not read yet)."""

    stamp: float
    pressed: bool | None


@dataclass(frozen=True, slots=True)
class BatteryState:
    """The traction battery: voltage [V], current [A] (> 0 discharging), state of charge [0..1]."""

    stamp: float
    voltage: float
    current: float
    percentage: float
    charging: bool = False
