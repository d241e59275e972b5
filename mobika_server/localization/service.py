"""Localization for the runtime: scan corrections and the relocalizer's global searches in worker threads."""

from __future__ import annotations

import asyncio
import logging
import math
from collections.abc import Callable
from typing import Any

from ..clock import in_lockstep
from ..mapping.grid import OccupancyGrid
from ..messages import LaserScan, Odometry, Twist
from .ekf import EkfLocalizer, MatchJob, Measurement
from .global_search import GlobalSearch
from .relocalization import Relocalizer, SearchResult

log = logging.getLogger(__name__)


class CorrectionService:
    """Runs the EKF's scan corrections with their measurement (scan match, map consistency) off the event loop.

    ``prepare`` and ``apply`` (a few matrix products) run on the loop, ``measure`` (up to tens of ms) in a worker
    thread; its result is applied on the loop as soon as it is done. One measurement is in flight at a time; a scan
    arriving meanwhile waits as the next one (a newer scan replaces it). In lockstep runs the whole correction runs
    inline in the control step, exactly as ``EkfLocalizer.correct``, so virtual-time runs stay deterministic.
    """

    def __init__(self, ekf: EkfLocalizer) -> None:
        self.ekf = ekf
        self._busy = False
        self._next: tuple[LaserScan, Callable[[], LaserScan] | None] | None = None

    def offer(self, scan: LaserScan, masked: Callable[[], LaserScan] | None = None) -> None:
        """Correct with a new scan (matched at its stamp): now in lockstep, else when no measurement is running.
        ``masked``: the scan to match instead, made only if the EKF's rate takes this one."""
        if in_lockstep():
            self.ekf.correct(scan, scan.stamp, masked)
            return
        self._next = (scan, masked)
        if not self._busy:
            self._start()

    def _start(self) -> None:
        offered, self._next = self._next, None
        job = self.ekf.prepare(offered[0], offered[0].stamp, offered[1]) if offered is not None else None
        if job is None:
            return
        self._busy = True
        fut = asyncio.ensure_future(asyncio.to_thread(job.measure))
        fut.add_done_callback(lambda f: self._finish(job, f))

    def _finish(self, job: MatchJob, fut: asyncio.Future[Measurement]) -> None:
        self._busy = False
        if fut.cancelled():
            return
        try:
            self.ekf.apply(job, fut.result())
        except Exception as err:  # noqa: BLE001 - a failed correction is logged, the loop goes on
            log.error("scan correction failed: %s: %s", type(err).__name__, err)
        self._start()


class RelocalizationService:
    """Steps the :class:`Relocalizer` from the control loop; runs its searches with asyncio.to_thread (inline in
    lockstep runs)."""

    def __init__(self, ekf: EkfLocalizer, grid: OccupancyGrid) -> None:
        cfg = ekf.cfg.relocalization
        self.relocalizer = Relocalizer(ekf, GlobalSearch(grid, ekf.field, cfg.search), cfg)
        self._future: asyncio.Future[SearchResult] | None = None
        self._future_generation = 0
        self._generation = 0  # bumped by reset: a search started before it is ignored

    def update(
        self, t: float, odom: Odometry | None, new_scan: LaserScan | None, masked: Callable[[], LaserScan] | None = None
    ) -> None:
        """Feed a new scan (or None; ``masked``: the one to search with, made only if a search takes it), collect
        a finished search, start one when due (never blocking)."""
        r = self.relocalizer
        if new_scan is not None:
            r.add_scan(new_scan, masked)
        fut = self._future
        if fut is not None:
            if not fut.done():
                return
            self._future = None
            if self._future_generation == self._generation:
                self._finish(t, fut.result)
        job = r.step(t, odom)
        if job is None:
            return
        if in_lockstep():  # inline: a worker's result would be collected at a wall-clock moment
            self._finish(t, job.run)
            return
        self._future = asyncio.ensure_future(asyncio.to_thread(job.run))
        self._future_generation = self._generation

    def _finish(self, t: float, result: Callable[[], SearchResult]) -> None:
        r = self.relocalizer
        try:
            r.finish(t, result())
        except Exception as err:  # noqa: BLE001 - a failed search is reported, the loop goes on
            log.error("global relocalization search failed: %s", err)
            r.status.state, r.status.message = "idle", f"search failed: {type(err).__name__}: {err}"

    def turn(self, odom: Odometry | None, idle: bool) -> Twist | None:
        """The relocalizer's turn in place when the robot is idle (no task, teleop or e-stop); else None."""
        if not idle:
            self.relocalizer.cancel_turn()
            return None
        return self.relocalizer.turn_command(odom)

    def reset(self, check: bool = False, stamp: float = -math.inf) -> None:
        """The pose was declared: drop the search in progress; with ``check``, check it against the whole map with
        the scans stamped from ``stamp`` [s] on."""
        self._generation += 1
        self.relocalizer.reset(check, stamp)

    def status(self) -> dict[str, Any]:
        s = self.relocalizer.status
        return {
            "state": s.state, "message": s.message, "fits_map": s.fits_map, "attempts": s.attempts,
            "searches": s.searches, "relocalized": s.relocalized, "last_search_s": s.last_search_s,
            "candidates": s.candidates, "declared": s.declared,
        }
