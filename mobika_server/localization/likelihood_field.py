"""A likelihood field of an occupancy grid: capped signed distance to obstacles and its gradient, bilinear lookup."""

from __future__ import annotations

import math

import numpy as np

from ..grid_transforms import distance_transform_edt
from ..mapping.grid import OccupancyGrid


class LikelihoodField:
    """Signed distance [m] to the nearest occupied-cell boundary, capped at ±max_dist, precomputed once per map.

    Distances come from scipy's exact Euclidean distance transform between cell centres, shifted by half a cell
    so that the zero crossing lies on the boundary between occupied and free cells (where a lidar beam ends)
    rather than on the centres of the occupied cells; inside obstacles the value is negative. The field is
    continuous across obstacle surfaces, so Gauss-Newton on it converges to the surface without the half-cell
    bias of an unsigned transform. Unknown cells count as not occupied. Points off the grid read +max_dist
    with zero gradient.
    """

    def __init__(self, grid: OccupancyGrid, max_dist: float = 0.5, occupied_threshold: int = 65) -> None:
        if grid.origin[2] != 0.0:
            raise ValueError("the likelihood field needs a map with origin yaw 0")
        if not max_dist > 0.0:
            raise ValueError("max_dist must be positive")
        res = float(grid.resolution)
        self.resolution = res  # [m / cell]
        self.origin = (float(grid.origin[0]), float(grid.origin[1]))  # [m] lower-left corner of cell (0, 0)
        self.max_dist = float(max_dist)  # [m]
        self.height, self.width = grid.height, grid.width
        occ = grid.occupied_mask(occupied_threshold)
        if occ.any():  # beyond the cap every distance reads max_dist: the transform only around the occupied cells
            outside = _edt_near(~occ, occ, math.ceil(max_dist / res + 0.5) + 1) * res - 0.5 * res
        else:
            outside = np.full(occ.shape, max_dist)
        inside = _inside_distance(occ) * res - 0.5 * res
        self.distance = np.clip(np.where(occ, -inside, outside), -max_dist, max_dist)  # [m] per cell centre
        gy, gx = np.gradient(self.distance, res)  # [m/m] d distance / d y (rows), d x (cols)
        self._table = np.ascontiguousarray(np.stack((self.distance, gx, gy), axis=-1).reshape(-1, 3))

    def _cells(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Flat index of the lower-left neighbouring cell centre, bilinear fractions and the on-grid mask."""
        u = (x - self.origin[0]) / self.resolution - 0.5  # [cells] from the centre of column 0
        v = (y - self.origin[1]) / self.resolution - 0.5  # [cells] from the centre of row 0
        inside = (u >= 0.0) & (u <= self.width - 1) & (v >= 0.0) & (v <= self.height - 1)
        mn, mx = np.minimum, np.maximum  # np.clip's Python wrapper costs more than the clipping, at every scan
        c0 = mn(mx(np.floor(u), 0), self.width - 2).astype(np.intp)
        r0 = mn(mx(np.floor(v), 0), self.height - 2).astype(np.intp)
        fu = mn(mx(u - c0, 0.0), 1.0)
        fv = mn(mx(v - r0, 0.0), 1.0)
        return r0 * self.width + c0, fu, fv, inside

    def lookup(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bilinear signed distance [m] (shape (...)) and its gradient [m/m] (shape (..., 2)) at map points xy [m]."""
        xy = np.asarray(xy, dtype=float)
        return self.lookup_xy(xy[..., 0], xy[..., 1])

    def lookup_xy(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`lookup` at map points given as separate x and y arrays [m] of one shape."""
        idx, fu, fv, inside = self._cells(x, y)
        t, w = self._table, self.width
        fu3, fv3 = fu[..., None], fv[..., None]
        gu = 1.0 - fu3
        bottom = t[idx] * gu + t[idx + 1] * fu3
        top = t[idx + w] * gu + t[idx + w + 1] * fu3
        vals = bottom * (1.0 - fv3) + top * fv3
        dist = np.where(inside, vals[..., 0], self.max_dist)
        grad = np.where(inside[..., None], vals[..., 1:], 0.0)
        return dist, grad

    def distance_at(self, xy: np.ndarray) -> np.ndarray:
        """Bilinear signed distance [m] at map points xy [m] (shape (..., 2))."""
        return self.lookup(xy)[0]

    def nearest_table(self, values: np.ndarray) -> NearestLookup:
        """A nearest-cell lookup of a per-cell array derived from :attr:`distance` (e.g. a score grid)."""
        return NearestLookup(values, self.resolution, self.origin)


def _edt_near(mask: np.ndarray, occ: np.ndarray, pad: int) -> np.ndarray:
    """[cells] scipy's Euclidean distance transform of ``mask`` within ``pad`` cells of the box around ``occ``'s
    cells (exact there when ``mask``'s zeros lie in that box), infinite farther out."""
    rows, cols = np.flatnonzero(occ.any(axis=1)), np.flatnonzero(occ.any(axis=0))
    r0, r1 = max(int(rows[0]) - pad, 0), int(rows[-1]) + pad + 1
    c0, c1 = max(int(cols[0]) - pad, 0), int(cols[-1]) + pad + 1
    out = np.full(mask.shape, np.inf)
    out[r0:r1, c0:c1] = distance_transform_edt(mask[r0:r1, c0:c1])
    return out


def _inside_distance(occ: np.ndarray) -> np.ndarray:
    """[cells] scipy's Euclidean distance transform of ``occ`` (to the nearest free cell), exactly, without it where
    it is plain: if every occupied cell has a free 4-neighbour (walls one or two cells thick, as rasterised
    scans are), each is 1 cell from free and the rest 0 (cells off the grid are not free, as for scipy)."""
    inner = occ.copy()
    inner[1:, :] &= occ[:-1, :]
    inner[:-1, :] &= occ[1:, :]
    inner[:, 1:] &= occ[:, :-1]
    inner[:, :-1] &= occ[:, 1:]
    if inner.any():  # the nearest free cell of an occupied one lies within a cell of their box
        return _edt_near(occ, occ, 1)
    return occ.astype(float)


class NearestLookup:
    """Nearest-cell reads of a (height, width) array at map points [m]; off-grid points read ``outside``."""

    def __init__(self, values: np.ndarray, resolution: float, origin: tuple[float, float], outside: float = 0.0):
        h, w = values.shape
        padded = np.full((h + 2, w + 2), outside, dtype=float)
        padded[1:-1, 1:-1] = values
        self._flat = padded.ravel()
        self._w, self._h = w, h
        self.resolution, self.origin = resolution, origin

    def __call__(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Values at map points x, y [m] (broadcast together)."""
        col = np.clip(np.floor((x - self.origin[0]) / self.resolution).astype(np.intp) + 1, 0, self._w + 1)
        row = np.clip(np.floor((y - self.origin[1]) / self.resolution).astype(np.intp) + 1, 0, self._h + 1)
        return self._flat[row * (self._w + 2) + col]
