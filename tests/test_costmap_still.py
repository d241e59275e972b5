"""A standing robot with no task integrates scans at [costmap] still_update_rate; moving (1 cm, 0.01 rad since the
last integration) or busy, every scan."""

from __future__ import annotations

import math

import numpy as np

from mobika_server.mapping.costmap import CostmapConfig
from mobika_server.mapping.grid import OccupancyGrid
from mobika_server.messages import LaserScan, Pose2D
from mobika_server.navigation.perception import CostmapUpdater

HOME = Pose2D(0.0, 0.0, 0.0)


def room(rate: float = 2.0) -> CostmapUpdater:
    grid = OccupancyGrid(np.zeros((160, 160), dtype=np.int8), 0.05, (-4.0, -4.0, 0.0))
    return CostmapUpdater(grid, 0.25, CostmapConfig(still_update_rate=rate))


def scan(stamp: float, wall: float = 2.0) -> LaserScan:
    """360 beams, every one hitting at ``wall`` [m]."""
    return LaserScan(stamp, -math.pi, 2 * math.pi / 360, 0.05, 10.0, np.full(360, wall))


def integrated(updater: CostmapUpdater, seconds: float, busy: bool, pose=lambda t: HOME) -> int:
    """Scans at 10 Hz for ``seconds``: how many the costmap took."""
    for k in range(int(round(seconds * 10))):
        t = k / 10
        updater.update(pose(t), scan(t), None, busy)
    return updater.updates


def test_a_standing_idle_robot_integrates_scans_at_the_still_rate():
    assert integrated(room(2.0), 10.0, busy=False) == 20
    assert integrated(room(5.0), 10.0, busy=False) == 50


def test_a_busy_or_moving_robot_integrates_every_scan():
    assert integrated(room(), 10.0, busy=True) == 100
    assert integrated(room(), 10.0, busy=False, pose=lambda t: Pose2D(0.2 * t, 0.0, 0.0)) == 100
    assert integrated(room(), 10.0, busy=False, pose=lambda t: Pose2D(0.0, 0.0, 0.2 * t)) == 100


def test_what_a_standing_robot_sees_appears_within_the_still_period():
    """An obstacle that appears in front of a standing robot is marked by the next integration (0.5 s at 2 Hz)."""
    updater = room(2.0)
    for k in range(10):
        updater.update(HOME, scan(k / 10), None, False)
    cell = updater.costmap.global_costmap()
    before = cell.data[cell.data.shape[0] // 2, cell.data.shape[1] // 2 + 20]  # 1 m ahead
    marked = []
    for k in range(10, 20):
        updater.update(HOME, scan(k / 10, wall=1.0), None, False)
        grid = updater.costmap.global_costmap().data
        marked.append(int(grid[grid.shape[0] // 2, grid.shape[1] // 2 + 20]))
    assert before < 253
    assert marked[-1] >= 253 and marked.index(next(m for m in marked if m >= 253)) <= 5, marked
