"""A log-odds occupancy grid that grows as scans arrive, ray-cast with costmap_2d's Bresenham lines."""

from __future__ import annotations

import math

import numpy as np

from ..mapping.costmap import bresenham_cells
from ..mapping.grid import UNKNOWN, OccupancyGrid
from ..messages import LaserScan

GROW = 5.0  # [m] margin added when the grid grows


def logit(p: float) -> float:
    return math.log(p / (1.0 - p))


class LogOddsGrid:
    """l(cell) = Σ log-odds of the beams' evidence: l_hit at a beam's end, l_miss on the cells it passed.

    Each scan updates a cell at most once (a hit wins over a miss), so dense scans do not dominate; values are
    clamped to ±l_max so the map can change its mind. Rows are y, columns x, row 0 at ``origin`` (bottom).

    A return marks the cell half a cell beyond it: with a surface at a uniform place inside its cell, the marked
    cell's near edge then lies on the surface on average (marking the return's own cell puts the edge half a cell
    in front, and range noise spills hits further into free space), so a localization matching against the map
    finds the pose the surfaces say; without it the EKF settled 5 cm off on a map built from the true poses.
    """

    def __init__(
        self, resolution: float = 0.05, p_hit: float = 0.7, p_miss: float = 0.4, l_max: float = 6.0,
        max_range: float = 15.0,
    ) -> None:
        self.resolution = float(resolution)
        self.l_hit, self.l_miss, self.l_max = logit(p_hit), logit(p_miss), float(l_max)
        self.max_range = float(max_range)  # [m] beams end here; farther returns only clear up to it
        self.origin = (0.0, 0.0)  # [m] lower-left corner of cell (0, 0)
        self.logodds = np.zeros((0, 0))
        self.seen = np.zeros((0, 0), dtype=bool)
        self._delta = np.zeros(0)
        self.scans = 0

    def _ensure(self, x0: float, y0: float, x1: float, y1: float) -> None:
        """Grow the arrays (by GROW [m] margins) so the box [x0, x1] × [y0, y1] [m] lies on the grid."""
        res = self.resolution
        h, w = self.logodds.shape
        if h and w:
            ox, oy = self.origin
            if x0 >= ox and y0 >= oy and x1 < ox + w * res and y1 < oy + h * res:
                return
            x0, y0 = min(x0, ox), min(y0, oy)
            x1, y1 = max(x1, ox + w * res), max(y1, oy + h * res)
        nox = math.floor((x0 - GROW) / res) * res
        noy = math.floor((y0 - GROW) / res) * res
        nw = math.ceil((x1 + GROW - nox) / res)
        nh = math.ceil((y1 + GROW - noy) / res)
        lo, seen = np.zeros((nh, nw)), np.zeros((nh, nw), dtype=bool)
        if h and w:
            c0 = round((self.origin[0] - nox) / res)
            r0 = round((self.origin[1] - noy) / res)
            lo[r0 : r0 + h, c0 : c0 + w] = self.logodds
            seen[r0 : r0 + h, c0 : c0 + w] = self.seen
        self.logodds, self.seen, self.origin = lo, seen, (nox, noy)
        self._delta = np.zeros(nh * nw)  # per-scan evidence scratch, zero between scans

    def integrate(self, pose: np.ndarray, scan: LaserScan) -> None:
        """Add one scan taken at robot pose (x, y, θ) [map]: misses along each beam, a hit at each return."""
        m = scan.mount
        c, s = math.cos(pose[2]), math.sin(pose[2])
        sx, sy = pose[0] + c * m.x - s * m.y, pose[1] + s * m.x + c * m.y
        r = np.asarray(scan.ranges, dtype=float)
        with np.errstate(invalid="ignore"):
            ok = np.isfinite(r) & (r >= scan.range_min)
        if not ok.any():
            return
        hit = r[ok] <= min(self.max_range, scan.range_max)
        dist = np.where(hit, r[ok] + 0.5 * self.resolution, np.minimum(r[ok], self.max_range))
        a = scan.angles()[ok] + pose[2] + m.yaw
        ex, ey = sx + dist * np.cos(a), sy + dist * np.sin(a)
        self._ensure(min(sx, ex.min()), min(sy, ey.min()), max(sx, ex.max()), max(sy, ey.max()))
        res, (ox, oy) = self.resolution, self.origin
        w = self.logodds.shape[1]
        cols = np.floor((ex - ox) / res).astype(np.int64)
        rows = np.floor((ey - oy) / res).astype(np.int64)
        col0, row0 = math.floor((sx - ox) / res), math.floor((sy - oy) / res)
        rr, cc = bresenham_cells(col0, row0, cols, rows, int(self.max_range / res) + 2)
        passed = rr * w + cc
        ends = rows[hit] * w + cols[hit]
        # once per cell and scan, a hit over a miss, without sorting: a fancy-indexed write with repeated indices
        # stores one value per cell, and the delta cells are written misses first, hits last
        touched = np.concatenate((passed, ends))
        delta, flat, seen = self._delta, self.logodds.reshape(-1), self.seen.reshape(-1)
        delta[passed] = self.l_miss
        delta[ends] = self.l_hit
        flat[touched] = np.clip(flat[touched] + delta[touched], -self.l_max, self.l_max)
        seen[touched] = True
        delta[touched] = 0.0
        self.scans += 1

    def occupancy(self) -> OccupancyGrid:
        """The map as ROS occupancy values: round(100 p) where observed, -1 where never seen."""
        p = 1.0 / (1.0 + np.exp(-self.logodds))
        data = np.where(self.seen, np.rint(100.0 * p), UNKNOWN).astype(np.int8)
        return OccupancyGrid(data, self.resolution, (self.origin[0], self.origin[1], 0.0))
