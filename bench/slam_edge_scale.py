"""The front end's keyframe edges against the reference: matched / reference motion along and across the heading.

Runs the front end alone (no loop closure) on a CARMEN log with synthetic odometry (as bench/slam_log_bench.py)
and compares each keyframe edge's motion with the reference's between the same two scans, each in its own frame of
the edge's first scan: "along" is the component on that scan's heading, "across" the one to its left. The
ratio is Σ along_est / Σ along_ref; the edges are also split by where they are (``--bins`` slices of the log) and
by what the scan sees (corridor-like: its point-to-line Hessian's weakest translation under ``--flat`` of the
strongest; turning: |Δθ| > 0.05 rad), with the mean shortfall per edge [mm] and the direction error [°] (the
estimate's motion turned left of the reference's). ``--loop-closure`` runs graph SLAM instead (sequentially, the
same map as the bench's) and also measures its loop edges against the reference. One JSON line.

Usage: .venv/bin/python bench/slam_edge_scale.py LOG [--scans N] [--seed S] [--bins B] [--loop-closure]
       [--set KEY=VALUE ...]
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mobika_server.slam.config import SlamConfig  # noqa: E402
from mobika_server.slam.icp import PointToLine  # noqa: E402
from mobika_server.slam.mapper import GraphSlam  # noqa: E402
from mobika_server.slam.rpe import edge_components  # noqa: E402
from mobika_server.slam.se2 import between  # noqa: E402
from slam_log_bench import load_log, log_arguments  # noqa: E402

TURN = 0.05  # [rad] an edge turning more than this is a turn


def corridor_ratio(cloud: np.ndarray) -> float:
    """The weakest over the strongest eigenvalue of a scan's own point-to-line translation Hessian (0: a corridor)."""
    icp = PointToLine(cloud)
    h = (icp.normals[:, :, None] * icp.normals[:, None, :]).sum(axis=0)
    ev = np.linalg.eigvalsh(h)
    return float(ev[0] / max(ev[1], 1e-12))


def summary(along: np.ndarray, across: np.ndarray, mask: np.ndarray) -> dict[str, float | int]:
    a_est, a_ref = along[0][mask], along[1][mask]
    if not len(a_ref):
        return {"edges": 0}
    return {
        "edges": int(mask.sum()), "ratio": round(float(a_est.sum() / a_ref.sum()), 5),
        "short_mm": round(1000 * float((a_ref - a_est).mean()), 2),
        "across_mm": round(1000 * float((across[0][mask] - across[1][mask]).mean()), 2),
        "direction_deg": round(float(np.degrees((across[0][mask] - across[1][mask]).sum() / a_ref.sum())), 3),
        "ref_m": round(float(a_ref.sum()), 2),
    }


def loop_summary(slam: GraphSlam, ref: np.ndarray, keys: np.ndarray) -> dict[str, object]:
    """Each loop edge's measurement against the reference's motion between its keyframes: its error [mm]
    (percentiles), how many are off by more than 0.5 m, the mean error toward the partner ("nearer" > 0) and,
    for keyframes looking the opposite way (|Δθ| > 150°), along the partner's heading; and the optimised keyframe
    chain's length over its measured one."""
    loops = [e for e in slam.graph.edges if e.loop]
    chain = [e for e in slam.graph.edges if not e.loop]
    nodes = np.array(slam.graph.nodes)
    zc = np.array([e.z for e in chain])
    opt = between(nodes[[e.i for e in chain]], nodes[[e.j for e in chain]])
    out: dict[str, object] = {
        "loop_edges": len(loops), "chain_optimised_over_measured": round(float(opt[:, 0].sum() / zc[:, 0].sum()), 5),
    }
    if loops:
        z = np.array([e.z for e in loops])
        zr = between(ref[keys[[e.i for e in loops]]], ref[keys[[e.j for e in loops]]])
        err = np.hypot(*(z[:, :2] - zr[:, :2]).T)
        u = zr[:, :2] / np.maximum(np.hypot(zr[:, 0], zr[:, 1]), 1e-9)[:, None]
        back = np.abs(zr[:, 2]) > np.radians(150)
        out["loops"] = {
            "error_mm_p50_p90_max": [round(1000 * float(v)) for v in np.percentile(err, [50, 90, 100])],
            "off_0_5_m": int((err > 0.5).sum()),
            "nearer_mm": round(-1000 * float(((z[:, :2] - zr[:, :2]) * u).sum(axis=1).mean()), 1),
            "looking_back": int(back.sum()),
            "looking_back_along_mm": round(1000 * float((z[back, 0] - zr[back, 0]).mean()), 1) if back.any() else None,
        }
    return out


def main() -> None:
    ap = log_arguments(__doc__)
    ap.add_argument("--bins", type=int, default=8, help="slices of the log reported apart")
    ap.add_argument("--flat", type=float, default=0.1, help="corridor: weakest / strongest Hessian eigenvalue below")
    ap.add_argument("--loop-closure", action="store_true", help="graph SLAM: also its loop edges and optimised chain")
    args = ap.parse_args()
    over, n, scans, ref, odom = load_log(args)
    cpu0 = time.process_time()
    slam = GraphSlam(SlamConfig(**{**over, "loop_closure": args.loop_closure}))
    for o, s in zip(odom, scans, strict=True):
        slam.update(o, s)
    if args.loop_closure and slam.graph.loop_edges:
        slam.optimise()
    cpu = time.process_time() - cpu0
    est = slam.trajectory()
    keys = np.unique(np.array(slam.scan_keyframe), return_index=True)[1]  # each keyframe's own scan
    along, across, turn = edge_components(est, ref, keys)
    flat = np.array([corridor_ratio(slam.clouds[k]) < args.flat for k in range(1, len(keys))])
    turning = np.abs(turn) > TURN
    where = np.minimum((keys[1:] * args.bins) // n, args.bins - 1)
    print(json.dumps({
        "log": args.log.name, "scans": n, "seed": args.seed, "set": over, "cpu_s": round(cpu, 1),
        "all": summary(along, across, np.ones(len(turn), bool)),
        "corridor": summary(along, across, flat & ~turning), "open": summary(along, across, ~flat & ~turning),
        "turning": summary(along, across, turning),
        "slices": [summary(along, across, where == b) for b in range(args.bins)],
        **(loop_summary(slam, ref, keys) if args.loop_closure else {}),
    }))


if __name__ == "__main__":
    main()
