"""The likelihood field: signed, capped distance to the occupied-cell boundary, its gradient and bilinear lookup."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import distance_transform_edt

from mobika_server.config import PACKAGE_ROOT
from mobika_server.localization.likelihood_field import LikelihoodField
from mobika_server.mapping.grid import OCCUPIED, OccupancyGrid
from mobika_server.mapping.map_io import load_map

RES = 0.05  # [m]


def wall_grid() -> OccupancyGrid:
    """A 4 x 4 m free grid at origin (-1, -2) with a 2-cell thick wall on x in [1.0, 1.1) m over all rows."""
    data = np.zeros((80, 80), dtype=np.int8)
    data[:, 40:42] = OCCUPIED
    return OccupancyGrid(data, RES, (-1.0, -2.0, 0.0))


def test_distance_is_zero_on_the_wall_surface_and_grows_with_unit_slope() -> None:
    f = LikelihoodField(wall_grid(), max_dist=0.5)
    xs = np.array([1.0, 0.9, 0.8, 0.7, 1.2, 1.35])
    pts = np.column_stack((xs, np.full_like(xs, 0.013)))
    d, g = f.lookup(pts)
    np.testing.assert_allclose(d, [0.0, 0.1, 0.2, 0.3, 0.1, 0.25], atol=1e-9)
    np.testing.assert_allclose(g[1:4], [[-1.0, 0.0]] * 3, atol=1e-9)  # left of the wall: distance grows to -x
    np.testing.assert_allclose(g[4:], [[1.0, 0.0]] * 2, atol=1e-9)


def test_inside_is_negative_far_away_is_capped_and_off_grid_reads_the_cap() -> None:
    f = LikelihoodField(wall_grid(), max_dist=0.5)
    d, g = f.lookup(np.array([[1.05, 0.0], [-0.8, 0.0], [10.0, 0.0], [0.0, -5.0]]))
    assert d[0] == pytest.approx(-0.025)  # the middle of the wall lies half a cell (bilinear) inside
    assert d[1] == pytest.approx(0.5)
    assert d[2] == d[3] == 0.5
    np.testing.assert_array_equal(g[2:], 0.0)
    assert f.distance.min() >= -0.5 and f.distance.max() <= 0.5


def test_gradient_matches_finite_differences_away_from_kinks() -> None:
    data = np.zeros((60, 60), dtype=np.int8)
    data[28:32, 28:32] = OCCUPIED  # a 0.2 m square pillar
    f = LikelihoodField(OccupancyGrid(data, RES, (0.0, 0.0, 0.0)), max_dist=1.0)
    rng = np.random.default_rng(3)
    pts = rng.uniform(0.6, 2.4, size=(200, 2))
    d, g = f.lookup(pts)
    pts = pts[np.abs(d) > 0.12]
    d, g = f.lookup(pts)
    h = 1e-4
    num = np.column_stack(
        [(f.distance_at(pts + e) - f.distance_at(pts - e)) / (2 * h) for e in (np.array([h, 0]), np.array([0, h]))]
    )
    assert np.median(np.linalg.norm(num - g, axis=1)) < 0.1
    assert np.median(np.linalg.norm(g, axis=1)) == pytest.approx(1.0, abs=0.1)


def test_lookup_keeps_the_batch_shape() -> None:
    f = LikelihoodField(wall_grid())
    d, g = f.lookup(np.zeros((3, 4, 2)))
    assert d.shape == (3, 4) and g.shape == (3, 4, 2)


def test_rejects_a_rotated_map() -> None:
    with pytest.raises(ValueError):
        LikelihoodField(OccupancyGrid(np.zeros((4, 4), dtype=np.int8), RES, (0.0, 0.0, 0.1)))


def test_care_home_surfaces_lie_near_zero() -> None:
    grid = load_map(PACKAGE_ROOT / "config" / "worlds" / "care_home.yaml")
    f = LikelihoodField(grid)
    # the corridor's south wall spans y in [4.45, 4.55]; its north face is at y = 4.55
    d = f.distance_at(np.array([[6.0, 4.55], [6.0, 5.3], [6.0, 4.50]]))
    assert d[0] == pytest.approx(0.0, abs=1e-9)
    assert d[1] == pytest.approx(0.5)  # 0.75 m from either wall, capped at the default 0.5 m
    assert d[2] < 0.0


def test_the_field_is_the_plain_transforms_exactly() -> None:
    """The transforms are cut to the occupied cells' surroundings and skipped where plain: the same field."""
    rng = np.random.default_rng(0)
    for _ in range(400):  # thin walls and thick blobs, cells on the grid's edge, empty grids; several caps
        data = np.zeros(tuple(rng.integers(2, 40, 2)), dtype=np.int8)
        data[rng.integers(0, data.shape[0], 20), rng.integers(0, data.shape[1], 20)] = OCCUPIED * (rng.random() < 0.9)
        r, c = rng.integers(0, data.shape[0]), rng.integers(0, data.shape[1])
        data[r : r + rng.integers(0, 5), c : c + rng.integers(0, 5)] = OCCUPIED
        res, cap = float(rng.choice([0.02, 0.05, 0.1])), float(rng.choice([0.05, 0.3, 1.0]))
        occ = data == OCCUPIED
        outside = distance_transform_edt(~occ) * res - 0.5 * res if occ.any() else np.full(occ.shape, cap)
        plain = np.clip(np.where(occ, -(distance_transform_edt(occ) * res - 0.5 * res), outside), -cap, cap)
        field = LikelihoodField(OccupancyGrid(data, res, (0.0, 0.0, 0.0)), cap)
        assert np.array_equal(field.distance, plain)
