"""Grid transforms equal to scipy.ndimage's, compiled (``_grid_transforms.c``): a start imports no scipy.ndimage."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

try:
    from mobika_server import _grid_transforms as compiled
except ImportError:  # no compiler at install: scipy.ndimage computes them, imported at the first use
    compiled = None


def distance_transform_edt(grid: np.ndarray, sampling: float | Sequence[float] | None = None,
                           return_indices: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """scipy.ndimage.distance_transform_edt of a 2-D grid: each cell's distance to the nearest cell where ``grid``
    is 0, the cells ``sampling`` apart (one spacing, or one per axis; 1 by default); with ``return_indices`` also
    that cell's (row, col) as an int32 (2, h, w) array. The same floats and, of equally near cells, the same one."""
    grid = np.ascontiguousarray(grid, dtype=bool)
    if grid.ndim != 2:
        raise ValueError(f"a 2-D grid is needed, not {grid.ndim}-D")
    s0, s1 = (1.0, 1.0) if sampling is None else _spacings(sampling)
    if compiled is None:
        from scipy import ndimage

        return ndimage.distance_transform_edt(grid, sampling=sampling, return_indices=return_indices)
    dist = np.empty(grid.shape)
    indices = np.empty((2, *grid.shape), dtype=np.int32)
    compiled.edt(grid, dist, indices[0], indices[1], float(s0), float(s1))
    return (dist, indices) if return_indices else dist


def _spacings(sampling: float | Sequence[float]) -> tuple[float, float]:
    """The cells' spacing along each axis: one value for both or one per axis, each positive and finite."""
    values = np.atleast_1d(np.asarray(sampling, dtype=np.float64))
    if values.ndim != 1 or len(values) not in (1, 2) or not np.all(np.isfinite(values) & (values > 0)):
        raise ValueError(f"sampling must be one positive spacing or one per axis, not {sampling!r}")
    s0, s1 = np.broadcast_to(values, (2,))
    return float(s0), float(s1)


def label(grid: np.ndarray, diagonal: bool = False) -> tuple[np.ndarray, int]:
    """scipy.ndimage.label of a 2-D grid: its non-zero cells' connected components (through the 4 side neighbours,
    or the 8 with ``diagonal``), int32 labels 1..n in the raster order of each component's first cell, and n."""
    grid = np.ascontiguousarray(grid, dtype=bool)
    if compiled is None:
        from scipy import ndimage

        return ndimage.label(grid, structure=np.ones((3, 3), dtype=bool) if diagonal else None)
    out = np.empty(grid.shape, dtype=np.int32)
    return out, compiled.label(grid, out, diagonal)


def dilate_rows(grid: np.ndarray, size: int) -> np.ndarray:
    """Whether any of the ``size`` cells of a 2-D grid's row from ``size // 2`` before each cell is non-zero (cells
    beyond the row count as 0): scipy.ndimage.maximum_filter1d(grid, size, axis=1, mode="constant") of a 0/1 grid
    as bools."""
    grid = np.ascontiguousarray(grid, dtype=bool)
    if compiled is None:
        from scipy import ndimage

        return ndimage.maximum_filter1d(grid, size, axis=1, mode="constant", cval=0)
    out = np.empty(grid.shape, dtype=bool)
    compiled.dilate_rows(grid, out, size)
    return out


def dilate_3x3(grid: np.ndarray) -> np.ndarray:
    """scipy.ndimage.binary_dilation(grid, np.ones((3, 3))): each cell set where it or one of its 8 neighbours is."""
    p = np.pad(np.asarray(grid, dtype=bool), 1)
    rows = p[:-2] | p[1:-1] | p[2:]
    return rows[:, :-2] | rows[:, 1:-1] | rows[:, 2:]
