"""Line of sight on a grid: which candidate cells see a point, one vectorised ray cast for all of them."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from scipy.ndimage import label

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
) -> np.ndarray:
    """For each cell (rows, cols): True if the segment from its centre to ``center`` (x, y) [m] crosses no blocking
    cell of ``view`` farther than view_ignore_radius from the centre (nor within view_feet_radius of ``feet``
    (x, y) [m], a seated person's feet, if given). Blocking cells are those of 8-connected patches of at least
    view_min_area, measured in a window reaching one ``r_max`` [m] (cfg.r_max if not given) past the cells (a patch
    running on beyond it counts at least its part inside). One vectorised ray cast for all cells: samples every
    quarter cell along each segment, gathered from the mask at once."""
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
    ir = np.clip(np.floor(sr + 0.5).astype(np.int64) - r0, 0, window.shape[0] - 1)
    ic = np.clip(np.floor(sc + 0.5).astype(np.int64) - c0, 0, window.shape[1] - 1)
    return ~(window[ir, ic] & counted).any(axis=1)
