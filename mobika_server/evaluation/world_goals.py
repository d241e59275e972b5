"""Goals on any world: the free cells the robot can reach from where it stands, and seeded far goals among them."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from ..grid_transforms import label
from ..mapping.costmap_grid import FREE_SPACE, INSCRIBED, LETHAL, Costmap
from ..mapping.inflation import inflate_costmap
from ..messages import Pose2D
from ..planning.global_planner import PlannerConfig, cell_costs
from ..sim.shapes import rasterise


def reachable_free(
    costmap: Costmap, x: float, y: float, max_cost: int = FREE_SPACE, planner: PlannerConfig | None = None
) -> np.ndarray:
    """(x, y) [m] of the cells with no cost (beyond every inflation; with ``max_cost``, that cost at most) that the
    robot's centre can reach from (x, y) through the cells the global planner may enter (its own cost model,
    ``planner``: below INSCRIBED by default; 8-connected, as it searches); empty if (x, y) itself is not such a
    cell."""
    rows, cols = np.nonzero(reachable(costmap, x, y, planner) & (costmap.data <= max_cost))
    xs, ys = costmap.cell_to_world(rows, cols)
    return np.column_stack((xs, ys))


def reachable(costmap: Costmap, x: float, y: float, planner: PlannerConfig | None = None) -> np.ndarray:
    """Mask of the cells the robot's centre can reach from (x, y) [m] through the cells the global planner may
    enter (its cost model, ``planner``; 8-connected); all False if (x, y) itself is not such a cell."""
    passable = np.isfinite(cell_costs(costmap, planner or PlannerConfig()))
    r, c = (int(v) for v in costmap.world_to_cell(x, y))
    h, w = passable.shape
    if not (0 <= r < h and 0 <= c < w) or not passable[r, c]:
        return np.zeros_like(passable)
    parts, _ = label(passable, diagonal=True)
    return parts == parts[r, c]


def with_furniture(
    combined: Costmap, polygons: Iterable[np.ndarray], inscribed: float, inflation: float, scaling: float
) -> Costmap:
    """The costmap as the robot's sensors will make it once they have seen the furniture: the layers merged before
    inflation (``combined``) with every cell an object part covers, at any height, lethal (the depth camera sees a
    bed's mattress or a table's top that the lidar plane passes under), inflated as the costmap inflates
    (``inscribed``, ``inflation`` [m], ``scaling`` [1/m])."""
    lethal = combined.data == LETHAL
    rasterise(lethal, combined.resolution, (float(combined.origin[0]), float(combined.origin[1])), polygons)
    data = np.where(lethal, np.uint8(LETHAL), combined.data)
    return Costmap(inflate_costmap(data, combined.resolution, inscribed, inflation, scaling), combined.resolution,
                   combined.origin)


def far_goals(cells: np.ndarray, start: Pose2D, n: int, rng: np.random.Generator, candidates: int = 64) -> list[Pose2D]:
    """``n`` goals, each the farthest (straight line) of ``candidates`` seeded cells from the previous goal (the
    first from ``start``), with a seeded heading; the last goal is back at the start."""
    if n < 1 or len(cells) == 0:
        return []
    out, here = [], (start.x, start.y)
    for _ in range(n - 1):
        pick = cells[rng.integers(len(cells), size=min(candidates, len(cells)))]
        k = int(np.argmax(np.hypot(pick[:, 0] - here[0], pick[:, 1] - here[1])))
        here = (float(pick[k, 0]), float(pick[k, 1]))
        out.append(Pose2D(here[0], here[1], float(rng.uniform(-math.pi, math.pi))))
    out.append(start)
    return out


def stand_or_fallback(
    costmap: Costmap, start: Pose2D, persons: list[tuple[float, float]], clearance: float, reach: float
) -> Pose2D:
    """``start`` if the robot's centre can stand there (below INSCRIBED); else the free cell nearest to it, at least
    ``clearance`` [m] from every person, in the part of the costmap that has free cells within ``reach`` [m] of
    every person (so the robot can get to each of them from it). ValueError if there is none."""
    data = costmap.data
    r0, c0 = (int(v) for v in costmap.world_to_cell(start.x, start.y))
    h, w = data.shape
    if 0 <= r0 < h and 0 <= c0 < w and data[r0, c0] < INSCRIBED:
        return start
    parts, n = label(data < INSCRIBED, diagonal=True)
    rows, cols = np.nonzero(data == FREE_SPACE)
    xs, ys = costmap.cell_to_world(rows, cols)
    part = parts[rows, cols]
    ok = np.ones(n + 1, dtype=bool)
    ok[0] = False
    near = np.full(xs.shape, np.inf)
    for px, py in persons:
        d = np.hypot(xs - px, ys - py)
        near = np.minimum(near, d)
        touches = np.zeros(n + 1, dtype=bool)
        touches[np.unique(part[d <= reach])] = True
        ok &= touches
    pick = ok[part] & (near >= clearance)
    if not pick.any():
        raise ValueError("no free cell reaches every person; give the world a [start] the robot can stand at")
    k = np.flatnonzero(pick)[int(np.argmin(np.hypot(xs[pick] - start.x, ys[pick] - start.y)))]
    return Pose2D(float(xs[k]), float(ys[k]), start.theta)


LYING_HALF = (0.85, 0.2)  # [m] half length and half width of a simulated lying body (sim/body.py)


def body_distance(xs: np.ndarray, ys: np.ndarray, person: tuple[float, float, float]) -> np.ndarray:
    """Distance [m] from points (x, y) to the footprint of a lying body at ``person`` (x, y, head towards theta):
    a 1.7 x 0.4 m rectangle centred on (x, y); 0 inside it."""
    px, py, th = person
    c, s = math.cos(th), math.sin(th)
    dx, dy = np.asarray(xs) - px, np.asarray(ys) - py
    along, across = np.abs(c * dx + s * dy), np.abs(-s * dx + c * dy)
    return np.hypot(np.maximum(along - LYING_HALF[0], 0.0), np.maximum(across - LYING_HALF[1], 0.0))


def beside_lying(cells: np.ndarray, person: tuple[float, float, float], near: float, far: float) -> list[Pose2D]:
    """Two goals beside a lying body: the cells between ``near`` and ``far`` [m] from it nearest to its head end,
    then to its feet end (each facing the body's centre); fewer if no cell lies in that band."""
    if len(cells) == 0:
        return []
    d = body_distance(cells[:, 0], cells[:, 1], person)
    band = cells[(d >= near) & (d <= far)]
    px, py, th = person
    out: list[Pose2D] = []
    for end in (1.0, -1.0):
        if len(band) == 0:
            break
        ex, ey = px + end * LYING_HALF[0] * math.cos(th), py + end * LYING_HALF[0] * math.sin(th)
        k = int(np.argmin(np.hypot(band[:, 0] - ex, band[:, 1] - ey)))
        x, y = float(band[k, 0]), float(band[k, 1])
        out.append(Pose2D(x, y, math.atan2(py - y, px - x)))
    return out


def clear_of_persons(cells: np.ndarray, persons: Iterable[tuple[float, float, float, str]], reach: float) -> np.ndarray:
    """The cells at least ``reach`` [m] from every person (x, y, theta, posture): from a standing or sitting one's
    centre, from a lying one's body (a far goal is a place to drive to, not a resident's seat)."""
    keep = np.ones(len(cells), dtype=bool)
    for x, y, th, posture in persons:
        if posture == "lying":
            keep &= body_distance(cells[:, 0], cells[:, 1], (x, y, th)) >= reach
        else:
            keep &= np.hypot(cells[:, 0] - x, cells[:, 1] - y) >= reach
    return cells[keep]
