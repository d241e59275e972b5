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

Then the simulated care home: a scripted drive through the corridor, the lounge, the dining room and the three
resident rooms (simulated lidar, odometry with a 1 % scale bias and heading drift of 0.01 rad/m), built by both
methods and compared with the world's map: ground-truth occupied cells the robot could see that have a built
occupied cell within one cell, and the other way round; absolute trajectory error (RMS) and loop closures.

Usage: .venv/bin/python bench/mapping_bench.py [--scans 910] [--noise 0.1] [--drift 0.02] [--seed 1] [--out DIR]
       [--care-home-only]
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from itertools import pairwise
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mobika_server.config import LidarConfig
from mobika_server.mapping.map_io import load_map, save_map
from mobika_server.messages import Pose2D
from mobika_server.sim.lidar import SimLidar
from mobika_server.sim.world import load_world
from mobika_server.slam.agreement import map_agreement
from mobika_server.slam.builder import build_map, rasterise
from mobika_server.slam.carmen import read_carmen, synthetic_odometry
from mobika_server.slam.config import SlamConfig
from mobika_server.slam.rpe import consecutive_pairs, relative_pose_error

LOG = ROOT / "tests" / "data" / "datasets" / "intel-corrected.log.gz"
WORLD = ROOT / "config" / "worlds" / "care_home.toml"
# corridor -> lounge -> dining room -> corridor -> resident rooms 3, 2, 1 -> back along the corridor
ROUTE = [(1.5, 5.3), (4.7, 5.3), (4.7, 3.3), (2.0, 3.3), (7.5, 3.5), (10.5, 3.7), (10.6, 5.3), (12.5, 5.3),
         (12.5, 7.3), (12.5, 5.3), (7.5, 5.3), (7.5, 7.3), (7.5, 5.3), (2.5, 5.3), (2.5, 7.3), (2.5, 5.3), (5.0, 5.3)]
STEP, TURN = 0.15, 0.3  # [m], [rad] between scans


def route_poses() -> np.ndarray:
    """Poses along ROUTE: straight legs every STEP, turns on the spot every TURN."""
    out = [np.array([*ROUTE[0], 0.0])]
    for (x0, y0), (x1, y1) in pairwise(ROUTE):
        heading = np.arctan2(y1 - y0, x1 - x0)
        turn = np.angle(np.exp(1j * (heading - out[-1][2])))
        for k in range(1, int(np.ceil(abs(turn) / TURN)) + 1):
            out.append(np.array([x0, y0, out[-1][2] + np.sign(turn) * min(TURN, abs(turn) - (k - 1) * TURN)]))
        n = max(1, int(np.hypot(x1 - x0, y1 - y0) / STEP))
        out += [np.array([x0 + (x1 - x0) * t, y0 + (y1 - y0) * t, heading]) for t in np.arange(1, n + 1) / n]
    return np.array(out)


def care_home(seed: int, out: Path) -> None:
    truth = route_poses()
    lidar = SimLidar(load_world(WORLD), LidarConfig(), 0.01, 0.01, np.random.default_rng(seed))
    scans = [lidar.scan(Pose2D(*p), 0.1 * k) for k, p in enumerate(truth)]
    odo = synthetic_odometry(truth, np.random.default_rng(seed), noise=0.02, drift=0.01)
    gt = load_map(WORLD.with_suffix(".yaml"))
    rel = truth - truth[0]
    print(f"care home: {len(scans)} scans over {np.hypot(*np.diff(truth[:, :2], axis=0).T).sum():.0f} m, "
          "odometry 1 % scale bias, 0.01 rad/m heading drift, 2 % noise")
    for name, lc in (("graph SLAM", True), ("front end only", False)):
        r = build_map(odo, scans, SlamConfig(loop_closure=lc))
        save_map(r.grid, out / f"care_home_{name.replace(' ', '_')}.yaml")
        a = map_agreement(r.grid, gt, (truth[0, 0], truth[0, 1]))
        ate = float(np.sqrt(np.mean(np.sum((r.trajectory[:, :2] - rel[:, :2]) ** 2, axis=1))))
        print(f"{name:<16} truth found {100 * a.truth_found:.1f} % of {a.truth_cells}, built true "
              f"{100 * a.built_true:.1f} % of {a.built_cells}, ATE {ate:.3f} m, {r.loop_edges} loop closures, "
              f"{r.seconds:.1f} s")
    ate_odo = float(np.sqrt(np.mean(np.sum((odo[:, :2] - odo[0, :2] - rel[:, :2]) ** 2, axis=1))))
    print(f"{'odometry only':<16} ATE {ate_odo:.3f} m")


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
    ap.add_argument("--care-home-only", action="store_true")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    care_home(args.seed, args.out)
    if args.care_home_only:
        return 0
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
          f"far rot {f['far'].rot_mean / g['far'].rot_mean:.2f}; maps in {args.out}; "
          f"peak memory {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
