"""Global planner speed: start→goal plans on a real ROS map and on synthetic ones, against peers in this process.

Maps (costmap_2d inflation: inscribed 0.25 m, radius 0.55 m, scaling 3/m): willow, the Willow Garage office
(tests/data/maps, a real map built from laser data, 566×608 at 0.1 m) upsampled to 0.05 m (1216×1132) through the
daemon's layered costmap (unknown cells stay unknown: not traversable), with 20 long queries (seeded random pairs
of its largest free area at least half the map's diagonal apart); a synthetic office (rooms off corridors,
furniture, 0.05 m cells) of 400×400 and 1000×1000 cells, and the bundled care home upsampled 4× (0.0125 m cells,
880×1280), each with a long query (free cells nearest two opposite corners) and a medium one (centre → a third of
the way). Every solver gets the planner's per-cell costs (neutral + weight·cost/252, inf = blocked):

- ours: ``search`` (the grid search: the compiled A* of ``_gridsearch.c`` when built) and ``plan`` (cell costs
  from the uint8 costmap + search + smoothing); ``search`` without the extension (the numpy bidirectional search);
- scipy.sparse.csgraph.dijkstra on the same directed 8-connected graph, prebuilt, with an oracle early exit
  (``limit`` = the optimal cost, which a planner does not know beforehand), prebuilt without it, and with the
  graph build included (the costmap changes between plans, so a planner would pay it every time);
- skimage.graph.MCP_Geometric on the same cell costs (its edges average the two cells, so costs differ slightly),
  if scikit-image is installed;
- a straightforward pure-Python A* (heapq on flat indices, octile heuristic × neutral cost) on the same graph.

Prints the median [ms] of each and its ratio to our search (> 1: ours is faster); checks that ours, scipy and the
heapq A* agree on the optimal cost. ``--profile`` adds cProfile's top entries for our search on willow.

Usage: .venv/bin/python bench/planner_bench.py [--repeat 5] [--budget 3.0] [--queries 20] [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import heapq
import math
import os
import pstats
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from mobika_server.mapping.costmap import CostmapConfig, LayeredCostmap
from mobika_server.mapping.costmap_grid import Costmap
from mobika_server.mapping.grid import OccupancyGrid
from mobika_server.mapping.inflation import inflate
from mobika_server.mapping.map_io import load_map
from mobika_server.planning import compiled
from mobika_server.planning.global_planner import PlannerConfig, cell_costs, plan, search

try:
    from skimage.graph import MCP_Geometric
except ImportError:  # the [bench] extra is optional: that peer is left out
    MCP_Geometric = None

ROOT = Path(__file__).resolve().parent.parent
WILLOW = ROOT / "tests" / "data" / "maps" / "willow-2010-02-18-0.10.yaml"
CFG = PlannerConfig()


def office(n: int, res: float = 0.05, seed: int = 0) -> np.ndarray:
    """Walls of an n×n office: 2 m corridors every 10 m, 3–6 m rooms on both sides with 0.9 m doors, furniture."""
    rng = np.random.default_rng(seed)

    def c(m: float) -> int:
        return round(m / res)

    g = np.zeros((n, n), bool)
    t, side = 2, c(2.0)
    g[:t, :] = g[-t:, :] = g[:, :t] = g[:, -t:] = True
    g[:, side : side + t] = g[:, n - side - t : n - side] = True
    for y0 in range(0, n - c(4), c(10)):
        corr0, corr1 = y0 + c(4), y0 + c(6)
        g[corr0 : corr0 + t, side : n - side] = True
        g[corr1 : min(corr1 + t, n), side : n - side] = True
        for x in (side, n - side - t):
            g[corr0 + t : min(corr1, n - t), x : x + t] = False
        for ry0, ry1, door_y in ((y0, corr0, corr0), (corr1 + t, min(y0 + c(10), n - t), corr1)):
            if ry1 - ry0 < c(2):
                continue
            x = side
            while x < n - side - c(2):
                x2 = min(x + c(rng.uniform(3.0, 6.0)), n - side - t)
                g[ry0:ry1, x2 : x2 + t] = True
                if door_y < n - t:
                    d = int(rng.integers(x + c(0.3), max(x + c(0.4), x2 - c(1.2))))
                    g[door_y : door_y + t, d : d + c(0.9)] = False
                for _ in range(2):
                    fx = int(rng.integers(x + c(0.6), max(x + c(0.7), x2 - c(1.4))))
                    fy = int(rng.integers(ry0 + c(0.6), max(ry0 + c(0.7), ry1 - c(1.6))))
                    g[fy : fy + c(0.8), fx : fx + c(0.8)] = True
                x = x2
    return g


def costmap_of(walls: np.ndarray, res: float) -> Costmap:
    return Costmap(inflate(walls, res, 0.25, 0.55, 3.0), res)


def care_home_x4() -> Costmap:
    grid = load_map(ROOT / "config" / "worlds" / "care_home.yaml")
    walls = np.kron(grid.data >= 65, np.ones((4, 4), bool))
    return Costmap(inflate(walls, grid.resolution / 4, 0.25, 0.55, 3.0), grid.resolution / 4, grid.origin[:2])


def willow() -> Costmap:
    """The Willow Garage map at 0.05 m (each 0.1 m cell split in four) through the layered costmap."""
    grid = load_map(WILLOW)
    fine = OccupancyGrid(np.kron(grid.data, np.ones((2, 2), np.int8)), grid.resolution / 2, grid.origin)
    return LayeredCostmap(fine, 0.25, CostmapConfig(track_unknown=True)).global_costmap()


def long_queries(costs: np.ndarray, n: int, seed: int = 1) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """``n`` seeded random pairs of cells of the largest traversable area, at least half the diagonal apart."""
    from scipy.ndimage import label

    labels, _ = label(np.isfinite(costs), structure=np.ones((3, 3), bool))
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    free = np.argwhere(labels == sizes.argmax())
    rng = np.random.default_rng(seed)
    out: list[tuple[tuple[int, int], tuple[int, int]]] = []
    while len(out) < n:
        a, b = free[rng.integers(len(free))], free[rng.integers(len(free))]
        if math.hypot(*(a - b)) >= 0.5 * math.hypot(*costs.shape):
            out.append(((int(a[0]), int(a[1])), (int(b[0]), int(b[1]))))
    return out


def bench_willow(n: int, profile: bool) -> None:
    """Our search against scipy's prebuilt Dijkstra with and without the oracle early exit, over ``n`` queries."""
    costmap = willow()
    costs = cell_costs(costmap, CFG)
    graph = build_graph(costs)
    w = costs.shape[1]
    print(f"\nwillow: {costs.shape[0]}×{w} at {costmap.resolution} m, {np.isfinite(costs).mean():.0%} traversable,"
          f" {n} long queries")
    ours, numpy_, oracle, full, agree = [], [], [], [], 0
    for a, b in long_queries(costs, n):
        t0 = time.perf_counter()
        _, cost = search(costs, a, b)
        t1 = time.perf_counter()
        with compiled.fallback():
            _, numpy_cost = search(costs, a, b)
        t2 = time.perf_counter()
        ref = dijkstra(graph, indices=a[0] * w + a[1], limit=cost * (1 + 1e-9))[b[0] * w + b[1]]
        t3 = time.perf_counter()
        dijkstra(graph, indices=a[0] * w + a[1])
        t4 = time.perf_counter()
        ours.append(t1 - t0)
        numpy_.append(t2 - t1)
        oracle.append(t3 - t2)
        full.append(t4 - t3)
        agree += math.isclose(cost, ref, rel_tol=1e-9) and math.isclose(numpy_cost, ref, rel_tol=1e-9)
    print(f"  optimal cost agrees with scipy on {agree} of {n} queries (both of our searches)")
    base = statistics.median(ours)
    for what, times in ((f"ours: search ({compiled.name()})", ours), ("ours without the extension (numpy)", numpy_),
                        ("scipy dijkstra prebuilt, oracle exit", oracle), ("scipy dijkstra prebuilt, no exit", full)):
        med = statistics.median(times)
        print(f"    {what:<38} {med * 1e3:9.1f} ms   ×{med / base:6.2f}   (max {max(times) * 1e3:.1f} ms)")
    if profile:
        prof = cProfile.Profile()
        prof.enable()
        for a, b in long_queries(costs, n)[:5]:
            search(costs, a, b)
        prof.disable()
        print("  cProfile of our search over 5 of those queries (top entries by own time):")
        pstats.Stats(prof).sort_stats("tottime").print_stats(8)


