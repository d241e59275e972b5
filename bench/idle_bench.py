"""Idle cost of the whole simulated robot in virtual time: CPU seconds per simulated second, every component on.

This is what every lockstep scenario test and eval pays per simulated second while the robot stands, and what the
real daemon pays per wall second. Printed beside peers run in the same process:
- the same robot with ``[localization] still_match_rate = 5`` (scan corrections at match_rate while standing too,
  the default before the standing rate of 1 Hz);
- the simulator stepped alone at the control rate with a lidar scan and a depth frame at their device rates
  (what the devices cost before any of the robot's processing).

Usage: .venv/bin/python bench/idle_bench.py [--seconds 30]
"""

from __future__ import annotations

import argparse
import asyncio
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))
from conftest import TOKEN_ENV, write_sim_config  # noqa: E402

from mobika_server.api.app import create_app  # noqa: E402
from mobika_server.clock import run_virtual  # noqa: E402
from mobika_server.components import COMPONENTS  # noqa: E402
from mobika_server.config import load_config  # noqa: E402
from mobika_server.runtime import Robot  # noqa: E402
from mobika_server.sim.simulator import Simulator  # noqa: E402

SETTLE = 5.0  # [s] simulated start-up left out of the figure


def robot_share(seconds: float, extra: str = "") -> float:
    """CPU seconds per simulated second of the idle robot (process time, so other load does not count)."""
    cfg = load_config(write_sim_config(Path(tempfile.mkdtemp()), extra=extra))

    async def main() -> float:
        app = create_app(cfg, robot_factory=lambda c: Robot(c, environ=TOKEN_ENV, components=COMPONENTS),
                         components=COMPONENTS)
        async with app.router.lifespan_context(app):
            await asyncio.sleep(SETTLE)
            t0 = time.process_time()
            await asyncio.sleep(seconds)
            return (time.process_time() - t0) / seconds

    return run_virtual(main())


def simulator_share(seconds: float) -> float:
    """The simulator alone: 50 Hz steps, a 10 Hz scan and a 5 Hz depth frame, per simulated second."""
    sim = Simulator.from_config(load_config(write_sim_config(Path(tempfile.mkdtemp()))))
    dt, steps = 0.02, int(seconds / 0.02)
    t0 = time.process_time()
    for k in range(steps):
        sim.step(dt)
        if k % 5 == 0:
            sim.scan()
        if k % 10 == 0:
            sim.depth_frame()
    return (time.process_time() - t0) / seconds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0, help="[s] simulated idle time measured")
    args = ap.parse_args()
    default = robot_share(args.seconds)
    full = robot_share(args.seconds, "[localization]\nstill_match_rate = 5.0\n")
    devices = simulator_share(args.seconds)
    print(f"{'idle robot, CPU per simulated second':48} {'share of a core':>16} {'ratio':>7}")
    print(f"{'robot, every component on (default)':48} {100 * default:15.1f}% {1.0:7.2f}")
    print(f"{'robot with still_match_rate = 5 Hz (before)':48} {100 * full:15.1f}% {full / default:7.2f}")
    print(f"{'simulator alone (steps, scans, depth frames)':48} {100 * devices:15.1f}% {devices / default:7.2f}")


if __name__ == "__main__":
    main()
