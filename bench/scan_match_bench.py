"""Time of one EKF correction (scan match + update) on the care-home map, against peers in the same run.

Scans are simulated along a tour of the care home; each correction starts from the true pose perturbed by a
typical prediction error (2 cm, 0.5° 1-sigma). Printed per method: median and p95 [ms], RMS error vs. truth:
- ekf.correct: coarse correlative search + robust Levenberg-Marquardt + Joseph update (the product);
- scipy least_squares: the same coarse search and Huber residuals, refined by scipy.optimize.least_squares (TRF);
- brute-force correlative: the same window searched exhaustively at 1 cm / 0.5° steps, nearest-cell scores.
Each peer's pose is fused with the same EKF update; ratios are peer time / product time.

Usage: .venv/bin/python bench/scan_match_bench.py [--scans 150] [--beams 120] [--repeats 3]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from conftest import WORLDS, write_sim_config  # noqa: E402

from mobika_server.config import load_config  # noqa: E402
from mobika_server.geometry import wrap_angle  # noqa: E402
from mobika_server.localization.config import LocalizationConfig  # noqa: E402
from mobika_server.localization.ekf import EkfLocalizer  # noqa: E402
from mobika_server.localization.scan_matcher import ScanMatcher, ScanMatcherConfig, scan_points  # noqa: E402
from mobika_server.mapping.map_io import load_map  # noqa: E402
from mobika_server.messages import LaserScan, Odometry, Pose2D  # noqa: E402
from mobika_server.sim.simulator import Simulator  # noqa: E402

TOUR = [(4.7, 5.3), (4.7, 3.2), (7.5, 3.2), (9.6, 3.7), (11.5, 3.7), (10.6, 4.2), (10.6, 5.3), (14.0, 5.3)]
PRIOR_SIGMA = np.array([0.02, 0.02, math.radians(0.5)])  # [m, m, rad] prediction error drawn per correction


def collect(n: int) -> list[tuple[Pose2D, LaserScan, Odometry]]:
    """(truth, scan, odometry) at evenly spaced times of a simulated tour."""
    sim = Simulator.from_config(load_config(write_sim_config(Path(tempfile.mkdtemp(prefix="mobika-bench-")))))
    out, goal, k = [], 0, 0
    while len(out) < n and goal < len(TOUR):
        tr = sim.truth()
        if math.dist(TOUR[goal], (tr.x, tr.y)) < 0.15:
            goal += 1
            continue
        err = wrap_angle(math.atan2(TOUR[goal][1] - tr.y, TOUR[goal][0] - tr.x) - tr.theta)
        sim.set_velocity_command(0.4 * max(0.0, math.cos(err)) ** 4, 2.0 * err)
        sim.step(0.02)
        k += 1
        if k % 10 == 0:
            out.append((sim.truth(), sim.scan(), sim.odometry()))
    return out


def scipy_refine(m: ScanMatcher, pts: np.ndarray, guess: Pose2D) -> Pose2D:
    """The product's coarse search, then scipy least_squares on the same field residuals with a Huber loss."""
    start = m.coarse(pts, guess)

    def fun(x: np.ndarray) -> np.ndarray:
        return m.residuals(pts, x)[0]

    def jac(x: np.ndarray) -> np.ndarray:
        return m.residuals(pts, x)[1]

    sol = least_squares(fun, start, jac=jac, loss="huber", f_scale=m.cfg.huber_delta, method="trf", max_nfev=30)
    return Pose2D(float(sol.x[0]), float(sol.x[1]), wrap_angle(float(sol.x[2])))