def queries(costmap: Costmap) -> dict[str, tuple[tuple[int, int], tuple[int, int]]]:
    free = np.argwhere(costmap.data == 0)
    h, w = costmap.data.shape

    def near(r: float, c: float) -> tuple[int, int]:
        k = int(np.argmin((free[:, 0] - r * h) ** 2 + (free[:, 1] - c * w) ** 2))
        return int(free[k, 0]), int(free[k, 1])

    return {"long": (near(0.05, 0.05), near(0.95, 0.95)), "medium": (near(0.5, 0.5), near(0.5 + 1 / 3, 0.5))}


def build_graph(costs: np.ndarray):
    """The directed 8-connected graph: edge u→v weighs step length [cells] × costs[v]."""
    h, w = costs.shape
    idx = np.arange(h * w).reshape(h, w)
    ok = np.isfinite(costs)
    src, dst, weight = [], [], []
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr or dc:
                a = (slice(max(0, -dr), h - max(0, dr)), slice(max(0, -dc), w - max(0, dc)))
                b = (slice(max(0, dr), h - max(0, -dr)), slice(max(0, dc), w - max(0, -dc)))
                m = ok[a] & ok[b]
                src.append(idx[a][m])
                dst.append(idx[b][m])
                weight.append(math.hypot(dr, dc) * costs[b][m])
    n = h * w
    return coo_matrix((np.concatenate(weight), (np.concatenate(src), np.concatenate(dst))), shape=(n, n)).tocsr()


