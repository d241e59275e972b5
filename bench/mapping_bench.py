"""Mapping the Intel Research Lab (CARMEN log, 910 scans) from odometry with drift and noise, against peers.

Odometry is made from the log's corrected poses (the reference) with a scale bias and heading drift of
``--drift`` [1, rad/m] and noise ``--noise`` per unit of motion (seeded). Printed per method, in one run:
- graph SLAM: scan-to-submap matching, keyframes, loop closures, pose-graph optimisation (the product);
- front end only: the same scan matching without loop closure (the peer the loop closures must beat);
- odometry only: the drifting dead reckoning itself.
Figures: the relative pose error of Kümmerle et al. (2009), translational [m] and rotational [deg], mean ± std
over (a) consecutive scan pairs (local accuracy) and (b) random pairs at least 100 scans apart (global
consistency, where drift and missed loops show); build time and scans per second against the log's real time;
loop closures accepted. The map of each method is written as PGM to --out.

Usage: .venv/bin/python bench/mapping_bench.py [--scans 910] [--noise 0.1] [--drift 0.02] [--seed 1] [--out DIR]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mobika_server.mapping.map_io import save_map
from mobika_server.slam.builder import build_map, rasterise
from mobika_server.slam.carmen import read_carmen, synthetic_odometry
from mobika_server.slam.config import SlamConfig
from mobika_server.slam.rpe import consecutive_pairs, relative_pose_error

LOG = ROOT / "tests" / "data" / "datasets" / "intel-corrected.log.gz"


def far_pairs(n: int, rng: np.random.Generator, count: int = 2000, gap: int = 100) -> np.ndarray:
    i = rng.integers(0, n - gap, count)
    j = np.minimum(n - 1, i + gap + rng.integers(0, max(1, n - gap), count))
    return np.column_stack((i, j))[j > i]


def row(name: str, traj: np.ndarray, ref: np.ndarray, near: np.ndarray, far: np.ndarray, extra: str) -> dict:
    a, b = relative_pose_error(traj, ref, near), relative_pose_error(traj, ref, far)
    print(f"{name:<16} near {a.trans_mean:.4f} ± {a.trans_std:.4f} m  {np.degrees(a.rot_mean):.3f} ± "
          f"{np.degrees(a.rot_std):.3f} °   far {b.trans_mean:.3f} ± {b.trans_std:.3f} m  "
          f"{np.degrees(b.rot_mean):.2f} ± {np.degrees(b.rot_std):.2f} °   {extra}")
    return {"near": a, "far": b}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scans", type=int, default=910)
    ap.add_argument("--noise", type=float, default=0.1)
    ap.add_argument("--drift", type=float, default=0.02)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=Path("/tmp/mapping_bench"))
    args = ap.parse_args()
    log = read_carmen(LOG)
    ref, scans = log.poses[: args.scans], log.scans[: args.scans]
    odo = synthetic_odometry(ref, np.random.default_rng(args.seed), args.noise, args.drift)
    span = scans[-1].stamp - scans[0].stamp
    near = consecutive_pairs(len(ref))
    far = far_pairs(len(ref), np.random.default_rng(args.seed + 1))
    args.out.mkdir(parents=True, exist_ok=True)
    print(f"Intel lab: {len(scans)} scans over {span:.0f} s of log; odometry noise {args.noise}, drift {args.drift}; "
          f"RPE near = {len(near)} consecutive pairs, far = {len(far)} pairs ≥ 100 scans apart")
    results = {}
    for name, lc in (("graph SLAM", True), ("front end only", False)):
        r = build_map(odo, scans, SlamConfig(loop_closure=lc))
        save_map(r.grid, args.out / f"{name.replace(' ', '_')}.yaml")
        rate = len(scans) / r.seconds
        extra = (f"{r.seconds:.1f} s, {rate:.0f} scans/s = {rate * span / len(scans):.0f}x real time, "
                 f"{r.loop_edges} loop closures")
        results[name] = row(name, r.trajectory, ref, near, far, extra)
    t0 = time.perf_counter()
    save_map(rasterise(odo, scans, SlamConfig()), args.out / "odometry_only.yaml")
    results["odometry"] = row("odometry only", odo, ref, near, far, f"grid {time.perf_counter() - t0:.1f} s")
    g, f = results["graph SLAM"], results["front end only"]
    print(f"ratio front end / graph SLAM: near trans {f['near'].trans_mean / g['near'].trans_mean:.2f}, "
          f"far trans {f['far'].trans_mean / g['far'].trans_mean:.2f}, "
          f"far rot {f['far'].rot_mean / g['far'].rot_mean:.2f}; maps in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