def brute_force(m: ScanMatcher, pts: np.ndarray, guess: Pose2D) -> Pose2D:
    """Exhaustive correlative search over the coarse window at 1 cm / 0.5°, one heading at a time."""
    cfg = m.cfg
    dxy = np.arange(-cfg.search_xy, cfg.search_xy + 1e-9, 0.01)
    dth = np.arange(-cfg.search_theta, cfg.search_theta + 1e-9, math.radians(0.5))
    best, arg = -1.0, (guess.x, guess.y, guess.theta)
    for th in guess.theta + dth:
        c, s = math.cos(th), math.sin(th)
        rx = c * pts[:, 0] - s * pts[:, 1]
        ry = s * pts[:, 0] + c * pts[:, 1]
        xs, ys = guess.x + dxy, guess.y + dxy
        wx, wy = rx[None, None, :] + xs[:, None, None], ry[None, None, :] + ys[None, :, None]
        scores = m.score_lookup(wx, wy).mean(-1)
        i, j = np.unravel_index(int(np.argmax(scores)), scores.shape)
        if scores[i, j] > best:
            best, arg = float(scores[i, j]), (float(xs[i]), float(ys[j]), th)
    return Pose2D(arg[0], arg[1], wrap_angle(arg[2]))


def run(name: str, ekf: EkfLocalizer, samples: list, guesses: list[Pose2D], step: Callable) -> tuple[list, float]:
    """Times [ms] of one correction per sample and the RMS position error [m] after it."""
    times, errs = [], []
    for (truth, scan, odom), guess in zip(samples, guesses):
        ekf.set_pose(guess, odom, np.diag(PRIOR_SIGMA**2))
        t0 = time.perf_counter()
        step(ekf, scan, odom.stamp)
        times.append((time.perf_counter() - t0) * 1e3)
        p = ekf.pose()
        errs.append(math.hypot(p.x - truth.x, p.y - truth.y))
    return times, float(np.sqrt(np.mean(np.square(errs))))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scans", type=int, default=150)
    ap.add_argument("--beams", type=int, default=120)
    ap.add_argument("--repeats", type=int, default=3, help="passes over the scans (first one warms up)")
    args = ap.parse_args()
    cfg = LocalizationConfig(matcher=ScanMatcherConfig(beams=args.beams), match_rate=50.0)
    grid = load_map(WORLDS / "care_home.yaml")
    t0 = time.perf_counter()
    ekf = EkfLocalizer(grid, cfg)
    setup_ms = (time.perf_counter() - t0) * 1e3
    samples = collect(args.scans)
    rng = np.random.default_rng(5)
    guesses = [Pose2D(*(np.array(t.as_tuple()) + rng.normal(0.0, PRIOR_SIGMA))) for t, _, _ in samples]
    m = ekf.matcher
    r_fixed = np.diag([cfg.matcher.min_sigma_xy**2] * 2 + [cfg.matcher.min_sigma_theta**2])

    def product(e: EkfLocalizer, scan: LaserScan, t: float) -> None:
        e.correct(scan, t)

    def peer(refine: Callable) -> Callable:
        def step(e: EkfLocalizer, scan: LaserScan, t: float) -> None:
            e.fuse(refine(m, scan_points(scan, m.cfg.beams, m.cfg.max_range), e.pose()), r_fixed, t)

        return step

    methods = {
        "ekf.correct": product,
        "scipy least_squares": peer(scipy_refine),
        "brute-force correlative": peer(brute_force),
    }
    results: dict[str, tuple[list, float]] = {}
    for name, step in methods.items():
        times: list[float] = []
        for rep in range(args.repeats):
            ts, err = run(name, ekf, samples, guesses, step)
            if rep > 0 or args.repeats == 1:
                times += ts
        results[name] = (times, err)
    print(f"care-home map {grid.width}x{grid.height} cells; field + matcher setup {setup_ms:.1f} ms; "
          f"{len(samples)} scans x {max(1, args.repeats - 1)} timed passes, {args.beams} beams")
    base = statistics.median(results["ekf.correct"][0])
    for name, (times, err) in results.items():
        med, p95 = statistics.median(times), float(np.percentile(times, 95))
        print(f"{name:>26}: median {med:7.2f} ms  p95 {p95:7.2f} ms  RMS error {err * 100:5.2f} cm  "
              f"ratio {med / base:6.1f}x")


if __name__ == "__main__":
    main()