def heapq_astar(costs: np.ndarray, start: tuple[int, int], goal: tuple[int, int], neutral: float) -> float:
    """Textbook A*: binary heap, flat indices on a padded grid, per-cell costs as a Python list."""
    h, w = costs.shape
    width = w + 2
    padded = np.full((h + 2, width), np.inf)
    padded[1:-1, 1:-1] = costs
    cost = np.where(np.isfinite(padded), padded, 0.0).ravel().tolist()
    s, t = (start[0] + 1) * width + start[1] + 1, (goal[0] + 1) * width + goal[1] + 1
    gr, gc = divmod(t, width)
    g = [math.inf] * len(cost)
    closed = bytearray(len(cost))
    g[s] = 0.0
    r2 = math.sqrt(2.0)
    moves = [(1, 1.0), (-1, 1.0), (width, 1.0), (-width, 1.0)] + [
        (o, r2) for o in (width + 1, width - 1, 1 - width, -1 - width)
    ]
    heap = [(0.0, s)]
    while heap:
        _, u = heapq.heappop(heap)
        if u == t:
            return g[t]
        if closed[u]:
            continue
        closed[u] = 1
        gu = g[u]
        for off, length in moves:
            v = u + off
            c = cost[v]
            if c and not closed[v]:
                nv = gu + length * c
                if nv < g[v]:
                    g[v] = nv
                    r, col = divmod(v, width)
                    dx, dy = abs(col - gc), abs(r - gr)
                    heapq.heappush(heap, (nv + neutral * (dx + dy + (r2 - 2.0) * min(dx, dy)), v))
    return math.inf


def timed(fn: Callable[[], object], repeat: int, budget: float) -> tuple[float, object, int]:
    """Median wall time [ms] over up to ``repeat`` runs (fewer if they exceed ``budget`` [s] in total)."""
    times, result, spent = [], None, 0.0
    while len(times) < repeat and (not times or spent < budget):
        t0 = time.perf_counter()
        result = fn()
        dt = time.perf_counter() - t0
        times.append(dt)
        spent += dt
    return statistics.median(times) * 1e3, result, len(times)


