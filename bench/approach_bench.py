"""Approach planner speed: one recompute of the paper's goal (§IV) on a 20 × 20 m map at 5 cm, against peers.

Map: a 400 × 400 flat at 0.05 m — the bundled care home, a mirrored copy of it above, and a hall with furniture
to the east joined to both corridors by doors — inflated by the layered costmap (inscribed 0.25 m). Scenes: a
robot about 6 m from a standing, a sitting, a lying person (in front of, behind and beside furniture). Solvers,
timed in this process on the same inputs:

- ours: ``plan_approach`` (vectorised search area and costs, one wavefront bounded to ellipses around the paths:
  the compiled bounded Dijkstra of ``_gridsearch.c`` when built); in the daemon's table also without the extension
  (the same wavefront on scipy's Dijkstra, a graph built per call);
- scipy: ``plan_approach`` with the wavefront swapped for scipy.sparse.csgraph.dijkstra on the whole map's
  8-connected grid graph, built every call (the costmap changes between calls), cut at the same depth limit;
- paper: a direct transcription of the pseudo-code: Algorithm 1 ring by ring in Python loops, the costs cell by
  cell, and Lee's wavefront over the whole map on a collections.deque (a cell is queued again whenever a √2
  diagonal shortens it, so its lengths are exact).

Prints median and p95 [ms] per scene and overall, the ratios paper/ours and scipy/ours (> 1: ours is faster), and
checks that the three choose the same cell and that ours and scipy agree on every candidate's path length. These
three run the paper's four terms (visibility off). Then the line-of-sight check (issue 16) in the same run: the
recompute with it against the recompute without it (what the check adds), and the vectorised ray cast
(``line_of_sight``) against a direct per-candidate, per-sample Python loop over the same samples, which must agree
cell for cell. Then the recompute as the daemon runs it (line of sight on) against the paper's transcription, for
the scenes above and for the same persons with the robot 4 m away (median and max), and cProfile's top entries of
that recompute with ``--profile``. The load average is printed first: the machine is shared, ratios in one run
are what count.

Usage: .venv/bin/python bench/approach_bench.py [--repeat 200] [--peer-repeat 20] [--paper-repeat 3] [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import math
import os
import pstats
import statistics
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from mobika_server.geometry import wrap_angle
from mobika_server.mapping.costmap import LayeredCostmap
from mobika_server.mapping.costmap_grid import LETHAL, Costmap
from mobika_server.mapping.grid import OccupancyGrid
from mobika_server.mapping.map_io import load_map
from mobika_server.messages import Pose2D
from mobika_server.planning import compiled
from mobika_server.planning.approach import (
    EPS,
    TIE,
    ApproachConfig,
    plan_approach,
    sectors,
)
from mobika_server.planning.sight import line_of_sight
from mobika_server.planning.wavefront import Wavefront

ROOT = Path(__file__).resolve().parent.parent
NEIGHBOURS = [(dr, dc, math.hypot(dr, dc)) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc]
Scene = tuple[str, Pose2D, Pose2D, str]
SCENES: list[Scene] = [
    ("standing, robot behind", Pose2D(2.5, 5.3, 0.0), Pose2D(8.5, 4.95, 0.0), "standing"),
    ("sitting on the sofa", Pose2D(6.5, 5.3, 0.0), Pose2D(2.5, 0.62, math.pi / 2), "sitting"),
    ("sitting at the table", Pose2D(6.0, 3.6, 0.0), Pose2D(11.6, 1.3, math.pi / 2), "sitting"),
    ("lying in room 2", Pose2D(1.5, 5.3, 0.0), Pose2D(7.8, 8.0, 0.0), "lying"),
    ("standing, from the hall", Pose2D(17.5, 1.0, math.pi / 2), Pose2D(13.5, 5.3, math.pi), "standing"),
]

NEAR: list[Scene] = [  # the same persons, the robot 4 m away (towards where it stood above, on a free cell)
    ("standing, robot behind", Pose2D(4.51, 5.18, 0.0), Pose2D(8.5, 4.95, 0.0), "standing"),
    ("sitting on the sofa", Pose2D(5.1, 3.66, 0.0), Pose2D(2.5, 0.62, math.pi / 2), "sitting"),
    ("sitting at the table", Pose2D(8.07, 3.18, 0.0), Pose2D(11.6, 1.3, math.pi / 2), "sitting"),
    ("lying in room 2", Pose2D(3.98, 6.8, 0.0), Pose2D(7.8, 8.0, 0.0), "lying"),
    ("standing, from the hall", Pose2D(15.92, 2.11, math.pi / 2), Pose2D(13.5, 5.3, math.pi), "standing"),
]


def care_home_flat() -> Costmap:
    """The 400 × 400 flat described in the module docstring, as an inflated costmap."""
    grid = load_map(ROOT / "config" / "worlds" / "care_home.yaml")
    occ = np.zeros((400, 400), dtype=np.int8)
    occ[:220, :320] = grid.data
    occ[220:, :320] = grid.data[::-1][:180]
    occ[:, 312:] = 0
    occ[104:129, 306:312] = 0  # east door of the corridor
    occ[311:336, 306:312] = 0  # east door of the mirrored corridor
    for r0, r1, c0, c1 in ((60, 80, 340, 370), (180, 240, 350, 365), (300, 320, 330, 345), (120, 130, 380, 398)):
        occ[r0:r1, c0:c1] = 100
    occ[:2, :] = occ[-2:, :] = occ[:, -2:] = 100
    return LayeredCostmap(OccupancyGrid(occ, grid.resolution, grid.origin), 0.25).global_costmap()


def scipy_wavefront(
    free: np.ndarray,
    source: tuple[int, int],
    rows: np.ndarray,
    cols: np.ndarray,
    limit: float,
    slack: float,
) -> Wavefront:
    """Peer: scipy's Dijkstra on the whole map's 8-connected grid graph (built here), cut at ``limit`` [cells]."""
    h, w = free.shape
    ok = free.copy()
    ok[source] = True
    idx = np.arange(h * w).reshape(h, w)
    src, dst, weight = [], [], []
    for dr, dc, length in NEIGHBOURS:
        a = (slice(max(0, -dr), h - max(0, dr)), slice(max(0, -dc), w - max(0, dc)))
        b = (slice(max(0, dr), h - max(0, -dr)), slice(max(0, dc), w - max(0, -dc)))
        m = ok[a] & free[b]
        src.append(idx[a][m])
        dst.append(idx[b][m])
        weight.append(np.full(int(m.sum()), length))
    graph = coo_matrix((np.concatenate(weight), (np.concatenate(src), np.concatenate(dst))), shape=(h * w, h * w))
    dist = dijkstra(graph.tocsr(), indices=source[0] * w + source[1], limit=limit + 1e-9).reshape(h, w)
    return Wavefront(dist[rows, cols], h * w, 1)


def paper_plan(
    costmap: Costmap, robot: Pose2D, person: Pose2D, posture: str, cfg: ApproachConfig,
    preferred_distance: float | None = None,
) -> tuple[tuple[int, int] | None, Pose2D | None]:
    """Direct transcription of §IV: the chosen cell (row, col) and goal pose, or (None, None)."""
    cx, cy, mean, width = person.x, person.y, None, cfg.alpha_front_deg
    if posture == "sitting":
        mean, width = cfg.side_mean_deg, cfg.alpha_side_deg
    elif posture == "lying":
        cx, cy = cx - cfg.lying_offset * math.cos(person.theta), cy - cfg.lying_offset * math.sin(person.theta)
        mean, width = cfg.lying_mean_deg, cfg.lying_alpha_deg
    means = [0.0] if mean is None else [math.radians(mean), -math.radians(mean)]
    half = math.radians(width) / 2
    res, (ox, oy) = costmap.resolution, costmap.origin
    data = costmap.data
    h, w = data.shape
    seed_r, seed_c = math.floor((cy - oy) / res), math.floor((cx - ox) / res)
    rings = max(1, math.ceil((cfg.r_max - cfg.r_min) / res - 1e-9))
    area = []
    for k in range(rings):
        lo = cfg.r_min + k * res if k else cfg.r_min - EPS
        hi = cfg.r_min + (k + 1) * res
        n = math.ceil((hi if k < rings - 1 else cfg.r_max) / res) + 1
        for row in range(seed_r - n, seed_r + n + 1):
            for col in range(seed_c - n, seed_c + n + 1):
                if not (0 <= row < h and 0 <= col < w):
                    continue
                x, y = ox + (col + 0.5) * res, oy + (row + 0.5) * res
                r = math.hypot(x - cx, y - cy)
                if r < lo or (r >= hi if k < rings - 1 else r > cfg.r_max + EPS):
                    continue
                alpha = wrap_angle(math.atan2(y - cy, x - cx) - person.theta)
                error = min(abs(wrap_angle(alpha - m)) for m in means)
                if error <= half + EPS:
                    area.append((row, col, x, y, r, error))
    cells = [c for c in area if data[c[0], c[1]] < cfg.lethal_cost]
    rr, rc = math.floor((robot.y - oy) / res), math.floor((robot.x - ox) / res)
    if not cells or not (0 <= rr < h and 0 <= rc < w):
        return None, None
    far = max(math.hypot(c[0] - rr, c[1] - rc) for c in cells) * res
    limit = cfg.max_path_ratio * far + cfg.path_margin
    dist = lee_wavefront(data < cfg.lethal_cost, (rr, rc), limit / res + 1e-9)
    scored = []
    for row, col, x, y, r, error in cells:
        cells_l = dist[row * w + col]
        if not (cells_l < math.inf and cells_l * res <= limit + EPS):
            continue
        c_cm = int(data[row, col]) * cfg.m_cm
        c_path = cells_l * res * cfg.m_path
        c_dist = (r if preferred_distance is None else abs(r - preferred_distance)) * cfg.m_dist
        c_angle = error * cfg.m_angle
        scored.append((c_cm + c_path + c_dist + c_angle, row, col, x, y))
    if not scored:
        return None, None
    low = min(s[0] for s in scored)
    _, row, col, x, y = min((s for s in scored if s[0] <= low + TIE), key=lambda s: (s[1], s[2]))
    return (row, col), Pose2D(x, y, wrap_angle(math.atan2(cy - y, cx - x)))


def lee_wavefront(free: np.ndarray, source: tuple[int, int], limit: float) -> list[float]:
    """Lee's wavefront from ``source`` on a deque over the whole grid: flat list of lengths [cells]."""
    h, w = free.shape
    ok = free.ravel().tolist()
    dist = [math.inf] * (h * w)
    start = source[0] * w + source[1]
    dist[start] = 0.0
    queue, queued = deque([start]), bytearray(h * w)
    while queue:
        u = queue.popleft()
        queued[u] = 0
        row, col = divmod(u, w)
        du = dist[u]
        for dr, dc, length in NEIGHBOURS:
            r2, c2 = row + dr, col + dc
            if 0 <= r2 < h and 0 <= c2 < w:
                v = r2 * w + c2
                dv = du + length
                if ok[v] and dv < dist[v] and dv <= limit:
                    dist[v] = dv
                    if not queued[v]:
                        queued[v] = 1
                        queue.append(v)
    return dist


