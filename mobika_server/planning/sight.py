"""Line of sight on a grid: which candidate cells see a point, one vectorised ray cast for all of them."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from scipy.ndimage import label

from mobika_server.mapping.traverse import segment_cells

if TYPE_CHECKING:
    from mobika_server.planning.approach import ApproachConfig

_EIGHT = np.ones((3, 3), dtype=bool)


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
    rows, cols = np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)
    h, w = view.shape
    cc = (center[0] - origin[0]) / resolution - 0.5  # the centre in (fractional) cell-index coordinates
    cr = (center[1] - origin[1]) / resolution - 0.5
    pad = math.ceil((cfg.r_max if r_max is None else r_max) / resolution) + 2
    r0, r1 = max(int(min(rows.min(), cr)) - pad, 0), min(int(max(rows.max(), cr)) + pad + 1, h)
    c0, c1 = max(int(min(cols.min(), cc)) - pad, 0), min(int(max(cols.max(), cc)) + pad + 1, w)
    window = np.asarray(view[r0:r1, c0:c1], dtype=bool)
    min_cells = cfg.view_min_area / (resolution * resolution)
    if min_cells > 1.0 and window.any():
        labels, n = label(window, structure=_EIGHT)
        sizes = np.bincount(labels.ravel(), minlength=n + 1)
        big = sizes >= min_cells
        big[0] = False
        window = big[labels]
    dr, dc = cr - rows, cc - cols
    length = np.hypot(dr, dc)
    ignore = cfg.view_ignore_radius / resolution
    steps = math.ceil(float(length.max(initial=0.0)) * 4.0) + 1
    u = np.linspace(0.0, 1.0, steps)[None, :]
    sr = rows[:, None] + dr[:, None] * u
    sc = cols[:, None] + dc[:, None] * u
    counted = (1.0 - u) * length[:, None] > ignore
    if feet is not None:
        fc = (feet[0] - origin[0]) / resolution - 0.5
        fr = (feet[1] - origin[1]) / resolution - 0.5
        counted &= np.hypot(sr - fr, sc - fc) > cfg.view_feet_radius / resolution
    ir = np.minimum(np.maximum(np.floor(sr + 0.5).astype(np.int64) - r0, 0), window.shape[0] - 1)  # not np.clip:
    ic = np.minimum(np.maximum(np.floor(sc + 0.5).astype(np.int64) - c0, 0), window.shape[1] - 1)  # its wrapper costs
    blocked = (window[ir, ic] & counted).any(axis=1)
    if walls is not None:
        wall = np.asarray(walls[r0:r1, c0:c1], dtype=bool) & window
        wall &= ~_own_patch(wall, cr - r0, cc - c0, cfg.view_seat_radius / resolution)
        cells = segment_cells(cols - c0 + 0.5, rows - r0 + 0.5, np.full(rows.size, cc - c0 + 0.5),
                              np.full(rows.size, cr - r0 + 0.5))
        blocked |= cells.hits(wall)
    return ~blocked


def _own_patch(wall: np.ndarray, cr: float, cc: float, radius: float) -> np.ndarray:
    """The 8-connected patches of ``wall`` with a cell centre within ``radius`` [cells] of (cr, cc) [cell index]."""
    if not wall.any():
        return wall
    labels, _ = label(wall, structure=_EIGHT)
    r, c = np.nonzero(wall)
    near = np.hypot(r - cr, c - cc) <= radius
    own = np.unique(labels[r[near], c[near]])
    return np.isin(labels, own[own > 0])
