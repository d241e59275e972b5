"""How well a built map matches a ground-truth map: occupied cells of each within one cell of the other's."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import binary_dilation

from ..mapping.grid import OccupancyGrid

OCCUPIED = 65  # occupancy values at or above this are occupied


@dataclass(frozen=True, slots=True)
class Agreement:
    truth_found: float  # share of the visible ground-truth occupied cells with a built occupied cell within 1 cell
    built_true: float  # share of the built occupied cells with a ground-truth occupied cell within 1 cell
    truth_cells: int
    built_cells: int


def _lookup(mask: np.ndarray, grid: OccupancyGrid, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    r, c = grid.world_to_cell(x, y)
    ok = grid.in_bounds(r, c)
    out = np.zeros(len(x), dtype=bool)
    out[ok] = mask[r[ok], c[ok]]
    return out


def map_agreement(built: OccupancyGrid, truth: OccupancyGrid, offset: tuple[float, float]) -> Agreement:
    """Compare ``built`` (its frame shifted by ``offset`` (x, y) [m] into the truth's frame) with ``truth``.

    Only ground-truth occupied cells next to a cell the built map saw free count (the faces a lidar could see);
    "within one cell" is the 3 x 3 neighbourhood of the cell holding the other map's cell centre.
    """
    b_occ = built.data >= OCCUPIED
    t_occ = truth.data >= OCCUPIED
    t_near = binary_dilation(t_occ, np.ones((3, 3), dtype=bool))
    b_near = binary_dilation(b_occ, np.ones((3, 3), dtype=bool))
    rows, cols = np.nonzero(b_occ)
    bx, by = built.cell_to_world(rows, cols)
    built_true = _lookup(t_near, truth, bx + offset[0], by + offset[1])
    seen_free = (built.data >= 0) & (built.data < 25)
    rows, cols = np.nonzero(t_occ)
    tx, ty = truth.cell_to_world(rows, cols)
    visible = np.zeros(len(tx), dtype=bool)
    for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        res = truth.resolution
        visible |= _lookup(seen_free, built, tx + dx * res - offset[0], ty + dy * res - offset[1])
    found = _lookup(b_near, built, tx[visible] - offset[0], ty[visible] - offset[1])
    return Agreement(
        float(found.mean()) if len(found) else 0.0, float(built_true.mean()) if len(built_true) else 0.0,
        int(visible.sum()), len(built_true),
    )