def loop_line_of_sight(
    view: np.ndarray, costmap: Costmap, rows: np.ndarray, cols: np.ndarray, center: tuple[float, float],
    cfg: ApproachConfig, feet: tuple[float, float] | None,
) -> np.ndarray:
    """The straightforward peer of ``line_of_sight``: the same blocking patches, then candidate by candidate and
    sample by sample (every quarter cell) in Python."""
    from scipy.ndimage import label

    res, (ox, oy) = costmap.resolution, costmap.origin
    labels, n = label(view, structure=np.ones((3, 3), dtype=bool))
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    big = sizes >= cfg.view_min_area / (res * res)
    big[0] = False
    blocking = big[labels]
    cc, cr = (center[0] - ox) / res - 0.5, (center[1] - oy) / res - 0.5
    fc, fr = ((feet[0] - ox) / res - 0.5, (feet[1] - oy) / res - 0.5) if feet else (0.0, 0.0)
    out = np.ones(len(rows), dtype=bool)
    for i, (r, c) in enumerate(zip(rows.tolist(), cols.tolist())):
        length = math.hypot(cr - r, cc - c)
        steps = math.ceil(float(np.hypot(cr - rows, cc - cols).max()) * 4.0) + 1
        for k in range(steps):
            u = k / (steps - 1)
            sr, sc = r + (cr - r) * u, c + (cc - c) * u
            if (1.0 - u) * length <= cfg.view_ignore_radius / res:
                continue
            if feet and math.hypot(sr - fr, sc - fc) <= cfg.view_feet_radius / res:
                continue
            if blocking[math.floor(sr + 0.5), math.floor(sc + 0.5)]:
                out[i] = False
                break
    return out