def bench(name: str, costmap: Costmap, repeat: int, budget: float) -> None:
    costs = cell_costs(costmap, CFG)
    h, w = costs.shape
    t0 = time.perf_counter()
    graph = build_graph(costs)
    build_ms = (time.perf_counter() - t0) * 1e3
    print(
        f"\n{name}: {h}×{w} = {h * w / 1e6:.2f} M cells, {np.isfinite(costs).mean():.0%} traversable,"
        f" scipy graph build {build_ms:.0f} ms ({graph.nnz / 1e6:.1f} M edges)"
    )
    for label, (a, b) in queries(costmap).items():
        run_query(label, costmap, costs, graph, a, b, repeat, budget)


def run_query(
    label: str,
    costmap: Costmap,
    costs: np.ndarray,
    graph,
    a: tuple[int, int],
    b: tuple[int, int],
    repeat: int,
    budget: float,
) -> None:
    w = costs.shape[1]
    wa, wb = costmap.cell_to_world(*a), costmap.cell_to_world(*b)
    start, goal = (float(wa[0]), float(wa[1])), (float(wb[0]), float(wb[1]))
    mcp_costs = np.where(np.isfinite(costs), costs, -1.0)
    ours, (cells, cost), _ = timed(lambda: search(costs, a, b), repeat, budget)
    with compiled.fallback():
        numpy_, (_, numpy_cost), _ = timed(lambda: search(costs, a, b), repeat, budget)
    full, path, _ = timed(lambda: plan(costmap, start, goal, CFG), repeat, budget)
    source, target = a[0] * w + a[1], b[0] * w + b[1]
    oracle, ref, _ = timed(lambda: dijkstra(graph, indices=source, limit=cost * (1 + 1e-9))[target], repeat, budget)
    dij, _, _ = timed(lambda: dijkstra(graph, indices=source)[target], repeat, budget)
    built, _, _ = timed(lambda: dijkstra(build_graph(costs), indices=source), repeat, budget)
    slow, astar_cost, runs = timed(lambda: heapq_astar(costs, a, b, CFG.neutral_cost), repeat, budget)
    agree = all(math.isclose(cost, c, rel_tol=1e-9) for c in (ref, astar_cost, numpy_cost))
    mcp_note, rows = " (scikit-image not installed: no MCP_Geometric)", []
    if MCP_Geometric is not None:
        mcp, mcp_cost, _ = timed(lambda: MCP_Geometric(mcp_costs).find_costs([a], [b])[0][b], repeat, budget)
        mcp_note, rows = f" (MCP_Geometric {mcp_cost / cost - 1:+.2%})", [("skimage MCP_Geometric", mcp)]
    print(
        f"  {label} query {a}→{b}: path {path.length:.1f} m, {len(cells)} cells;"
        f" optimal cost agrees with scipy, heapq A* and ours without the extension: {'yes' if agree else 'NO'}{mcp_note}"
    )
    rows = [
        (f"ours: search ({compiled.name()})", ours),
        ("ours without the extension (numpy)", numpy_),
        ("ours: plan (costs+search+smoothing)", full),
        ("scipy dijkstra prebuilt, oracle exit", oracle),
        ("scipy dijkstra, graph prebuilt", dij),
        ("scipy graph build + dijkstra", built),
        *rows,
        (f"heapq A* (pure Python, n={runs})", slow),
    ]
    for what, ms in rows:
        print(f"    {what:<38} {ms:9.1f} ms   ×{ms / ours:6.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs per figure (median)")
    ap.add_argument("--budget", type=float, default=3.0, help="[s] stop repeating a slow peer after this")
    ap.add_argument("--queries", type=int, default=20, help="long queries on willow")
    ap.add_argument("--profile", action="store_true", help="cProfile's top entries for our search on willow")
    args = ap.parse_args()
    print(f"ratio = peer time / our search time (> 1: ours is faster); load average {os.getloadavg()[0]:.2f};"
          f" grid search: {compiled.name()}")
    bench_willow(args.queries, args.profile)
    bench("office 400", costmap_of(office(400), 0.05), args.repeat, args.budget)
    bench("office 1000", costmap_of(office(1000), 0.05), args.repeat, args.budget)
    bench("care home ×4", care_home_x4(), args.repeat, args.budget)


if __name__ == "__main__":
    main()
