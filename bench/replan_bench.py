"""A replan's cost and the control step while the robot drives: the compiled shortcut search against the numpy one.

- replans: seeded random start/goal pairs (free cells at least 4 m apart) on the care home's layered costmap as the
  daemon builds it; ``plan`` (cell costs, A*, smoothing) and its ``shortcut`` alone, with the compiled shortcut
  search (``_gridsearch.c``) and with the numpy one (only the smoother's: the A* stays compiled), same process;
  both must keep the same points;
- driving: the robot (simulation, the light config of ``reminders_scale_bench.py``, real time) drives between five
  rooms for --seconds, once as before (numpy shortcut, the planner's costmap snapshot inflated on the loop) and once
  as now (compiled shortcut, the snapshot's inflation in the planner's thread): the control step's CPU time on the
  loop's thread while a task runs (median, p99, max), the replan's share of it (the snapshot), the plan's CPU in
  its thread, and the longest overshoot of a 5 ms sleep on the loop (GIL waits included).

Usage: .venv/bin/python bench/replan_bench.py [--pairs 30] [--seconds 30]
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import math
import os
import statistics
import sys
import tempfile
import time
import types
from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "bench"))

from mobika_server.mapping.costmap import LayeredCostmap  # noqa: E402
from mobika_server.mapping.map_io import load_map  # noqa: E402
from mobika_server.navigation import service  # noqa: E402
from mobika_server.planning import smoothing  # noqa: E402
from mobika_server.planning.global_planner import PlannerConfig, cell_costs, plan  # noqa: E402

GOALS = ((12.0, 8.0), (1.5, 5.3), (13.0, 2.0), (6.5, 2.5), (2.0, 8.0))


@contextmanager
def before() -> Iterator[None]:
    """The previous implementation: the smoother's numpy shortcut search, the planner's snapshot inflated at once."""
    saved, snapshot = smoothing.compiled, LayeredCostmap.global_snapshot
    smoothing.compiled = types.SimpleNamespace(gridsearch=None)
    LayeredCostmap.global_snapshot = lambda self: (lambda grid=self.global_costmap(): grid)
    try:
        yield
    finally:
        smoothing.compiled, LayeredCostmap.global_snapshot = saved, snapshot


def ms(xs: list[float], q: float) -> float:
    return sorted(xs)[min(len(xs) - 1, int(q * len(xs)))] * 1e3


def bench_replans(pairs: int) -> None:
    grid = load_map(ROOT / "config" / "worlds" / "care_home.yaml")
    costmap = LayeredCostmap(grid, 0.25).global_costmap()
    cfg = PlannerConfig()
    costs = cell_costs(costmap, cfg)
    free = np.argwhere(costmap.data == 0)
    rng = np.random.default_rng(5)
    queries: list[tuple[tuple[float, float], tuple[float, float]]] = []
    while len(queries) < pairs:
        a, b = (costmap.cell_to_world(*free[rng.integers(len(free))]) for _ in range(2))
        if math.hypot(a[0] - b[0], a[1] - b[1]) >= 4.0:
            queries.append(((float(a[0]), float(a[1])), (float(b[0]), float(b[1]))))
    raw_cfg = cfg.model_copy(update={"smoothing": cfg.smoothing.model_copy(update={"enabled": False})})
    times: dict[str, list[float]] = {"plan": [], "plan before": [], "shortcut": [], "shortcut before": []}
    same = 0
    for a, b in queries:
        raw = plan(costmap, a, b, raw_cfg).points
        kept = []
        for suffix, how in (("", nullcontext), (" before", before)):
            with how():
                t0 = time.thread_time()
                path = plan(costmap, a, b, cfg)
                t1 = time.thread_time()
                cut = smoothing.shortcut(costmap, costs, raw)
                t2 = time.thread_time()
            times["plan" + suffix].append(t1 - t0)
            times["shortcut" + suffix].append(t2 - t1)
            kept.append((path.points, cut))
        same += all(np.array_equal(x, y) for x, y in zip(*kept))
    print(f"replans on the care home ({costmap.data.shape[0]}×{costmap.data.shape[1]} at {costmap.resolution} m), "
          f"{pairs} seeded pairs ≥ 4 m apart, CPU [ms]; the same path both ways in {same} of {pairs}")
    for what in ("shortcut", "plan"):
        now, old = times[what], times[what + " before"]
        print(f"  {what:<9} now median {ms(now, 0.5):6.2f}  max {ms(now, 1.0):6.2f}   before median "
              f"{ms(old, 0.5):6.2f}  max {ms(old, 1.0):6.2f}   ×{statistics.median(old) / statistics.median(now):.1f}")


def drive(seconds: float) -> dict[str, Any]:
    """Drive between GOALS in real time for ``seconds``: the control steps' and replans' CPU, the loop's lag."""
    from conftest import TOKEN_ENV
    from reminders_scale_bench import LagProbe, config

    from mobika_server.api.server import GIL_SWITCH_INTERVAL
    from mobika_server.messages import Pose2D
    from mobika_server.runtime import Robot

    steps: list[float] = []
    snapshots: list[float] = []
    plans: list[float] = []
    step, request, plan_on = Robot._control_step, service.NavigationService.request_plan, service.plan

    async def timed_step(self: Robot) -> None:
        t = time.thread_time()
        await step(self)
        if self.tasks.active is not None:
            steps.append(time.thread_time() - t)

    def timed_request(self: service.NavigationService, *a: Any, **k: Any) -> Any:
        t = time.thread_time()
        out = request(self, *a, **k)
        snapshots.append(time.thread_time() - t)
        return out

    def timed_plan(*a: Any, **k: Any) -> Any:
        t = time.thread_time()
        out = plan_on(*a, **k)
        plans.append(time.thread_time() - t)
        return out

    async def main() -> float:
        probe = LagProbe()
        with tempfile.TemporaryDirectory() as tmp:
            robot = Robot(config(Path(tmp)), environ=TOKEN_ENV)
            await robot.start()
            probe.start()
            end, i = time.perf_counter() + seconds, 0
            while time.perf_counter() < end:
                task = robot.submit_navigate(Pose2D(*GOALS[i % len(GOALS)], 0.0), None, 5)
                i += 1
                while task.state.value in ("queued", "running") and time.perf_counter() < end:
                    await asyncio.sleep(0.1)
            probe.stop()
            await robot.stop()
        return probe.worst

    Robot._control_step, service.NavigationService.request_plan, service.plan = timed_step, timed_request, timed_plan
    sys.setswitchinterval(GIL_SWITCH_INTERVAL)
    try:
        lag = asyncio.run(main())
    finally:
        Robot._control_step, service.NavigationService.request_plan, service.plan = step, request, plan_on
    return {"steps": steps, "snapshots": snapshots, "plans": plans, "lag": lag}


