"""The costmap grid shared by the costmap layers, the planners and the controller (costmap_2d values)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FREE_SPACE = 0
INSCRIBED = 253
LETHAL = 254
NO_INFORMATION = 255


@dataclass(slots=True)
class Costmap:
    """uint8 costs [row, col] = [y, x], row 0 at ``origin`` (the lower-left corner (x, y) [m] of cell (0, 0)).

    0 free … 252 decreasing distance to obstacles, 253 inscribed (the footprint would touch), 254 lethal, 255 unknown.
    """

    data: np.ndarray
    resolution: float
    origin: tuple[float, float] = (0.0, 0.0)

    @property
    def height(self) -> int:
        return int(self.data.shape[0])

    @property
    def width(self) -> int:
        return int(self.data.shape[1])

    def world_to_cell(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Map-frame coordinates [m] to (row, col) indices (may lie outside the grid)."""
        col = np.floor((np.asarray(x, dtype=float) - self.origin[0]) / self.resolution).astype(np.int64)
        row = np.floor((np.asarray(y, dtype=float) - self.origin[1]) / self.resolution).astype(np.int64)
        return row, col

    def cell_to_world(self, row: np.ndarray | float, col: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Cell indices to the map-frame coordinates [m] of the cell centres."""
        x = self.origin[0] + (np.asarray(col, dtype=float) + 0.5) * self.resolution
        y = self.origin[1] + (np.asarray(row, dtype=float) + 0.5) * self.resolution
        return x, y

    def in_bounds(self, row: np.ndarray, col: np.ndarray) -> np.ndarray:
        return (row >= 0) & (row < self.height) & (col >= 0) & (col < self.width)

    def cost_at(self, x: float, y: float) -> int:
        """Cost of the cell holding (x, y) [m]; NO_INFORMATION outside the grid."""
        r, c = self.world_to_cell(x, y)
        if not self.in_bounds(r, c):
            return NO_INFORMATION
        return int(self.data[r, c])

    def costs_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`cost_at`."""
        r, c = self.world_to_cell(x, y)
        ok = self.in_bounds(r, c)
        out = np.full(np.shape(r), NO_INFORMATION, dtype=np.uint8)
        out[ok] = self.data[r[ok], c[ok]]
        return out

    def escape_zone(self, row: int, col: int, radius: float) -> tuple[slice, slice, np.ndarray]:
        """Where a robot standing on an inscribed cell (row, col) may still move: the cells whose centre lies within
        ``radius`` [m] of that cell's centre and that are not lethal or unknown, as (rows, cols, mask in them).

        The controller lets a robot whose footprint already touches an obstacle move through inscribed cells but
        not into lethal ones; the planners open this zone so that their paths can leave such a start too.
        """
        n = max(math.floor(radius / self.resolution + 1e-9), 0)  # int() of 0.35 / 0.05 would give 6
        rows = slice(max(row - n, 0), min(row + n + 1, self.height))
        cols = slice(max(col - n, 0), min(col + n + 1, self.width))
        dr = np.arange(rows.start, rows.stop)[:, None] - row
        dc = np.arange(cols.start, cols.stop)[None, :] - col
        near = (dr * dr + dc * dc) * self.resolution**2 <= radius * radius + 1e-12
        return rows, cols, near & (self.data[rows, cols] < LETHAL)