def timed(fn: Callable[[], object], repeat: int) -> tuple[list[float], object]:
    """Wall times [ms] of ``repeat`` calls and the last result."""
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return times, result


def p95(times: list[float]) -> float:
    return float(np.percentile(times, 95))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=200, help="runs of ours per scene")
    ap.add_argument("--peer-repeat", type=int, default=20, help="runs of the scipy peer per scene")
    ap.add_argument("--paper-repeat", type=int, default=3, help="runs of the paper transcription per scene")
    ap.add_argument("--profile", action="store_true", help="cProfile's top entries of the recompute (sight on)")
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f}; grid search: {compiled.name()}")
    costmap = care_home_flat()
    cfg = ApproachConfig(visibility=False)  # the paper's four terms, as the transcription computes them
    print(
        f"map {costmap.width}×{costmap.height} at {costmap.resolution} m, "
        f"{np.mean(costmap.data < cfg.lethal_cost):.0%} below lethal_cost {cfg.lethal_cost}"
    )
    print(f"{'scene':26} {'D [m]':>5} {'cand':>5} {'cells':>6} {'ours med/p95':>14} {'scipy med/p95':>14}"
          f" {'paper med/p95':>16} {'same cell':>9} {'max |Δl| [m]':>12}")
    everything: dict[str, list[float]] = {"ours": [], "scipy": [], "paper": []}
    agree = True
    for name, robot, person, posture in SCENES:
        args_ = (costmap, robot, person, posture, cfg)
        ours_t, ours = timed(lambda a=args_: plan_approach(*a), args.repeat)
        sp_t, sp = timed(lambda a=args_: plan_approach(*a, wavefront=scipy_wavefront), args.peer_repeat)
        pa_t, (pa_cell, _) = timed(lambda a=args_: paper_plan(*a), args.paper_repeat)
        cell = None if ours.best is None else (int(ours.rows[ours.best]), int(ours.cols[ours.best]))
        sp_cell = None if sp.best is None else (int(sp.rows[sp.best]), int(sp.cols[sp.best]))
        both = np.isfinite(ours.path_length) & np.isfinite(sp.path_length)
        same_reach = bool(np.array_equal(np.isfinite(ours.path_length), np.isfinite(sp.path_length)))
        dl = float(np.abs(ours.path_length[both] - sp.path_length[both]).max(initial=0.0)) if same_reach else math.inf
        same = cell == sp_cell == pa_cell
        agree &= same and dl < 1e-9
        for key, ts in (("ours", ours_t), ("scipy", sp_t), ("paper", pa_t)):
            everything[key] += ts
        dist = math.hypot(robot.x - person.x, robot.y - person.y)
        print(
            f"{name:26} {dist:5.1f} {ours.candidates:5d} {ours.searched:6d}"
            f" {statistics.median(ours_t):6.2f}/{p95(ours_t):6.2f} {statistics.median(sp_t):6.1f}/{p95(sp_t):6.1f}"
            f" {statistics.median(pa_t):7.1f}/{p95(pa_t):7.1f} {'yes' if same else 'NO':>9} {dl:12.1e}"
        )
    med = {k: statistics.median(v) for k, v in everything.items()}
    print(
        f"{'all scenes':26} {'':5} {'':5} {'':6} {med['ours']:6.2f}/{p95(everything['ours']):6.2f}"
        f" {med['scipy']:6.1f}/{p95(everything['scipy']):6.1f} {med['paper']:7.1f}/{p95(everything['paper']):7.1f}"
    )
    ratios = f"paper / ours = {med['paper'] / med['ours']:.0f}×, scipy / ours = {med['scipy'] / med['ours']:.1f}×"
    print(f"{ratios} (medians)")
    print("all three agree on the chosen cell" if agree else "DISAGREEMENT between the solvers")
    sight(costmap, cfg, args)


