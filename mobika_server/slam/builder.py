"""Offline map building: run the graph SLAM over a recording, optimise, ray-cast the grid from the final poses."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..mapping.grid import OccupancyGrid
from ..messages import LaserScan
from .config import SlamConfig
from .mapper import GraphSlam, MapperStats
from .occupancy import LogOddsGrid
from .pipelined import PipelinedSlam

Progress = Callable[[str, int, int], None]  # (stage, done, total)


@dataclass(frozen=True, slots=True)
class BuildResult:
    grid: OccupancyGrid
    trajectory: np.ndarray  # (N, 3) [map] pose of every scan
    stats: MapperStats
    seconds: float  # [s] wall time of the build
    loop_edges: int


def _no_progress(stage: str, done: int, total: int) -> None:
    return None


def rasterise(
    poses: np.ndarray, scans: Sequence[LaserScan], cfg: SlamConfig, progress: Progress = _no_progress
) -> OccupancyGrid:
    """The log-odds occupancy grid of ``scans`` ray-cast from ``poses`` (N, 3) [map]."""
    grid = LogOddsGrid(cfg.resolution, cfg.p_hit, cfg.p_miss, max_range=min(cfg.map_range, cfg.max_range))
    for k, (pose, scan) in enumerate(zip(poses, scans, strict=True)):
        grid.integrate(pose, scan)
        progress("grid", k + 1, len(scans))
    return grid.occupancy()


def build_map(
    odometry: np.ndarray, scans: Sequence[LaserScan], cfg: SlamConfig | None = None,
    progress: Progress = _no_progress, start: np.ndarray | None = None,
) -> BuildResult:
    """Map ``scans`` taken at wheel-odometry poses ``odometry`` (N, 3) [odom]: SLAM, final optimisation, grid.
    ``start`` is the first scan's pose in the map to build (default the origin)."""
    cfg = cfg or SlamConfig()
    t0 = time.perf_counter()
    slam = PipelinedSlam(cfg, start) if cfg.loop_closure and cfg.loop_workers else GraphSlam(cfg, start)
    try:
        for k, (odom, scan) in enumerate(zip(odometry, scans, strict=True)):
            slam.update(odom, scan)
            progress("scan matching", k + 1, len(scans))
        if isinstance(slam, PipelinedSlam):
            slam.finish()
    finally:
        if isinstance(slam, PipelinedSlam):
            slam.close()
    if cfg.loop_closure and slam.graph.loop_edges:
        slam.optimise()
    poses = slam.trajectory()
    grid = rasterise(poses, scans, cfg, progress)
    return BuildResult(grid, poses, slam.stats, time.perf_counter() - t0, slam.graph.loop_edges)
