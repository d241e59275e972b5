"""Navigation for the runtime: costmaps, the planner in a worker thread, and navigate behaviours for tasks."""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from ..clock import in_lockstep
from ..mapping.costmap_grid import INSCRIBED, Costmap
from ..mapping.grid import OccupancyGrid
from ..messages import Pose2D, Twist
from ..planning.controller import Controller, ControllerConfig, ProgressChecker
from ..planning.global_planner import Path, PlannerConfig, plan
from .config import NavigationConfig
from .navigate import NavContext, NavigateBehaviour
from .perception import CostmapUpdater

Keepout = Sequence[tuple[float, float, float, float]]  # discs (x, y, hard, soft) [m] around persons, see below


def with_keepout(costmap: Costmap, keepout: Keepout) -> Costmap:
    """A copy of ``costmap`` with a social cost around each person (x, y): cells whose centre lies within ``hard``
    are inscribed (no plan enters), from there the cost falls linearly from 252 to 0 at ``soft`` (plans keep clear
    of persons where there is room, and a plan starting beside a person leads away from them)."""
    data = costmap.data.copy()
    res, (ox, oy) = costmap.resolution, costmap.origin
    for x, y, hard, soft in keepout:
        r0, c0 = (int(v) for v in costmap.world_to_cell(x - soft, y - soft))
        r1, c1 = (int(v) + 1 for v in costmap.world_to_cell(x + soft, y + soft))
        r0, c0, r1, c1 = max(r0, 0), max(c0, 0), min(r1, costmap.height), min(c1, costmap.width)
        if r0 >= r1 or c0 >= c1:
            continue
        rows, cols = np.mgrid[r0:r1, c0:c1]
        d = np.hypot(ox + (cols + 0.5) * res - x, oy + (rows + 0.5) * res - y)
        ramp = np.clip((soft - d) / max(soft - hard, 1e-9), 0.0, 1.0) * (INSCRIBED - 1)
        social = np.where(d < hard, INSCRIBED, np.floor(ramp)).astype(np.uint8)
        window = data[r0:r1, c0:c1]
        np.copyto(window, np.maximum(window, social), where=window < INSCRIBED)
    return Costmap(data, res, costmap.origin)


class NavigationService:
    """Owns the costmaps and plans; hands each navigate task a behaviour with its own controller."""

    def __init__(
        self,
        grid: OccupancyGrid,
        radius: float,
        costmap: CostmapUpdater,
        nav: NavigationConfig,
        planner: PlannerConfig,
        controller: ControllerConfig,
        notify: Callable[[dict[str, Any]], None] = lambda _event: None,
    ) -> None:
        self.notify = notify
        self.grid, self.radius, self.costmap = grid, radius, costmap
        self.nav_cfg, self.planner_cfg = nav, planner
        # the controller's cost-based slowdown must invert the costmap's own inflation
        self.controller_cfg = controller.model_copy(
            update={"inflation_cost_scaling_factor": costmap.cfg.cost_scaling_factor, "inscribed_radius": radius}
        )
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="planner")
        self.last_path: Path | None = None

    def plan_on(
        self, snapshot: Callable[[], Costmap], start: Pose2D, goal: Pose2D, keepout: Keepout = (),
        current: Path | None = None,
    ) -> Path:
        """Plan on a costmap snapshot (blocking; runs in the worker thread, which also finishes the snapshot's
        inflation) with the persons' ``keepout`` discs; the path being followed (``current``) is kept while about
        as cheap ([planner] keep_ratio)."""
        costmap = snapshot()
        if keepout:
            costmap = with_keepout(costmap, keepout)
        path = plan(costmap, start, goal, self.planner_cfg, current)
        self.last_path = path
        return path

    def request_plan(
        self, start: Pose2D, goal: Pose2D, keepout: Keepout = (), current: Path | None = None,
    ) -> asyncio.Future[Any]:
        """Plan in the worker thread on a snapshot taken now, in the loop thread (the costmap keeps changing; its
        stale cells are inflated in the worker); inline in lockstep runs, where a worker's result would arrive at a
        wall-clock moment and make runs differ (there the costmap inflates its own stale cells, once: the same grid)."""
        loop = asyncio.get_running_loop()
        if not in_lockstep():
            snapshot = self.costmap.global_snapshot()
            return loop.run_in_executor(self._pool, self.plan_on, snapshot, start, goal, keepout, current)
        grid, done = self.costmap.global_costmap(), loop.create_future()
        try:
            done.set_result(self.plan_on(lambda: grid, start, goal, keepout, current))
        except Exception as err:  # handed to the behaviour exactly as the worker's future would
            done.set_exception(err)
        return done

    def behaviour(
        self, goal: Pose2D, xy_tolerance: float | None = None, yaw_tolerance_deg: float | None = None,
        cruise: float | None = None,
    ) -> NavigateBehaviour:
        """A navigate behaviour to ``goal``; the tolerances [m, deg] and the cruise [m/s] override the controller's
        (e.g. the approach's tolerances, a guide's cruise)."""
        nav, cfg = self.nav_cfg, self.controller_cfg
        tight = {"xy_goal_tolerance": xy_tolerance, "yaw_goal_tolerance_deg": yaw_tolerance_deg,
                 "desired_linear": cruise}
        tight = {k: v for k, v in tight.items() if v is not None}
        if tight:
            cfg = cfg.model_copy(update=tight)
        return NavigateBehaviour(goal, nav, Controller(cfg), ProgressChecker(nav.progress_distance, nav.progress_time))

    def context(self, pose: Pose2D, velocity: Twist, quality: str, bumper: bool, dt: float) -> NavContext:
        return NavContext(
            pose, velocity, quality, bumper, self.costmap, self.radius, dt, self.request_plan, notify=self.notify
        )

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)