def sight(costmap: Costmap, cfg: ApproachConfig, args: argparse.Namespace) -> None:
    """The line-of-sight check: its share of a recompute, and the vectorised ray cast against a Python loop."""
    view = costmap.data >= LETHAL
    seeing = cfg.model_copy(update={"visibility": True})
    print(f"\n{'line of sight':26} {'cand':>5} {'hidden':>6} {'plan med':>9} {'+sight med':>10} {'cast med':>9}"
          f" {'loop med':>9} {'same':>5}")
    totals: dict[str, list[float]] = {"plan": [], "sight": [], "cast": [], "loop": []}
    same_all = True
    for name, robot, person, posture in SCENES:
        scene = (costmap, robot, person, posture)
        plan_t, _ = timed(lambda a=scene: plan_approach(*a, cfg), args.repeat)
        sight_t, plan = timed(lambda a=scene: plan_approach(*a, seeing, view=view), args.repeat)
        center = sectors(person, posture, seeing).center
        feet = None
        if posture == "sitting":
            feet = (person.x + seeing.view_feet_offset * math.cos(person.theta),
                    person.y + seeing.view_feet_offset * math.sin(person.theta))
        call = (view, costmap.resolution, costmap.origin, plan.rows, plan.cols, center, seeing, feet)
        cast_t, cast = timed(lambda c=call: line_of_sight(*c), args.repeat)
        loop_args = (view, costmap, plan.rows, plan.cols, center, seeing, feet)
        loop_t, loop = timed(lambda a=loop_args: loop_line_of_sight(*a), args.paper_repeat)
        same = bool(np.array_equal(cast, loop) and np.array_equal(cast, plan.visible))
        same_all &= same
        for key, ts in (("plan", plan_t), ("sight", sight_t), ("cast", cast_t), ("loop", loop_t)):
            totals[key] += ts
        print(f"{name:26} {plan.candidates:5d} {int((~plan.visible).sum()):6d} {statistics.median(plan_t):9.2f}"
              f" {statistics.median(sight_t):10.2f} {statistics.median(cast_t):9.3f} {statistics.median(loop_t):9.1f}"
              f" {'yes' if same else 'NO':>5}")
    med = {k: statistics.median(v) for k, v in totals.items()}
    print(f"recompute with / without the line of sight = {med['sight'] / med['plan']:.2f}×; "
          f"Python loop / vectorised ray cast = {med['loop'] / med['cast']:.0f}× (medians)")
    print("the ray casts agree cell for cell" if same_all else "DISAGREEMENT between the ray casts")
    daemon(costmap, view, seeing, args)


