"""Idle cost of the whole simulated robot in virtual time: CPU seconds per simulated second, every component on.

This is what every lockstep scenario test and eval pays per simulated second while the robot stands, and what the
real daemon pays per wall second. Printed beside peers run in the same process:
- the same robot with ``[localization] still_match_rate = 5`` (scan corrections at match_rate while standing too,
  the default before the standing rate of 1 Hz);
- the simulator stepped alone at the control rate with a lidar scan and a depth frame at their device rates
  (what the devices cost before any of the robot's processing).

``--real-time N`` runs the daemon as ``mobika-server`` starts it (the shipped simulation config, its data in a
temporary directory) standing idle for N wall seconds and prints its CPU share (the process and its drive watchdog,
from /proc, so other load counts only through the machine's speed) beside a bare FastAPI app idling in the same
window; ``--against DIR`` runs DIR's daemon (another checkout, e.g. the code before a change) in the same window too,
for a ratio that the machine's load does not move.

Usage: .venv/bin/python bench/idle_bench.py [--seconds 30] [--real-time 60 [--against DIR]]
"""

from __future__ import annotations

import argparse
import asyncio
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))
from conftest import TOKEN_ENV, write_sim_config  # noqa: E402
from serve_bench import BARE_APP, cpu_seconds, free_port, start  # noqa: E402

from mobika_server.api.app import create_app  # noqa: E402
from mobika_server.clock import run_virtual  # noqa: E402
from mobika_server.components import COMPONENTS  # noqa: E402
from mobika_server.config import load_config  # noqa: E402
from mobika_server.runtime import Robot  # noqa: E402
from mobika_server.sim.simulator import Simulator  # noqa: E402

SETTLE = 5.0  # [s] simulated start-up left out of the figure
REAL_SETTLE = 10.0  # [s] wall time after serving left out of the real-time figure (first costmap, first scans)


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


def tree_cpu(pid: int) -> float:
    """[s] CPU time of the process and its children (the daemon's drive watchdog)."""
    children = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    return cpu_seconds(pid) + sum(cpu_seconds(int(c)) for c in children)


def daemon(root: Path, tmp: Path) -> tuple[list[str], Path, int]:
    """The command starting ``root``'s daemon with its shipped simulation config, its data under ``tmp``; the
    directory to start it in (its package comes first on sys.path there) and its port."""
    config = tmp / "config"
    config.mkdir(parents=True)
    shutil.copy(root / "config" / "sim.toml", config / "sim.toml")  # data_dir "../var/sim": under tmp
    (config / "worlds").symlink_to(root / "config" / "worlds")
    port = free_port()
    return [sys.executable, "-m", "mobika_server", "--config", str(config / "sim.toml"), "--port", str(port),
            "--log-level", "warning", "run"], root, port


def real_time(seconds: float, against: Path | None) -> None:
    """CPU share of the idle daemon(s) and a bare FastAPI app, all running over the same ``seconds`` [s]."""
    with tempfile.TemporaryDirectory() as tmp:
        runs = {"mobika-server idle (this checkout)": daemon(ROOT, Path(tmp) / "this")}
        if against is not None:
            runs[f"mobika-server idle ({against})"] = daemon(against.resolve(), Path(tmp) / "against")
        port = free_port()
        runs["bare FastAPI app idle"] = ([sys.executable, "-c", BARE_APP, str(port)], ROOT, port)
        procs: dict[str, subprocess.Popen] = {}
        try:
            for name, (cmd, cwd, port) in runs.items():
                procs[name], _ = start(cmd, port, cwd)
            time.sleep(REAL_SETTLE)
            c0, t0 = {n: tree_cpu(p.pid) for n, p in procs.items()}, time.monotonic()
            time.sleep(seconds)
            wall = time.monotonic() - t0
            shares = {n: (tree_cpu(p.pid) - c0[n]) / wall for n, p in procs.items()}
        finally:
            for p in procs.values():
                p.terminate()
                p.wait(timeout=30)
    first = next(iter(shares.values()))
    print(f"{'idle, real time, %.0f s wall in one window' % seconds:48} {'share of a core':>16} {'ratio':>7}")
    for name, share in shares.items():
        print(f"{name:48} {100 * share:15.1f}% {share / max(first, 1e-6):7.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0, help="[s] simulated idle time measured")
    ap.add_argument("--real-time", type=float, metavar="N", help="[s] measure the daemon idle for N wall seconds")
    ap.add_argument("--against", type=Path, metavar="DIR", help="with --real-time: DIR's daemon in the same window")
    args = ap.parse_args()
    if args.against is not None and args.real_time is None:
        ap.error("--against needs --real-time")
    if args.real_time is not None:
        real_time(args.real_time, args.against)
        return
    default = robot_share(args.seconds)
    full = robot_share(args.seconds, "[localization]\nstill_match_rate = 5.0\n")
    devices = simulator_share(args.seconds)
    print(f"{'idle robot, CPU per simulated second':48} {'share of a core':>16} {'ratio':>7}")
    print(f"{'robot, every component on (default)':48} {100 * default:15.1f}% {1.0:7.2f}")
    print(f"{'robot with still_match_rate = 5 Hz (before)':48} {100 * full:15.1f}% {full / default:7.2f}")
    print(f"{'simulator alone (steps, scans, depth frames)':48} {100 * devices:15.1f}% {devices / default:7.2f}")


if __name__ == "__main__":
    main()
