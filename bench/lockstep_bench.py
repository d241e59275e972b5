"""The lockstep pipeline's CPU per simulated second, moving and idle, with the share of each hot stage.

Scenario tests run the simulator and the robot in lockstep virtual time, so their wall time is this figure times
the simulated time. Moving: the first --waypoints legs of the navigation eval's patrol (care home, seed 1, 5 s
dwell). Idle: a robot with every component standing for --idle simulated seconds. Times are this process's CPU
time (time.process_time), so that other load on the machine does not count; the load average is printed. The
stages are timed by wrapping their methods (the wrappers cost a few microseconds a call). The patrol's result is
printed too: a change that is only a speed-up must leave it equal.

Usage: .venv/bin/python bench/lockstep_bench.py [--waypoints 4] [--idle 60]
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mobika_server.evaluation import navigation as nav
from mobika_server.evaluation.harness import eval_config
from mobika_server.localization.ekf import MatchJob
from mobika_server.lockstep import LockstepRunner
from mobika_server.mapping.costmap import LayeredCostmap
from mobika_server.navigation.navigate import NavigateBehaviour
from mobika_server.sim.depth import SimDepthCamera
from mobika_server.sim.lidar import SimLidar
from mobika_server.sim.simulator import Simulator

STAGES = [
    (MatchJob, "measure", "scan match + map consistency"),
    (NavigateBehaviour, "step", "navigate (plan, local costmap, controller)"),
    (SimLidar, "true_ranges", "sim lidar ray casting"),
    (SimDepthCamera, "true_depth", "sim depth ray casting"),
    (LayeredCostmap, "update", "costmap marking and clearing"),
    (LayeredCostmap, "_inflate_stale", "costmap inflation"),
    (Simulator, "step", "sim physics"),
]


def instrument(spent: collections.Counter[str], calls: collections.Counter[str]) -> None:
    """Wrap each stage's method to add its CPU seconds and calls to the counters (nested stages count in both)."""
    for cls, name, label in STAGES:
        fn = getattr(cls, name)

        def timed(*a: Any, _fn: Any = fn, _label: str = label, **k: Any) -> Any:
            t0 = time.process_time()
            try:
                return _fn(*a, **k)
            finally:
                spent[_label] += time.process_time() - t0
                calls[_label] += 1

        setattr(cls, name, timed)


def report(title: str, cpu: float, sim_s: float, spent: collections.Counter[str], calls: collections.Counter[str]):
    print(f"{title}: {cpu:.2f} s CPU for {sim_s:.0f} simulated s = {cpu / sim_s * 1e3:.1f} ms per simulated s")
    for label, s in spent.most_common():
        print(f"  {label:44s} {s / cpu * 100:5.1f} %  {s / calls[label] * 1e3:7.3f} ms x {calls[label]}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--waypoints", type=int, default=4, help="patrol legs to drive (1-10)")
    ap.add_argument("--idle", type=float, default=60.0, help="[s] simulated time the idle robot stands")
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f}")
    spent: collections.Counter[str] = collections.Counter()
    calls: collections.Counter[str] = collections.Counter()
    instrument(spent, calls)
    t0 = time.process_time()
    r = nav.patrol(None, seed=1, dwell=5.0, goals=nav.PATROL[: args.waypoints])
    report("moving (patrol, start-up included)", time.process_time() - t0, r["sim_minutes"] * 60.0, spent, calls)
    print("  result", json.dumps(r, sort_keys=True))
    with tempfile.TemporaryDirectory(prefix="mobika-bench-") as tmp:
        run = LockstepRunner(eval_config(None, 1, Path(tmp))).start()
        try:
            run.advance(5.0)
            spent.clear()
            calls.clear()
            t0 = time.process_time()
            run.advance(args.idle)
            report("idle (every component)", time.process_time() - t0, args.idle, spent, calls)
        finally:
            run.close()


if __name__ == "__main__":
    main()