def daemon(costmap: Costmap, view: np.ndarray, seeing: ApproachConfig, args: argparse.Namespace) -> None:
    """The recompute as the daemon runs it (line of sight on) against the paper's transcription (its four terms),
    with the robot about 6 m and 4 m from the person; the paper's cell must be ours where every cell sees them."""
    print(f"\n{'line of sight on':26} {'D [m]':>5} {'ours med/max':>14} {'no ext. med':>11} {'paper med':>10}"
          f" {'same cell':>9}")
    for label, scenes in (("6 m", SCENES), ("4 m", NEAR)):
        ours_all, fallback_all, paper_all = [], [], []
        for name, robot, person, posture in scenes:
            scene = (costmap, robot, person, posture)
            ours_t, plan = timed(lambda a=scene: plan_approach(*a, seeing, view=view), args.repeat)
            with compiled.fallback():
                fallback_t, _ = timed(lambda a=scene: plan_approach(*a, seeing, view=view), args.peer_repeat)
            paper_t, (cell, _) = timed(lambda a=scene: paper_plan(*a, seeing), args.paper_repeat)
            ours_all += ours_t
            fallback_all += fallback_t
            paper_all += paper_t
            mine = None if plan.best is None else (int(plan.rows[plan.best]), int(plan.cols[plan.best]))
            same = "yes" if mine == cell else ("hidden" if not plan.visible.all() else "NO")
            print(f"{name:26} {math.hypot(robot.x - person.x, robot.y - person.y):5.1f}"
                  f" {statistics.median(ours_t):6.2f}/{max(ours_t):6.2f} {statistics.median(fallback_t):11.2f}"
                  f" {statistics.median(paper_t):10.1f} {same:>9}")
        med, top, paper = statistics.median(ours_all), max(ours_all), statistics.median(paper_all)
        fallback = statistics.median(fallback_all)
        print(f"robot {label} away: ours {med:.2f} ms median, {top:.2f} ms max; without the extension {fallback:.2f} ms;"
              f" paper {paper:.1f} ms; paper / ours = {paper / med:.0f}×, without / with = {fallback / med:.1f}×"
              " (medians)")
    if args.profile:
        prof = cProfile.Profile()
        prof.enable()
        for _ in range(20):
            for _, robot, person, posture in SCENES + NEAR:
                plan_approach(costmap, robot, person, posture, seeing, view=view)
        prof.disable()
        print("cProfile of the recompute, line of sight on, 20 × the 6 m and 4 m scenes (top entries by own time):")
        pstats.Stats(prof).sort_stats("tottime").print_stats(10)


if __name__ == "__main__":
    main()
