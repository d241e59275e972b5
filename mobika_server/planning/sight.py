"""Line of sight on a grid: which candidate cells see a point, one vectorised ray cast for all of them."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from mobika_server.grid_transforms import label
from mobika_server.mapping.traverse import segment_cells
from mobika_server.planning import compiled

if TYPE_CHECKING:
    from mobika_server.planning.approach import ApproachConfig


def line_of_sight(
    view: np.ndarray,
    resolution: float,
    origin: tuple[float, float],
    rows: np.ndarray,
    cols: np.ndarray,
    center: tuple[float, float],
    cfg: ApproachConfig,
    feet: tuple[float, float] | None = None,
    r_max: float | None = None,
    walls: np.ndarray | None = None,
) -> np.ndarray:
    """For each cell (rows, cols): True if the segment from its centre to ``center`` (x, y) [m] crosses no blocking
    cell of ``view`` farther than view_ignore_radius from the centre (nor within view_feet_radius of ``feet``
    (x, y) [m], a seated person's feet, if given). Blocking cells are those of 8-connected patches of at least
    view_min_area, measured in a window reaching one ``r_max`` [m] (cfg.r_max if not given) past the cells (a patch
    running on beyond it counts at least its part inside). One vectorised ray cast for all cells: samples every
    quarter cell along each segment, gathered from the mask at once.

    ``walls`` (bool like ``view``: the static map's obstacles) block however close to the person, every cell a
    segment enters (:func:`segment_cells`), except the patch the person is on (their seat or bed: the 8-connected
    patch of a wall cell within view_seat_radius of the centre); a wall 0.3 m from a standing person no longer lets
    the cells behind it see them."""
    rows, cols = np.ascontiguousarray(rows, dtype=np.int64), np.ascontiguousarray(cols, dtype=np.int64)
    h, w = view.shape
    cc = (center[0] - origin[0]) / resolution - 0.5  # the centre in (fractional) cell-index coordinates
    cr = (center[1] - origin[1]) / resolution - 0.5
    pad = math.ceil((cfg.r_max if r_max is None else r_max) / resolution) + 2
    r0, r1 = max(int(min(rows.min(), cr)) - pad, 0), min(int(max(rows.max(), cr)) + pad + 1, h)
    c0, c1 = max(int(min(cols.min(), cc)) - pad, 0), min(int(max(cols.max(), cc)) + pad + 1, w)
    window = np.asarray(view[r0:r1, c0:c1], dtype=bool)
    min_cells = cfg.view_min_area / (resolution * resolution)
    if min_cells > 1.0 and window.any():
        labels, n = label(window, diagonal=True)
        sizes = np.bincount(labels.ravel(), minlength=n + 1)
        big = sizes >= min_cells
        big[0] = False
        window = big[labels]
    dr, dc = cr - rows, cc - cols
    length = np.hypot(dr, dc)
    ignore = cfg.view_ignore_radius / resolution
    steps = math.ceil(float(length.max(initial=0.0)) * 4.0) + 1
    u = np.linspace(0.0, 1.0, steps)[None, :]
    fr = fc = 0.0
    feet_radius = -1.0  # none
    if feet is not None:
        fc = (feet[0] - origin[0]) / resolution - 0.5
        fr = (feet[1] - origin[1]) / resolution - 0.5
        feet_radius = cfg.view_feet_radius / resolution
    if compiled.gridsearch is not None:  # the same arithmetic in C, without the (candidates × samples) arrays
        blocked = np.empty(rows.size, dtype=bool)
        compiled.gridsearch.cast(np.ascontiguousarray(window), rows, cols, length, u[0], blocked, (r0, c0),
                                 (cr, cc), ignore, (fr, fc, feet_radius))
    else:
        blocked = _cast(window, rows, cols, dr, dc, length, u, (r0, c0), ignore, (fr, fc, feet_radius))
    if walls is not None:
        wall = np.asarray(walls[r0:r1, c0:c1], dtype=bool) & window
        wall &= ~_own_patch(wall, cr - r0, cc - c0, cfg.view_seat_radius / resolution)
        cells = segment_cells(cols - c0 + 0.5, rows - r0 + 0.5, np.full(rows.size, cc - c0 + 0.5),
                              np.full(rows.size, cr - r0 + 0.5))
        blocked |= cells.hits(wall)
    return ~blocked


def _cast(
    window: np.ndarray, rows: np.ndarray, cols: np.ndarray, dr: np.ndarray, dc: np.ndarray, length: np.ndarray,
    u: np.ndarray, corner: tuple[int, int], ignore: float, feet: tuple[float, float, float],
) -> np.ndarray:
    """The ray cast of :func:`line_of_sight` in numpy (without the extension): whether each candidate's segment
    meets a set cell of ``window`` (its cell (0, 0) at ``corner``) at a sample that counts."""
    sr = rows[:, None] + dr[:, None] * u
    sc = cols[:, None] + dc[:, None] * u
    counted = (1.0 - u) * length[:, None] > ignore
    fr, fc, feet_radius = feet
    if feet_radius >= 0.0:
        counted &= np.hypot(sr - fr, sc - fc) > feet_radius
    ir = np.minimum(np.maximum(np.floor(sr + 0.5).astype(np.int64) - corner[0], 0), window.shape[0] - 1)  # not
    ic = np.minimum(np.maximum(np.floor(sc + 0.5).astype(np.int64) - corner[1], 0), window.shape[1] - 1)  # np.clip
    return (window[ir, ic] & counted).any(axis=1)


def _own_patch(wall: np.ndarray, cr: float, cc: float, radius: float) -> np.ndarray:
    """The 8-connected patches of ``wall`` with a cell centre within ``radius`` [cells] of (cr, cc) [cell index]."""
    if not wall.any():
        return wall
    labels, _ = label(wall, diagonal=True)
    r, c = np.nonzero(wall)
    near = np.hypot(r - cr, c - cc) <= radius
    own = np.unique(labels[r[near], c[near]])
    return np.isin(labels, own[own > 0])
