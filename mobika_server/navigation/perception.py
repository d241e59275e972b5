"""Keeps the layered costmap current: lidar scans and the depth camera's virtual scan, at the lidar's rate."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..mapping.costmap import CostmapConfig, LayeredCostmap
from ..mapping.costmap_grid import Costmap
from ..mapping.grid import OccupancyGrid
from ..geometry import wrap_angle
from ..messages import DepthFrame, LaserScan, Pose2D
from ..perception.virtual_scan import pointcloud_to_laserscan

STILL_DISTANCE = 0.01  # [m] travel since the last integration below which the robot stands
STILL_ANGLE = 0.01  # [rad] turn since the last integration below which the robot stands


class CostmapUpdater:
    """Feeds each new scan (and each new depth frame, as a virtual scan) into the costmap once."""

    def __init__(self, grid: OccupancyGrid, inscribed_radius: float, cfg: CostmapConfig) -> None:
        self.cfg = cfg
        self.costmap = LayeredCostmap(grid, inscribed_radius, cfg)
        self._scan: LaserScan | None = None
        self._depth: DepthFrame | None = None
        self.virtual_scan: LaserScan | None = None
        self.updates = 0
        self._pose: Pose2D | None = None  # where the last integration was made
        self._integrated_at = -math.inf  # [s] the newest stamp integrated then

    def _standing(self, pose: Pose2D) -> bool:
        p = self._pose
        return p is not None and math.hypot(pose.x - p.x, pose.y - p.y) < STILL_DISTANCE and abs(
            wrap_angle(pose.theta - p.theta)) < STILL_ANGLE

    def update(self, pose: Pose2D, scan: LaserScan | None, depth: DepthFrame | None, busy: bool = True) -> bool:
        """Integrate what is new since the last call; True if the costmap changed.

        Not ``busy`` (no task, no teleop) and standing where the last integration was made, new sensor data is
        integrated at most [costmap] still_update_rate times per second of its stamps: a standing robot's scans
        differ only by their noise and nothing drives on the costmap. Moving or busy, every new scan and frame is.
        """
        new_scan = scan if scan is not None and scan is not self._scan else None
        new_depth = depth if depth is not None and depth is not self._depth else None
        if new_scan is None and new_depth is None:
            return False
        stamp = max(m.stamp for m in (new_scan, new_depth) if m is not None)
        if not busy and self._standing(pose) and stamp - self._integrated_at < 0.95 / self.cfg.still_update_rate:
            return False
        self._pose, self._integrated_at = pose, stamp
        self._scan = scan
        self._depth = depth
        vscan = None
        if new_depth is not None:
            cloud = new_depth.to_point_cloud()
            vscan = pointcloud_to_laserscan(cloud.points, self.cfg.virtual_scan, new_depth.stamp)
            self.virtual_scan = vscan
        self.costmap.update(pose, new_scan, vscan)
        self.updates += 1
        return True

    def global_costmap(self) -> Costmap:
        return self.costmap.global_costmap()

    def global_snapshot(self) -> Callable[[], Costmap]:
        return self.costmap.global_snapshot()

    def view_blockers(self) -> np.ndarray:
        """What may block the view of a person (see LayeredCostmap.view_blockers)."""
        return self.costmap.view_blockers()

    def view_walls(self) -> np.ndarray:
        """The static map's obstacles (see LayeredCostmap.view_walls)."""
        return self.costmap.view_walls()

    def local_costmap(self, pose: Pose2D) -> Costmap:
        return self.costmap.local_costmap(pose)