def bench_drive(seconds: float) -> None:
    runs: dict[str, dict[str, Any]] = {}
    with before():
        runs["before"] = drive(seconds)
    runs["now"] = drive(seconds)
    print(f"\ndriving between five rooms, {seconds:.0f} s real time each (load {os.getloadavg()[0]:.2f}); CPU [ms]")
    for name, r in runs.items():
        s, q, p = r["steps"], r["snapshots"], r["plans"]
        print(f"  {name:<6} control step ({len(s)} while driving) median {ms(s, 0.5):.2f}  p99 {ms(s, 0.99):.2f}  "
              f"max {ms(s, 1.0):.2f}; replan on the loop ({len(q)}) median {ms(q, 0.5):.2f}  max {ms(q, 1.0):.2f}; "
              f"plan in its thread median {ms(p, 0.5):.2f}  max {ms(p, 1.0):.2f}; loop lag {r['lag'] * 1e3:.1f}")
    ratio: Callable[[str, float], float] = lambda key, q: ms(runs["before"][key], q) / ms(runs["now"][key], q)
    print(f"  before / now: control step p99 ×{ratio('steps', 0.99):.2f}, max ×{ratio('steps', 1.0):.2f}; replan on "
          f"the loop max ×{ratio('snapshots', 1.0):.1f}; plan median ×{ratio('plans', 0.5):.1f}")


def main() -> None:
    logging.basicConfig(level=logging.ERROR)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=30, help="replan start/goal pairs")
    ap.add_argument("--seconds", type=float, default=30.0, help="[s] of driving, before and now each")
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f}")
    bench_replans(args.pairs)
    bench_drive(args.seconds)


if __name__ == "__main__":
    main()
