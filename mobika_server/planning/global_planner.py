"""Cost-aware optimal global planner on a costmap: 8-connected grid, NavFn/Smac 2D cost model, smoothed output."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydantic import Field

from mobika_server.config_base import Section
from mobika_server.errors import MobikaError
from mobika_server.mapping.costmap_grid import INSCRIBED, LETHAL, NO_INFORMATION, Costmap
from mobika_server.messages import Pose2D
from mobika_server.planning import compiled
from mobika_server.planning.path_keep import keep_if_cheap
from mobika_server.planning.smoothing import SmoothingConfig, headings, smooth_path

SQRT2 = math.sqrt(2.0)
MAX_TRAVERSABLE = 252


class NoPathError(MobikaError):
    """No plan: ``reason`` is one of start/goal outside map, start/goal in obstacle, no path."""

    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason
        self.detail = detail


class PlannerConfig(Section):
    """Global planner options; a cell costs neutral_cost + cost_weight * costmap / 252 per cell step."""

    neutral_cost: float = Field(50.0, gt=0.0, le=1000.0, description="cost of one step through free space (NavFn)")
    cost_weight: float = Field(
        200.0, ge=0.0, le=100000.0, description="extra step cost at costmap 252 (NavFn COST_FACTOR 0.8 x 252 ~ 200)"
    )
    lethal_cost: int = Field(
        INSCRIBED, ge=1, le=NO_INFORMATION, description="costmap value from which the robot centre may not enter"
    )
    allow_unknown: bool = Field(False, description="plan through unknown (255) cells at the highest traversable cost")
    goal_tolerance: float = Field(
        0.5, ge=0.0, le=5.0, description="[m] a goal in an obstacle moves to the nearest free cell within this radius"
    )
    start_escape: float = Field(
        0.35, ge=0.0, le=2.0, description="[m] from a start on an inscribed cell, paths may cross the inscribed (not "
        "lethal) cells this close to it at the highest traversable cost, as the controller lets the robot; 0: refuse"
    )
    keep_ratio: float = Field(
        0.1, ge=0.0, le=10.0, description="a replan keeps the path being followed (to the same goal) while it stays "
        "passable and costs at most this part more than the new best, plus keep_slack: replans from a robot that has "
        "turned, and marks that come and go as the cameras look round, flipped drives between two ways round an "
        "obstacle; with keep_slack 0 too: always the new best"
    )
    keep_slack: float = Field(0.3, ge=0.0, le=10.0, description="[m of free travel] added to keep_ratio's allowance")
    keep_offset: float = Field(
        0.3, ge=0.0, le=5.0, description="[m] a path is kept only while the robot is this near it"
    )
    smoothing: SmoothingConfig = Field(default_factory=SmoothingConfig)


@dataclass(frozen=True, slots=True)
class Path:
    """A plan in the costmap frame: (N, 2) points [m], headings [rad], length [m], cost [m of free travel]."""

    points: np.ndarray
    headings: np.ndarray
    length: float
    cost: float


def cell_costs(costmap: Costmap, cfg: PlannerConfig) -> np.ndarray:
    """Per-cell step cost (float64, [row, col]); inf where the robot centre may not go."""
    lut = cfg.neutral_cost + cfg.cost_weight * np.minimum(np.arange(256), MAX_TRAVERSABLE) / MAX_TRAVERSABLE
    lut[cfg.lethal_cost :] = np.inf
    lut[NO_INFORMATION] = cfg.neutral_cost + cfg.cost_weight if cfg.allow_unknown else np.inf
    return lut[np.asarray(costmap.data, dtype=np.uint8)]


def plan(
    costmap: Costmap,
    start: Pose2D | tuple[float, float],
    goal: Pose2D | tuple[float, float],
    cfg: PlannerConfig | None = None,
    current: Path | None = None,
) -> Path:
    """Minimum-cost path from ``start`` to ``goal`` (map frame [m]); raises :class:`NoPathError`. With the path
    being followed (``current``), that path's remainder instead while it is about as cheap (cfg.keep_ratio)."""
    cfg = cfg or PlannerConfig()
    costs = cell_costs(costmap, cfg)
    sx, sy = _xy(start)
    gx, gy = _xy(goal)
    s_cell = _cell(costmap, sx, sy, "start")
    escape = not math.isfinite(costs[s_cell]) and costmap.data[s_cell] < LETHAL and cfg.start_escape > 0
    if not math.isfinite(costs[s_cell]) and not escape:
        raise NoPathError("start in obstacle", f"({sx:.2f}, {sy:.2f}) has cost {costmap.data[s_cell]}")
    g_cell = _cell(costmap, gx, gy, "goal")
    end = (gx, gy)
    if not math.isfinite(costs[g_cell]):  # on the costs as they are: a goal in the start's escape zone moves too
        g_cell = _nearest_free(costmap, costs, gx, gy, cfg.goal_tolerance)
        wx, wy = costmap.cell_to_world(g_cell[0], g_cell[1])
        end = (float(wx), float(wy))
    if escape:
        rows, cols, zone = costmap.escape_zone(*s_cell, cfg.start_escape)
        window = costs[rows, cols]  # a view: the zone's inscribed cells become traversable at the highest cost
        window[zone & ~np.isfinite(window)] = cfg.neutral_cost + cfg.cost_weight
    cells, raw = search(costs, s_cell, g_cell)
    x, y = costmap.cell_to_world(cells[:, 0], cells[:, 1])
    points = np.column_stack((x, y))
    points[0], points[-1] = (sx, sy), end
    points = smooth_path(costmap, costs, points, cfg.smoothing)
    yaw = goal.theta if isinstance(goal, Pose2D) else None
    length = float(np.hypot(*np.diff(points, axis=0).T).sum())
    if current is not None and isinstance(start, Pose2D) and not escape and (cfg.keep_ratio or cfg.keep_slack):
        kept = keep_if_cheap(costmap, costs, current.points, points, start, yaw, cfg.neutral_cost,
                             cfg.keep_ratio, cfg.keep_slack, cfg.keep_offset)
        if kept is not None:
            return Path(*kept)
    return Path(points, headings(points, yaw), length, raw * costmap.resolution / cfg.neutral_cost)


