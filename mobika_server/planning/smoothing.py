"""Path smoothing on a traversal-cost grid that never moves a path into costlier or blocked cells."""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field

from mobika_server.config_base import Section
from mobika_server.mapping.costmap_grid import Costmap
from mobika_server.planning import compiled


class SmoothingConfig(Section):
    """Line-of-sight shortcuts, uniform resampling and a guarded gradient smoother (Nav2 SimpleSmoother terms)."""

    enabled: bool = Field(True, description="smooth the grid path at all")
    shortcut: bool = Field(
        True,
        description="replace stretches by straight segments whose crossed cells are all traversable, no costlier than"
        " the stretch's costliest cell, and whose cost-weighted length is not larger",
    )
    spacing: float = Field(0.05, gt=0.005, le=1.0, description="[m] largest distance between output points")
    w_data: float = Field(0.2, ge=0.0, le=1.0, description="pull of each point towards its unsmoothed position")
    w_smooth: float = Field(0.3, ge=0.0, le=0.5, description="pull of each point towards its neighbours' midpoint")
    max_iterations: int = Field(200, ge=0, le=10000, description="gradient iterations (0 = no gradient smoothing)")
    tolerance: float = Field(1e-4, gt=0.0, le=0.1, description="[m] stop when no point moves farther in one pass")


def point_costs(costmap: Costmap, costs: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Traversal cost of the cells holding each (x, y) point [m]; inf off the grid."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    row, col = costmap.world_to_cell(pts[:, 0], pts[:, 1])
    inside = costmap.in_bounds(row, col)
    out = np.full(len(pts), np.inf)
    out[inside] = costs[row[inside], col[inside]]
    return out


def segment_costs(costmap: Costmap, costs: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Highest cell cost and cost-weighted length [cost·m] of each segment a[i]→b[i] over every cell it crosses.

    Exact: the segment is cut where it crosses grid lines and each piece is charged to its own cell (off-grid = inf).
    """
    res = costmap.resolution
    origin = np.asarray(costmap.origin, dtype=float)
    pa = (np.asarray(a, dtype=float).reshape(-1, 2) - origin) / res
    pb = (np.asarray(b, dtype=float).reshape(-1, 2) - origin) / res
    d = pb - pa
    m = len(pa)
    k = int(np.ceil(np.abs(d).max(initial=0.0))) + 1
    lines = np.floor(np.minimum(pa, pb))[:, :, None] + np.arange(1, k + 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (lines - pa[:, :, None]) / d[:, :, None]
    t = np.where((t > 0.0) & (t < 1.0), t, 1.0).reshape(m, -1)
    t = np.sort(np.concatenate((np.zeros((m, 1)), t, np.ones((m, 1))), axis=1), axis=1)
    mid = 0.5 * (t[:, :-1] + t[:, 1:])
    piece = np.diff(t, axis=1) * (np.hypot(d[:, 0], d[:, 1]) * res)[:, None]
    col = np.floor(pa[:, 0:1] + mid * d[:, 0:1]).astype(np.int64)
    row = np.floor(pa[:, 1:2] + mid * d[:, 1:2]).astype(np.int64)
    inside = costmap.in_bounds(row, col)
    c = np.full(row.shape, np.inf)
    c[inside] = costs[row[inside], col[inside]]
    used = piece > 0.0
    used[:, 0] |= ~used.any(axis=1)
    with np.errstate(invalid="ignore"):
        integral = np.where(used, c * piece, 0.0).sum(axis=1)
    return np.where(used, c, -np.inf).max(axis=1), integral


def shortcut(costmap: Costmap, costs: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Greedy line-of-sight shortcutting (exponential then binary search for the farthest acceptable vertex).

    With the compiled extension the search runs in C (``_gridsearch.c``), each candidate segment's cost with
    :func:`segment_costs`'s arithmetic step for step: the same points kept as this numpy version's.
    """
    pts = np.ascontiguousarray(points, dtype=float)
    n = len(pts)
    if n < 3:
        return pts.copy()
    seg_max, seg_int = segment_costs(costmap, costs, pts[:-1], pts[1:])
    prefix = np.concatenate(([0.0], np.cumsum(seg_int)))
    if compiled.gridsearch is not None:
        origin = (float(costmap.origin[0]), float(costmap.origin[1]))
        kept = compiled.gridsearch.shortcut(np.ascontiguousarray(costs, dtype=np.float64), pts, seg_max, seg_int,
                                            prefix, origin, float(costmap.resolution))
        return pts[np.frombuffer(kept, dtype=np.int64)]

    def acceptable(i: int, j: int) -> bool:
        if j == i + 1:
            return True
        top, integral = segment_costs(costmap, costs, pts[i], pts[j])
        bound = float(seg_max[i:j].max())
        # prefix sums are inf once a segment touched an untraversable cell (a path corner cutting one): then sum
        # the stretch itself instead of taking inf - inf
        budget = prefix[j] - prefix[i] if np.isfinite(prefix[j]) else float(seg_int[i:j].sum())
        return bool(np.isfinite(top[0]) and top[0] <= bound and integral[0] <= budget + 1e-9)

    keep = [0]
    i = 0
    while i < n - 1:
        lo, hi, step = i + 1, n, 2
        while hi == n:
            j = i + step
            if j >= n - 1:
                if acceptable(i, n - 1):
                    lo = n - 1
                else:
                    hi = n - 1
                break
            if acceptable(i, j):
                lo, step = j, step * 2
            else:
                hi = j
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if acceptable(i, mid):
                lo = mid
            else:
                hi = mid
        keep.append(lo)
        i = lo
    return pts[keep]


def resample(points: np.ndarray, spacing: float) -> np.ndarray:
    """Split every segment evenly so that no gap exceeds ``spacing`` [m]; the original vertices are kept."""
    pts = np.asarray(points, dtype=float)
    if len(pts) < 2:
        return pts.copy()
    seg = np.diff(pts, axis=0)
    pieces = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / spacing - 1e-9)).astype(np.int64)
    owner = np.repeat(np.arange(len(seg)), pieces)
    frac = (np.arange(owner.size) - np.repeat(np.cumsum(pieces) - pieces, pieces)) / np.repeat(pieces, pieces)
    return np.vstack((pts[owner] + frac[:, None] * seg[owner], pts[-1:]))


