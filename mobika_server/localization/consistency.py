"""Is a pose consistent with the map? Beams that reach mapped structure agree; beams that pass through it do not.

A beam that ends short of the mapped wall it points at hit something the map does not hold (a person, moved
furniture, a closed door): the beam model's "short" reading, no evidence either way. A beam that ends well beyond
the first mapped wall along its ray passes through structure the map says is there: evidence against the pose.
The consistency of a pose is the share of agreeing beams among those two kinds, the beams that *should* see
mapped structure (Thrun, Burgard, Fox, Probabilistic Robotics, 6.3: p_hit, p_short; the through-wall test is the
"free space" check of correlative matchers).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..mapping.grid import OccupancyGrid
from ..messages import Pose2D
from ..sim.raycast import WallGrid
from .likelihood_field import LikelihoodField


@dataclass(frozen=True, slots=True)
class Consistency:
    """Beam counts of one scan at one pose: agree (on mapped structure), through (past it), short/unmapped, total."""

    agree: int
    through: int
    other: int

    @property
    def structure_beams(self) -> int:
        """Beams that should end on mapped structure: the agreeing and the passing-through ones."""
        return self.agree + self.through

    @property
    def fraction(self) -> float:
        """agree / (agree + through), NaN when no beam should see mapped structure."""
        n = self.structure_beams
        return self.agree / n if n else math.nan


class MapConsistency:
    """Classifies the beams of a scan (base_link points and the laser's position) at a map pose."""

    def __init__(self, grid: OccupancyGrid, field: LikelihoodField, inlier_distance: float, through_margin: float):
        self.field = field
        self.inlier_distance = inlier_distance  # [m] a point this close to mapped structure agrees
        self.through_margin = through_margin  # [m] a beam this far beyond the first mapped wall passes through it
        self._walls = WallGrid(grid.occupied_mask(), grid.resolution, (grid.origin[0], grid.origin[1]))

    def check(self, points: np.ndarray, laser_xy: tuple[float, float], pose: Pose2D) -> Consistency:
        """Counts for (N, 2) base_link ``points`` [m] seen from the laser at ``laser_xy`` [m, base_link]."""
        if len(points) == 0:
            return Consistency(0, 0, 0)
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        wx = pose.x + c * points[:, 0] - s * points[:, 1]  # [m] map frame
        wy = pose.y + s * points[:, 0] + c * points[:, 1]
        lx = pose.x + c * laser_xy[0] - s * laser_xy[1]
        ly = pose.y + s * laser_xy[0] + c * laser_xy[1]
        agree = np.abs(self.field.distance_at(np.column_stack((wx, wy)))) <= self.inlier_distance
        out = np.nonzero(~agree)[0]  # only the outliers need a ray: did they pass through mapped structure?
        dx, dy = wx[out] - lx, wy[out] - ly
        rng = np.hypot(dx, dy)  # [m] measured range
        with np.errstate(divide="ignore", invalid="ignore"):
            ux, uy = dx / rng, dy / rng
        expected = self._walls.first_hit(lx, ly, ux, uy, rng + 2.0 * self.through_margin)  # [m] to the first wall
        n_agree, n_through = len(points) - len(out), int(np.count_nonzero(rng > expected + self.through_margin))
        return Consistency(n_agree, n_through, len(points) - n_agree - n_through)
