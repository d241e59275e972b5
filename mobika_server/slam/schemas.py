"""JSON schemas and codecs of recorded messages: foxglove.LaserScan and foxglove.PoseInFrame, plus range/twist keys."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..messages import LaserScan, MountPose, Odometry, Pose2D, Twist

_TIME = {
    "type": "object", "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0}},
}
_VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
_QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
_POSE = {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT}}

LASER_SCAN_SCHEMA: dict[str, Any] = {
    "title": "foxglove.LaserScan",
    "description": "A single scan from a planar laser range-finder (ranges beyond range_max: no return)",
    "type": "object",
    "properties": {
        "timestamp": _TIME, "frame_id": {"type": "string"}, "pose": _POSE,
        "start_angle": {"type": "number"}, "end_angle": {"type": "number"},
        "ranges": {"type": "array", "items": {"type": "number"}},
        "intensities": {"type": "array", "items": {"type": "number"}},
        "range_min": {"type": "number"}, "range_max": {"type": "number"},
    },
}
POSE_IN_FRAME_SCHEMA: dict[str, Any] = {
    "title": "foxglove.PoseInFrame",
    "description": "Wheel odometry: pose of base_link in the odom frame, with its velocity in twist",
    "type": "object",
    "properties": {
        "timestamp": _TIME, "frame_id": {"type": "string"}, "pose": _POSE,
        "twist": {"type": "object", "properties": {"linear": {"type": "number"}, "angular": {"type": "number"}}},
    },
}


class DecodeError(ValueError):
    """A recorded message does not follow its schema."""


def _time(stamp: float) -> dict[str, int]:
    ns = max(0, round(stamp * 1e9))
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _stamp(t: dict[str, Any]) -> float:
    return float(t["sec"]) + float(t["nsec"]) * 1e-9


def _pose(x: float, y: float, z: float, yaw: float) -> dict[str, Any]:
    return {
        "position": {"x": x, "y": y, "z": z},
        "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2.0), "w": math.cos(yaw / 2.0)},
    }


def _yaw(q: dict[str, Any]) -> float:
    return 2.0 * math.atan2(float(q["z"]), float(q["w"]))


def encode_scan(scan: LaserScan, frame_id: str = "base_link") -> dict[str, Any]:
    """A LaserScan as foxglove.LaserScan in ``frame_id`` (the mount is the pose); +inf (no return) is written
    as range_max + 1 and NaN (invalid) as 0, since JSON has neither and viewers drop values outside the range."""
    r = np.asarray(scan.ranges, dtype=float)
    out = np.where(np.isnan(r), 0.0, np.where(np.isinf(r), scan.range_max + 1.0, r))
    m = scan.mount
    return {
        "timestamp": _time(scan.stamp), "frame_id": frame_id, "pose": _pose(m.x, m.y, m.z, m.yaw),
        "start_angle": scan.angle_min, "end_angle": scan.angle_max, "ranges": [round(float(v), 4) for v in out],
        "intensities": [], "range_min": scan.range_min, "range_max": scan.range_max,
    }


def decode_scan(msg: dict[str, Any]) -> LaserScan:
    try:
        ranges = np.asarray(msg["ranges"], dtype=float)
        rmin, rmax = float(msg["range_min"]), float(msg["range_max"])
        a0, a1 = float(msg["start_angle"]), float(msg["end_angle"])
        pos, q = msg["pose"]["position"], msg["pose"]["orientation"]
        mount = MountPose(float(pos["x"]), float(pos["y"]), float(pos["z"]), yaw=_yaw(q))
        stamp = _stamp(msg["timestamp"])
    except (KeyError, TypeError, ValueError) as err:
        raise DecodeError(f"laser scan: {err!r}") from err
    if ranges.ndim != 1 or len(ranges) < 2 or not np.isfinite(ranges).all():
        raise DecodeError("laser scan: ranges must be at least two finite numbers")
    ranges = np.where(ranges > rmax, np.inf, np.where(ranges < rmin, np.nan, ranges))
    return LaserScan(stamp, a0, (a1 - a0) / (len(ranges) - 1), rmin, rmax, ranges, mount)


def encode_odometry(odom: Odometry) -> dict[str, Any]:
    p = odom.pose
    return {
        "timestamp": _time(odom.stamp), "frame_id": "odom", "pose": _pose(p.x, p.y, 0.0, p.theta),
        "twist": {"linear": odom.twist.linear, "angular": odom.twist.angular},
    }


def decode_odometry(msg: dict[str, Any]) -> Odometry:
    try:
        pos = msg["pose"]["position"]
        tw = msg.get("twist") or {}
        pose = Pose2D(float(pos["x"]), float(pos["y"]), _yaw(msg["pose"]["orientation"]))
        twist = Twist(float(tw.get("linear", 0.0)), float(tw.get("angular", 0.0)))
        return Odometry(_stamp(msg["timestamp"]), pose, twist)
    except (KeyError, TypeError, ValueError, AttributeError) as err:
        raise DecodeError(f"odometry: {err!r}") from err
