"""costmap_2d inflation: exponentially decaying cost around lethal cells, via a Euclidean distance transform."""

from __future__ import annotations

import math

import numpy as np

from ..grid_transforms import distance_transform_edt
from .costmap_grid import INSCRIBED, LETHAL, NO_INFORMATION


def cell_distance(distance: float, resolution: float) -> int:
    """costmap_2d cellDistance: ceil(distance [m] / resolution) [cells], ignoring float noise below 1e-9 cell."""
    return max(0, math.ceil(distance / resolution - 1e-9))


def compute_cost(distance: float, resolution: float, inscribed_radius: float, cost_scaling_factor: float) -> int:
    """costmap_2d InflationLayer::computeCost for a distance [cells] to the nearest lethal cell."""
    if distance == 0:
        return LETHAL
    if distance * resolution <= inscribed_radius:
        return INSCRIBED
    factor = math.exp(-1.0 * cost_scaling_factor * (distance * resolution - inscribed_radius))
    return int((INSCRIBED - 1) * factor)


def cost_table(resolution: float, inscribed_radius: float, inflation_radius: float, k: float) -> np.ndarray:
    """Cost [uint8] by squared cell distance 0 … R² + 1 (R = cell_distance(inflation_radius)); the last entry is 0."""
    r = cell_distance(inflation_radius, resolution)
    d2 = np.arange(r * r + 2)
    costs = [compute_cost(math.sqrt(v), resolution, inscribed_radius, k) if v <= r * r else 0 for v in d2]
    return np.asarray(costs, dtype=np.uint8)


def inflation_costs(lethal: np.ndarray, table: np.ndarray) -> np.ndarray:
    """Per-cell inflation cost [uint8] of a boolean lethal mask, from a :func:`cost_table`."""
    out = np.zeros(lethal.shape, dtype=np.uint8)
    if not lethal.any():
        return out
    d = distance_transform_edt(~lethal)
    d2 = np.rint(d * d).astype(np.int64)
    np.minimum(d2, len(table) - 1, out=d2)
    return table[d2]


def inflate(
    lethal: np.ndarray, resolution: float, inscribed_radius: float, inflation_radius: float, cost_scaling_factor: float
) -> np.ndarray:
    """Costs [uint8] of a boolean lethal mask [row, col]: d = Euclidean distance [m] to the nearest lethal cell,
    254 at d = 0, 253 for d <= inscribed_radius, floor(252 exp(-k (d - inscribed))) up to ceil(inflation_radius /
    resolution) cells, 0 beyond (costmap_2d InflationLayer, with an exact distance transform)."""
    table = cost_table(resolution, inscribed_radius, inflation_radius, cost_scaling_factor)
    return inflation_costs(np.asarray(lethal, dtype=bool), table)


def combine_inflation(costs: np.ndarray, inflated: np.ndarray) -> np.ndarray:
    """costmap_2d's write rule: max(old, new), but an unknown (255) cell only takes a cost >= 253 (inflate_unknown
    false), so unknown space stays unknown except where the footprint would touch an obstacle."""
    out = np.maximum(costs, inflated)
    unknown = costs == NO_INFORMATION
    out[unknown] = np.where(inflated[unknown] >= INSCRIBED, inflated[unknown], NO_INFORMATION)
    return out


def inflate_costmap(
    costs: np.ndarray, resolution: float, inscribed_radius: float, inflation_radius: float, cost_scaling_factor: float
) -> np.ndarray:
    """Inflate a uint8 costmap: sources are its LETHAL (254) cells; unknown cells are no source and stay 255 unless
    an inscribed or lethal cost lands on them; every other cell becomes max(old, inflation cost)."""
    c = np.asarray(costs, dtype=np.uint8)
    inflated = inflate(c == LETHAL, resolution, inscribed_radius, inflation_radius, cost_scaling_factor)
    return combine_inflation(c, inflated)

