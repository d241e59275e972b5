"""Local maps for scan matching: keyframe points rasterised into a grid, its likelihood field and a matcher."""

from __future__ import annotations

import math

import numpy as np

from ..localization.likelihood_field import LikelihoodField
from ..localization.scan_matcher import ScanMatcher, ScanMatcherConfig
from ..mapping.grid import FREE, OCCUPIED, OccupancyGrid
from .se2 import transform_points


def points_grid(points: np.ndarray, resolution: float, margin: float) -> OccupancyGrid:
    """An occupancy grid with the cells holding ``points`` (N, 2) [map] occupied, the rest free."""
    lo = np.floor((points.min(axis=0) - margin) / resolution) * resolution
    hi = points.max(axis=0) + margin
    w, h = (math.ceil(v) for v in (hi - lo) / resolution)
    data = np.full((h, w), FREE, dtype=np.int8)
    cols = np.floor((points[:, 0] - lo[0]) / resolution).astype(np.intp)
    rows = np.floor((points[:, 1] - lo[1]) / resolution).astype(np.intp)
    data[np.clip(rows, 0, h - 1), np.clip(cols, 0, w - 1)] = OCCUPIED
    return OccupancyGrid(data, resolution, (float(lo[0]), float(lo[1]), 0.0))


def local_matcher(
    poses: np.ndarray, clouds: list[np.ndarray], resolution: float, cfg: ScanMatcherConfig,
    centre: np.ndarray | None = None, radius: float = 10.0,
) -> tuple[ScanMatcher, np.ndarray]:
    """A scan matcher (and the map points it uses) against the points of keyframes at ``poses`` (K, 3) [map] with base_link ``clouds``, only
    those within ``radius`` [m] (box half-side) of ``centre`` (x, y) [map] if given (a smaller grid, a faster distance transform)."""
    pts = np.vstack([transform_points(p, c) for p, c in zip(poses, clouds, strict=True)])
    if centre is not None:
        near = np.max(np.abs(pts - centre), axis=1) <= radius
        pts = pts[near] if np.count_nonzero(near) >= 10 else pts
    grid = points_grid(pts, resolution, cfg.max_dist + cfg.search_xy + 1.0)
    return ScanMatcher(LikelihoodField(grid, cfg.max_dist), cfg), pts
