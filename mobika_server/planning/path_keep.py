"""Path hysteresis: a replan keeps the path being followed while it stays passable and about as cheap as the new one."""

from __future__ import annotations

import math

import numpy as np

from ..mapping.costmap_grid import Costmap
from ..messages import Pose2D
from .smoothing import headings

END_MATCH = 0.05  # [m] the followed path must end this near the new one's end (the same goal)


def polyline_cost(costmap: Costmap, costs: np.ndarray, points: np.ndarray, neutral: float) -> float:
    """Cost [m of free travel] of driving along ``points`` (sampled every half cell: step length x the cell's cost,
    in the planner's units); inf if a sample lies on a cell the robot centre may not enter or off the map."""
    seg = np.diff(points, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    ds = 0.5 * costmap.resolution
    n = np.maximum(np.ceil(lengths / ds).astype(int), 1)
    k = np.repeat(np.arange(len(seg)), n)
    frac = (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n) + 0.5) / np.repeat(n, n)
    xy = points[k] + seg[k] * frac[:, None]
    rows, cols = costmap.world_to_cell(xy[:, 0], xy[:, 1])
    h, w = costs.shape
    if rows.min() < 0 or cols.min() < 0 or rows.max() >= h or cols.max() >= w:
        return math.inf
    step = (lengths / n)[k]
    return float((costs[rows, cols] * step).sum() / neutral)


def remainder(points: np.ndarray, start: Pose2D, max_offset: float) -> np.ndarray | None:
    """The part of a path ahead of ``start``: from the start, via its projection on the nearest segment, to the end;
    None if the start is farther than ``max_offset`` [m] from the path."""
    a, b = points[:-1], points[1:]
    ab = b - a
    p = np.array([start.x, start.y])
    t = np.clip(((p - a) * ab).sum(axis=1) / np.maximum((ab * ab).sum(axis=1), 1e-12), 0.0, 1.0)
    proj = a + ab * t[:, None]
    gap = np.hypot(*(proj - p).T)
    i = int(np.argmin(gap))
    if gap[i] > max_offset:
        return None
    return np.vstack([p, proj[i], points[i + 1:]])


def keep_if_cheap(
    costmap: Costmap, costs: np.ndarray, current: np.ndarray, new_points: np.ndarray, start: Pose2D,
    goal_yaw: float | None, neutral: float, ratio: float, slack: float, max_offset: float,
) -> tuple[np.ndarray, np.ndarray, float, float] | None:
    """(points, headings, length, cost) of the followed path's remainder when it ends where the new path ends, stays
    passable and costs at most (1 + ratio) x the new path's cost + slack [m], both measured alike; else None."""
    if math.hypot(*(current[-1] - new_points[-1])) > END_MATCH:
        return None
    ahead = remainder(current, start, max_offset)
    if ahead is None:
        return None
    old, new = polyline_cost(costmap, costs, ahead, neutral), polyline_cost(costmap, costs, new_points, neutral)
    if not math.isfinite(old) or old > (1.0 + ratio) * new + slack:
        return None
    length = float(np.hypot(*np.diff(ahead, axis=0).T).sum())
    return ahead, headings(ahead, goal_yaw), length, old
