"""Online mapping while driving: the graph SLAM fed scan by scan and a live log-odds grid of what it has seen."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..mapping.grid import OccupancyGrid
from ..messages import LaserScan
from .config import SlamConfig
from .mapper import GraphSlam
from .occupancy import LogOddsGrid


@dataclass(frozen=True, slots=True)
class OnlineStatus:
    scans: int
    keyframes: int
    loop_closures: int
    pose: tuple[float, float, float]  # [map being built]
    version: int  # changes whenever the live grid changed


class OnlineMapper:
    """``update(odom, scan)`` per scan (skipping scans is fine); the grid is re-cast from the optimised poses after
    each loop closure, otherwise each scan is added at its matched pose. ``update`` runs in a worker thread while
    the event loop reads :meth:`grid` and :meth:`status`: they only read snapshots replaced whole after each scan."""

    def __init__(self, cfg: SlamConfig | None = None) -> None:
        self.cfg = cfg or SlamConfig()
        self.slam = GraphSlam(self.cfg)
        self.scans: list[LaserScan] = []
        self.odometry: list[np.ndarray] = []
        self._grid = self._new_grid()
        self._optimisations = 0
        self.version = 0
        self._snapshot: OccupancyGrid | None = None
        self._status = OnlineStatus(0, 0, 0, (0.0, 0.0, 0.0), 0)

    def _new_grid(self) -> LogOddsGrid:
        c = self.cfg
        return LogOddsGrid(c.resolution, c.p_hit, c.p_miss, max_range=min(c.map_range, c.max_range))

    def update(self, odom: np.ndarray, scan: LaserScan) -> OnlineStatus:
        """Match and integrate one scan taken at wheel-odometry pose ``odom`` (x, y, θ) [odom]."""
        pose = self.slam.update(odom, scan)
        self.scans.append(scan)
        self.odometry.append(np.asarray(odom, dtype=float))
        if self.slam.stats.optimisations != self._optimisations:
            self._optimisations = self.slam.stats.optimisations
            self._grid = self._new_grid()
            for p, s in zip(self.slam.trajectory(), self.scans, strict=True):
                self._grid.integrate(p, s)
        else:
            self._grid.integrate(pose, scan)
        self.version += 1
        st = self.slam.stats
        self._snapshot = self._grid.occupancy() if self._grid.scans else None
        self._status = OnlineStatus(st.scans, st.keyframes, st.loop_closures, tuple(float(v) for v in pose), self.version)
        return self._status

    def status(self) -> OnlineStatus:
        return self._status

    def grid(self) -> OccupancyGrid | None:
        return self._snapshot
