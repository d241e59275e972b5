"""Localization for the runtime: the EKF's relocalizer with its global searches in a worker thread."""

from __future__ import annotations

import asyncio
import logging
from typing import Any

from ..mapping.grid import OccupancyGrid
from ..messages import LaserScan, Odometry, Twist
from .ekf import EkfLocalizer
from .global_search import GlobalSearch
from .relocalization import Relocalizer, SearchResult

log = logging.getLogger(__name__)


class RelocalizationService:
    """Steps the :class:`Relocalizer` from the control loop; runs its searches with asyncio.to_thread."""

    def __init__(self, ekf: EkfLocalizer, grid: OccupancyGrid) -> None:
        cfg = ekf.cfg.relocalization
        self.relocalizer = Relocalizer(ekf, GlobalSearch(grid, ekf.field, cfg.search), cfg)
        self._future: asyncio.Future[SearchResult] | None = None
        self._future_generation = 0
        self._generation = 0  # bumped by reset: a search started before it is ignored

    def update(self, t: float, odom: Odometry | None, new_scan: LaserScan | None) -> None:
        """Feed a new scan (or None), collect a finished search, start one when due (never blocking)."""
        r = self.relocalizer
        if new_scan is not None:
            r.add_scan(new_scan)
        fut = self._future
        if fut is not None:
            if not fut.done():
                return
            self._future = None
            if self._future_generation == self._generation:
                try:
                    r.finish(t, fut.result())
                except Exception as err:  # noqa: BLE001 - a failed search is reported, the loop goes on
                    log.error("global relocalization search failed: %s", err)
                    r.status.state, r.status.message = "idle", f"search failed: {type(err).__name__}: {err}"
        job = r.step(t, odom)
        if job is not None:
            self._future = asyncio.ensure_future(asyncio.to_thread(job.run))
            self._future_generation = self._generation

    def turn(self, odom: Odometry | None, idle: bool) -> Twist | None:
        """The relocalizer's turn in place when the robot is idle (no task, teleop or e-stop); else None."""
        if not idle:
            self.relocalizer.cancel_turn()
            return None
        return self.relocalizer.turn_command(odom)

    def reset(self) -> None:
        """The pose was declared: drop the search in progress."""
        self._generation += 1
        self.relocalizer.reset()

    def status(self) -> dict[str, Any]:
        s = self.relocalizer.status
        return {
            "state": s.state, "message": s.message, "fits_map": s.fits_map, "attempts": s.attempts,
            "searches": s.searches, "relocalized": s.relocalized, "last_search_s": s.last_search_s,
            "candidates": s.candidates,
        }