def search(costs: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> tuple[np.ndarray, float]:
    """Optimal 8-connected path of (row, col) cells and its cost; a step costs length [cells] x entered cell's cost.

    With the compiled extension: A* with the octile distance x the smallest cell cost as its heuristic
    (``_gridsearch.c``). Without it, a bidirectional label-setting search vectorised with numpy: each round settles,
    on both sides at once, every open cell within one cheapest step of the smallest open distance (no step costs
    less, so all of them are final); its Python-level rounds number about half the path's cost in cheapest steps.
    """
    start, goal = (int(start[0]), int(start[1])), (int(goal[0]), int(goal[1]))
    for what, cell in (("start", start), ("goal", goal)):
        if not math.isfinite(costs[cell]):
            raise NoPathError(f"{what} in obstacle", f"cell {cell} is not traversable")
    delta = float(costs.min())
    if not delta > 0.0:
        raise ValueError("cell costs must be positive")
    if start == goal:
        return np.array([start, goal], dtype=np.int64), 0.0
    if compiled.gridsearch is not None:
        best, path = compiled.gridsearch.astar(np.ascontiguousarray(costs, dtype=np.float64), start, goal, delta)
        flat_cells = np.frombuffer(path, dtype=np.int64)
        width = costs.shape[1]
        cells = np.column_stack((flat_cells // width, flat_cells % width))
    else:
        best, cells = _bidirectional(costs, start, goal, delta)
    if best == math.inf:
        raise NoPathError("no path", f"cell {goal} is not reachable from {start}")
    return cells, best


def _bidirectional(
    costs: np.ndarray, start: tuple[int, int], goal: tuple[int, int], delta: float
) -> tuple[float, np.ndarray]:
    """The numpy search of :func:`search` on a padded copy of ``costs``: its cost (inf if none) and cells."""
    rows, cols = costs.shape
    width = cols + 2
    padded = np.full((rows + 2, width), np.inf)
    padded[1:-1, 1:-1] = costs
    s = (start[0] + 1) * width + start[1] + 1
    t = (goal[0] + 1) * width + goal[1] + 1
    offsets = np.array([1, -1, width, -width, width + 1, width - 1, -width + 1, -width - 1])
    with np.errstate(invalid="ignore"):
        best, meet, parent = _meet(padded.ravel(), s, t, offsets, delta)
    if best == math.inf:
        return best, np.zeros((0, 2), dtype=np.int64)
    n = padded.size
    step = offsets.tolist()
    chain = [meet]
    while chain[-1] != s:
        chain.append(chain[-1] - step[parent[chain[-1]]])
    chain.reverse()
    node = meet + n
    while node != t + n:
        node -= step[parent[node]]
        chain.append(node - n)
    flat_cells = np.array(chain, dtype=np.int64)
    return best, np.column_stack((flat_cells // width - 1, flat_cells % width - 1))


def _meet(flat: np.ndarray, s: int, t: int, offsets: np.ndarray, delta: float) -> tuple[float, int, np.ndarray]:
    """Run both searches on the padded flat grid; node i < n is cell i seen from s, n + i is cell i seen from t.

    Returns the optimal cost (inf if none), the meeting cell and the direction index each node was reached by.
    """
    n = flat.size
    lengths = np.array([1.0, 1.0, 1.0, 1.0, SQRT2, SQRT2, SQRT2, SQRT2])
    dist = np.full(2 * n, np.inf)
    dist[s] = dist[t + n] = 0.0
    parent = np.zeros(2 * n, np.int8)
    tag = np.empty(2 * n, np.int32)
    ramp = np.arange(4096, dtype=np.int32)
    open_node, open_dist = np.array([s, t + n]), np.zeros(2)
    best, meet, rounds = math.inf, -1, 0
    while open_node.size:
        low = float(open_dist.min())
        if best <= 2.0 * low:
            break
        rounds += 1
        if best == math.inf and rounds % 4 == 0 and not ((open_node < n).any() and (open_node >= n).any()):
            break
        take = open_dist < low + delta
        rest = ~take
        u, du = open_node.compress(take), open_dist.compress(take)
        open_node, open_dist = open_node.compress(rest), open_dist.compress(rest)
        current = du == dist.take(u)
        u, du = u.compress(current), du.compress(current)
        back = u >= n
        cell = u - n * back
        into = cell[:, None] + offsets
        step_cost = flat.take(into)
        step_cost *= ~back[:, None]  # from t the step pays the cell it leaves; NaN (never smaller) if it enters a wall
        step_cost += (flat.take(cell) * back)[:, None]
        dv = (du[:, None] + lengths * step_cost).ravel()
        v = (into + (n * back)[:, None]).ravel()
        pos = np.flatnonzero(dv < dist.take(v))
        v, dv = v.take(pos), dv.take(pos)
        np.minimum.at(dist, v, dv)
        won = dv == dist.take(v)
        v, dv, pos = v.compress(won), dv.compress(won), pos.compress(won)
        if v.size > ramp.size:
            ramp = np.arange(2 * v.size, dtype=np.int32)
        tag[v] = ramp[: v.size]
        first = tag.take(v) == ramp[: v.size]
        v, dv = v.compress(first), dv.compress(first)
        parent[v] = pos.compress(first) & 7
        if v.size:
            total = dv + dist.take((v + n) % (2 * n))
            k = int(total.argmin())
            if total[k] < best:
                best, meet = float(total[k]), int(v[k]) % n
        open_node = np.concatenate((open_node, v))
        open_dist = np.concatenate((open_dist, dv))
    return best, meet, parent


def _xy(p: Pose2D | tuple[float, float]) -> tuple[float, float]:
    if isinstance(p, Pose2D):
        return float(p.x), float(p.y)
    return float(p[0]), float(p[1])


def _cell(costmap: Costmap, x: float, y: float, what: str) -> tuple[int, int]:
    row, col = costmap.world_to_cell(x, y)
    if not (math.isfinite(x) and math.isfinite(y)) or not costmap.in_bounds(row, col):
        raise NoPathError(f"{what} outside map", f"({x:.2f}, {y:.2f}) is not on the costmap")
    return int(row), int(col)


def _nearest_free(costmap: Costmap, costs: np.ndarray, x: float, y: float, radius: float) -> tuple[int, int]:
    """The traversable cell nearest to (x, y) [m] within ``radius`` [m]."""
    row, col = (int(v) for v in costmap.world_to_cell(x, y))
    r = math.ceil(radius / costmap.resolution)
    r0, r1 = max(0, row - r), min(costmap.height, row + r + 1)
    c0, c1 = max(0, col - r), min(costmap.width, col + r + 1)
    rr, cc = np.mgrid[r0:r1, c0:c1]
    wx, wy = costmap.cell_to_world(rr, cc)
    d = np.hypot(wx - x, wy - y)
    d[~np.isfinite(costs[r0:r1, c0:c1]) | (d > radius)] = np.inf
    if not d.size or not np.isfinite(d.min()):
        raise NoPathError(
            "goal in obstacle", f"({x:.2f}, {y:.2f}) has cost {costmap.data[row, col]}, no free cell within {radius} m"
        )
    k = np.unravel_index(int(d.argmin()), d.shape)
    return int(rr[k]), int(cc[k])
