"""Time of a global relocalization search on the care-home map, against a direct search in the same run.

Scans are simulated at seeded random free poses (headings uniform); for each:
- branch and bound: GlobalSearch.search (multi-resolution precomputed grids, all places within the ambiguity
  ratio), the product;
- direct search: the same score (same grid, same headings, same candidate cells) evaluated at every cell and
  heading, GlobalSearch.brute_force;
- relocalization job: the product's search plus the local refinement and the beam-by-beam check of each place.
Printed: median and max [ms], poses scored, the best pose's error against the truth, whether both searches found
the same best score, and the ratio direct / branch and bound.

Usage: .venv/bin/python bench/relocalization_bench.py [--poses 6] [--seed 3]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from conftest import WORLDS, write_sim_config  # noqa: E402

from mobika_server.config import load_config  # noqa: E402
from mobika_server.evaluation.localization import free_poses  # noqa: E402
from mobika_server.localization.ekf import EkfLocalizer  # noqa: E402
from mobika_server.localization.global_search import GlobalSearch, subsample  # noqa: E402
from mobika_server.localization.relocalization import SearchJob  # noqa: E402
from mobika_server.localization.scan_matcher import scan_points  # noqa: E402
from mobika_server.mapping.map_io import load_map  # noqa: E402
from mobika_server.messages import Pose2D  # noqa: E402
from mobika_server.sim.simulator import Simulator  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=6)
    ap.add_argument("--seed", type=int, default=3)
    args = ap.parse_args()
    sim = Simulator.from_config(load_config(write_sim_config(Path(tempfile.mkdtemp(prefix="mobika-bench-")))))
    grid = load_map(WORLDS / "care_home.yaml")
    ekf = EkfLocalizer(grid)
    t0 = time.perf_counter()
    search = GlobalSearch(grid, ekf.field, ekf.cfg.relocalization.search)
    setup_ms = (time.perf_counter() - t0) * 1e3
    cfg = search.cfg
    rng = np.random.default_rng(args.seed)
    spots = free_poses(sim.world, 0.45)
    bb_ms, direct_ms, job_ms, bb_err, same, nodes, ambiguous = [], [], [], [], 0, [], 0
    direct_poses = 0
    for _ in range(args.poses):
        x, y = spots[rng.integers(len(spots))]
        truth = Pose2D(float(x), float(y), float(rng.uniform(-math.pi, math.pi)))
        sim.set_truth(truth)
        sim.step(0.02)
        scan = sim.scan()
        laser = (scan.mount.x, scan.mount.y)
        pts = subsample(scan.points_base(), cfg.beams, cfg.max_range, laser)
        t = time.perf_counter()
        places = search.search(pts)
        bb_ms.append((time.perf_counter() - t) * 1e3)
        nodes.append(search.last_stats.nodes)
        ambiguous += len(places) > 1
        t = time.perf_counter()
        direct = search.brute_force(pts)
        direct_ms.append((time.perf_counter() - t) * 1e3)
        direct_poses = search.valid_cells * search.last_stats.headings
        same += bool(places) and direct is not None and math.isclose(places[0].score, direct.score, rel_tol=1e-6)
        full = scan_points(scan, 2048, ekf.cfg.matcher.max_range)
        job = SearchJob(ekf, search, full, full, laser, sim.odometry())
        t = time.perf_counter()
        result = job.run()
        job_ms.append((time.perf_counter() - t) * 1e3)
        best = result.candidates[0].pose if result.candidates else Pose2D(math.inf, math.inf, 0.0)
        bb_err.append(math.hypot(best.x - truth.x, best.y - truth.y))
    print(
        f"care-home map {grid.width}x{grid.height} cells, {search.valid_cells} candidate cells x "
        f"{search.last_stats.headings} headings = {direct_poses} poses; {cfg.beams} points; precomputed grids "
        f"({cfg.levels} levels) {setup_ms:.0f} ms; {args.poses} scans at seeded free poses"
    )
    med_bb = statistics.median(bb_ms)
    for name, ms in (("branch and bound", bb_ms), ("relocalization job", job_ms), ("direct search", direct_ms)):
        print(f"{name:>20}: median {statistics.median(ms):8.1f} ms  max {max(ms):8.1f} ms  "
              f"ratio {statistics.median(ms) / med_bb:6.1f}x")
    print(f"branch and bound scored {statistics.median(nodes):.0f} nodes (median) of {direct_poses} direct poses; "
          f"same best score as the direct search: {same}/{args.poses}; places with a rival kept: {ambiguous}")
    print(f"error of the relocalization job's best place vs truth: median {statistics.median(bb_err) * 100:.1f} cm, "
          f"max {max(bb_err) * 100:.1f} cm")


if __name__ == "__main__":
    main()
