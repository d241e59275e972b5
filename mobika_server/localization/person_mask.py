"""Scan beams ending on a tracked person's body are not map evidence: left out (no return) before localization."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from ..messages import LaserScan, Pose2D

# the body each posture puts in the lidar plane, as a capsule: from the reported (x, y) along theta [m], radius [m]
# (standing: the legs; sitting: the torso to the lower legs ahead; lying: the head back to the feet)
BODY = {"standing": (0.0, 0.0, 0.35), "sitting": (0.0, 0.55, 0.35), "lying": (-1.75, 0.0, 0.35)}


class PersonMemory:
    """The persons to leave out: the detector's tracks, and each one it stopped reporting for ``hold`` [s] after it
    last saw them, at the place it saw them last.

    The camera sees ahead (90 deg), the lidar all around: a fallen resident behind the robot as it turns to drive
    home is no longer tracked, but their body is still in the scan; matched to the map, it pulled the pose away
    and the robot was lost beside them (issue 24)."""

    def __init__(self, hold: float) -> None:
        self.hold = hold  # [s]
        self._last: dict[str, dict] = {}  # person id -> their latest track

    def update(self, now: float, tracks: list[dict]) -> list[dict]:
        """The tracks at ``now`` [s, the tracker's clock] and the remembered ones seen within ``hold``."""
        for t in tracks:
            self._last[t["id"]] = t
        self._last = {k: t for k, t in self._last.items() if now - t["last_seen"] <= self.hold}
        return list(self._last.values())


class MaskedScan:
    """A scan and what masking it needs, masked on first call: the robot's pose and the persons are those of the
    moment it arrived, the beams are tested only if a consumer takes the scan (the EKF at its match rate, a
    relocalization search), so a standing robot's skipped scans cost nothing."""

    def __init__(
        self, scan: LaserScan, pose: Pose2D, persons: list[dict], on_map: Callable[[np.ndarray], np.ndarray] | None
    ) -> None:
        self.scan = scan
        self._inputs = (pose, persons, on_map)
        self._masked: LaserScan | None = None

    def __call__(self) -> LaserScan:
        if self._masked is None:
            self._masked = mask_persons(self.scan, *self._inputs)
        return self._masked


def mask_persons(
    scan: LaserScan, pose: Pose2D, persons: list[dict], on_map: Callable[[np.ndarray], np.ndarray] | None = None
) -> LaserScan:
    """``scan`` with +inf (no return) for the beams whose end lies on a tracked person's body (a capsule per
    posture, BODY), the robot at ``pose`` [map]; the same scan when no beam ends on anyone. With ``on_map`` ((N, 2)
    map points [m] -> True where on mapped structure) a beam ending on the map's walls is kept, however close to a
    person: the map, not the distance, tells the body from the wall beside it.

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
    if on_body.any() and on_map is not None:
        idx = np.nonzero(on_body)[0]
        on_body[idx[on_map(np.column_stack((ex[idx], ey[idx])))]] = False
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
