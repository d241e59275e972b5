"""Graph SLAM on one CARMEN log with synthetic odometry: RPE per step and far, scale, CPU time, scans/s, peak RSS.

Odometry is made from the log's corrected poses (10 % noise, 2 % scale bias, 0.02 rad/m heading drift, seed 1),
those poses are the reference (``--seed`` picks the odometry's noise); CPU time is the build's own, the loop-search
worker's apart; ``--scans N`` maps the first N scans; ``--set KEY=VALUE`` overrides a
``[mapping.slam]`` option (JSON value), e.g. ``--set odom_sigma_xy=0.02``. One JSON line is printed.

Usage: .venv/bin/python bench/slam_log_bench.py LOG [--scans N] [--seed S] [--png OUT.png] [--set KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mobika_server.evaluation.mapping import write_png  # noqa: E402
from mobika_server.slam.accuracy import against_reference  # noqa: E402
from mobika_server.slam.builder import build_map  # noqa: E402
from mobika_server.slam.carmen import read_carmen  # noqa: E402
from mobika_server.slam.config import SlamConfig  # noqa: E402
from mobika_server.slam.synthetic_odometry import synthetic_odometry  # noqa: E402


def log_arguments(doc: str) -> argparse.ArgumentParser:
    """The arguments of a bench on one log: LOG, --scans, --seed and --set."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("log", type=Path)
    ap.add_argument("--scans", type=int, default=0, help="the first N scans only (0: all)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the synthetic odometry's noise")
    ap.add_argument("--set", action="append", default=[], help="KEY=VALUE: a [mapping.slam] option (JSON value)")
    return ap


def load_log(args: argparse.Namespace) -> tuple[dict, int, list, np.ndarray, np.ndarray]:
    """The options set, the scan count, the scans, their reference poses and the synthetic odometry of them."""
    over = {k: json.loads(v) for k, v in (item.split("=", 1) for item in args.set)}
    log = read_carmen(args.log, None)
    n = args.scans or len(log.scans)
    scans, ref = log.scans[:n], log.poses[:n]
    return over, n, scans, ref, synthetic_odometry(ref, np.random.default_rng(args.seed), 0.1, 0.02)


def main() -> None:
    ap = log_arguments(__doc__)
    ap.add_argument("--png", type=Path, help="write the map's image here")
    args = ap.parse_args()
    over, n, scans, ref, odom = load_log(args)
    cpu0, wall0 = time.process_time(), time.perf_counter()
    r = build_map(odom, scans, SlamConfig(**over))
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    acc = against_reference(r.trajectory, ref, np.random.default_rng(1))
    if args.png:
        write_png(r.grid, args.png)
    child = resource.getrusage(resource.RUSAGE_CHILDREN)  # the loop-search worker ([mapping.slam] loop_workers)
    print(json.dumps({
        "log": args.log.name, "scans": n, "seed": args.seed, "set": over, "per_step": acc["rpe"], "far": acc["rpe_far"],
        "scale_percent": round(100 * acc["scale_error"], 3), "keyframes": r.stats.keyframes,
        "closures": r.loop_edges, "retries": r.stats.retries, "retried": r.stats.retried,
        "loop_candidates": r.stats.loop_candidates,
        "loop_maps": r.stats.loop_maps, "optimisations": r.stats.optimisations, "cpu_s": round(cpu, 1),
        "wall_s": round(wall, 1), "scans_per_cpu_s": round(n / cpu, 1),
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss // 1024,
        "worker_cpu_s": round(child.ru_utime + child.ru_stime, 1), "worker_peak_rss_mb": child.ru_maxrss // 1024,
    }))


if __name__ == "__main__":
    main()