def gradient_smooth(costmap: Costmap, costs: np.ndarray, points: np.ndarray, cfg: SmoothingConfig) -> np.ndarray:
    """Gradient smoothing with fixed end points; a point only moves to cells no costlier than its original one."""
    original = np.asarray(points, dtype=float)
    path = original.copy()
    if len(path) < 3:
        return path
    bound = point_costs(costmap, costs, original)[1:-1]
    for _ in range(cfg.max_iterations):
        inner = path[1:-1]
        moved = inner + cfg.w_data * (original[1:-1] - inner) + cfg.w_smooth * (path[:-2] + path[2:] - 2.0 * inner)
        ok = point_costs(costmap, costs, moved) <= bound
        step = np.abs(moved[ok] - inner[ok]).max(initial=0.0)
        inner[ok] = moved[ok]
        if step < cfg.tolerance:
            break
    return path


def path_is_clear(costmap: Costmap, costs: np.ndarray, points: np.ndarray) -> bool:
    """True if every cell crossed by the polyline is traversable (finite cost)."""
    pts = np.asarray(points, dtype=float)
    if len(pts) < 2:
        return bool(np.isfinite(point_costs(costmap, costs, pts)).all())
    return bool(np.isfinite(segment_costs(costmap, costs, pts[:-1], pts[1:])[0]).all())


def smooth_path(costmap: Costmap, costs: np.ndarray, points: np.ndarray, cfg: SmoothingConfig) -> np.ndarray:
    """Shortcut, resample and gradient-smooth a grid path; falls back stage by stage if a result is not clear."""
    pts = np.asarray(points, dtype=float)
    if not cfg.enabled:
        return pts.copy()
    straight = shortcut(costmap, costs, pts) if cfg.shortcut else pts
    straight = resample(straight, cfg.spacing)
    if not path_is_clear(costmap, costs, straight):
        straight = resample(pts, cfg.spacing)
    smooth = gradient_smooth(costmap, costs, straight, cfg)
    return smooth if path_is_clear(costmap, costs, smooth) else straight


def headings(points: np.ndarray, goal_yaw: float | None = None) -> np.ndarray:
    """Tangent direction [rad] at each point (central differences); the last one is ``goal_yaw`` when given."""
    pts = np.asarray(points, dtype=float)
    n = len(pts)
    out = np.zeros(n)
    if n >= 2:
        diff = np.empty_like(pts)
        diff[0] = pts[1] - pts[0]
        diff[-1] = pts[-1] - pts[-2]
        diff[1:-1] = pts[2:] - pts[:-2]
        out = np.arctan2(diff[:, 1], diff[:, 0])
    if goal_yaw is not None and n:
        out[-1] = math.atan2(math.sin(goal_yaw), math.cos(goal_yaw))
    return out
