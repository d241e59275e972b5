"""How well a built map matches a ground-truth map: occupied cells of each within one cell of the other's, free
cells, and how far the built walls lie from the true ones."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..grid_transforms import dilate_3x3, distance_transform_edt
from ..mapping.grid import OccupancyGrid

OCCUPIED = 65  # occupancy values at or above this are occupied


@dataclass(frozen=True, slots=True)
class Agreement:
    truth_found: float  # share of the visible ground-truth occupied cells with a built occupied cell within 1 cell
    built_true: float  # share of the built occupied cells with a ground-truth occupied cell within 1 cell
    truth_cells: int
    built_cells: int
    free_true: float = 0.0  # share of the built free cells the ground truth has free (not occupied)
    wall_offset_mean: float = 0.0  # [m] mean distance of a built occupied cell to the nearest true one
    wall_offset_p95: float = 0.0  # [m] its 95th percentile

    def as_dict(self) -> dict[str, float | int]:
        return {
            "truth_found_pct": round(100 * self.truth_found, 2), "built_true_pct": round(100 * self.built_true, 2),
            "truth_cells": self.truth_cells, "built_cells": self.built_cells,
            "free_true_pct": round(100 * self.free_true, 2), "wall_offset_mean_m": round(self.wall_offset_mean, 4),
            "wall_offset_p95_m": round(self.wall_offset_p95, 4),
        }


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
    t_near = dilate_3x3(t_occ)
    b_near = dilate_3x3(b_occ)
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
    offsets = _wall_distance(truth, t_occ, bx + offset[0], by + offset[1])
    rows, cols = np.nonzero(seen_free)
    fx, fy = built.cell_to_world(rows, cols)
    t_free = (truth.data >= 0) & (truth.data < OCCUPIED)
    known = _lookup(truth.data >= 0, truth, fx + offset[0], fy + offset[1])
    free_true = _lookup(t_free, truth, fx + offset[0], fy + offset[1])[known]
    return Agreement(
        _share(found), _share(built_true), int(visible.sum()), len(built_true), _share(free_true),
        float(offsets.mean()) if len(offsets) else 0.0, float(np.percentile(offsets, 95)) if len(offsets) else 0.0,
    )


def _share(flags: np.ndarray) -> float:
    return float(flags.mean()) if len(flags) else 0.0


def _wall_distance(truth: OccupancyGrid, t_occ: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Distance [m] from points (x, y) [truth frame] to the nearest true occupied cell (off the map: as far as
    the nearest edge cell's)."""
    dist = distance_transform_edt(~t_occ) * truth.resolution
    r, c = truth.world_to_cell(x, y)
    return dist[np.clip(r, 0, truth.height - 1), np.clip(c, 0, truth.width - 1)]
