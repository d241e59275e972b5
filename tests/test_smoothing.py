"""Path smoothing: exact segment costs, shortcuts and the gradient smoother never enter costlier or blocked cells."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from conftest import TURTLEBOT3
from scipy import ndimage

from mobika_server.config import PACKAGE_ROOT
from mobika_server.mapping.costmap_grid import (
    INSCRIBED,
    LETHAL,
    NO_INFORMATION,
    Costmap,
)
from mobika_server.mapping.map_io import load_map
from mobika_server.planning.global_planner import PlannerConfig, cell_costs, plan
from mobika_server.planning.smoothing import (
    SmoothingConfig,
    gradient_smooth,
    headings,
    path_is_clear,
    point_costs,
    resample,
    segment_costs,
    shortcut,
    smooth_path,
)

CARE_HOME = PACKAGE_ROOT / "config" / "worlds" / "care_home.yaml"
RAW = PlannerConfig(smoothing={"enabled": False})


def inflated(yaml_path) -> Costmap:
    """A map with costmap_2d inflation (inscribed 0.25 m, radius 0.55 m, scaling 3/m); unknown stays 255."""
    grid = load_map(yaml_path)
    lethal = grid.data >= 65
    d = ndimage.distance_transform_edt(~lethal) * grid.resolution
    cost = np.where(d <= 0.25, INSCRIBED, np.floor(252.0 * np.exp(-3.0 * (d - 0.25))))
    cost[d > 0.55] = 0
    cost[lethal] = LETHAL
    cost[(grid.data < 0) & (cost < INSCRIBED)] = NO_INFORMATION
    return Costmap(cost.astype(np.uint8), grid.resolution, grid.origin[:2])


def turning(points: np.ndarray) -> float:
    """Total absolute heading change [rad] along a polyline."""
    d = np.diff(points, axis=0)
    d = d[np.hypot(d[:, 0], d[:, 1]) > 1e-9]
    a = np.arctan2(d[:, 1], d[:, 0])
    return float(np.abs(np.angle(np.exp(1j * np.diff(a)))).sum())


def test_segment_costs_charge_each_crossed_cell_its_piece():
    costmap = Costmap(np.zeros((3, 4), np.uint8), 1.0)
    costs = np.arange(12, dtype=float).reshape(3, 4)
    top, integral = segment_costs(costmap, costs, [(0.5, 1.5)], [(3.5, 1.5)])
    assert top[0] == 7.0 and integral[0] == pytest.approx(0.5 * 4 + 5 + 6 + 0.5 * 7)
    top, integral = segment_costs(costmap, costs, [(0.5, 0.5)], [(2.5, 2.5)])  # through two grid corners
    assert top[0] == 10.0 and integral[0] == pytest.approx(math.sqrt(2.0) * (0.5 * 0 + 5 + 0.5 * 10))
    top, _ = segment_costs(costmap, costs, [(0.2, 0.5)], [(0.2, 3.5)])  # leaves the grid: inf
    assert math.isinf(top[0])
    top, integral = segment_costs(costmap, costs, [(1.5, 1.5)], [(1.5, 1.5)])
    assert top[0] == 5.0 and integral[0] == 0.0


def test_shortcut_never_adds_cost_and_never_crosses_a_costlier_cell():
    costmap = inflated(CARE_HOME)
    costs = cell_costs(costmap, RAW)
    raw = plan(costmap, (6.5, 2.5), (12.0, 8.0), RAW).points
    cut = shortcut(costmap, costs, raw)
    assert len(cut) < len(raw) / 5
    raw_top, raw_int = segment_costs(costmap, costs, raw[:-1], raw[1:])
    cut_top, cut_int = segment_costs(costmap, costs, cut[:-1], cut[1:])
    assert cut_int.sum() <= raw_int.sum() + 1e-9
    assert cut_top.max() <= raw_top.max()
    assert np.isfinite(cut_top).all()


def test_resample_keeps_vertices_and_bounds_the_spacing():
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.33]])
    out = resample(pts, 0.05)
    gaps = np.hypot(*np.diff(out, axis=0).T)
    assert gaps.max() <= 0.05 + 1e-12
    assert gaps[:20] == pytest.approx(0.05)
    for v in pts:
        assert np.hypot(*(out - v).T).min() < 1e-12


def test_gradient_smoother_only_moves_points_to_cells_no_costlier_than_before():
    costmap = inflated(CARE_HOME)
    costs = cell_costs(costmap, RAW)
    straight = resample(shortcut(costmap, costs, plan(costmap, (1.5, 5.3), (6.5, 2.5), RAW).points), 0.05)
    smooth = gradient_smooth(costmap, costs, straight, SmoothingConfig())
    assert np.all(point_costs(costmap, costs, smooth) <= point_costs(costmap, costs, straight))
    assert smooth[0] == pytest.approx(straight[0]) and smooth[-1] == pytest.approx(straight[-1])
    assert turning(smooth) < turning(straight)


@pytest.mark.parametrize(
    "yaml_path, a, b",
    [
        (CARE_HOME, (6.5, 2.5), (12.0, 8.0)),
        (CARE_HOME, (12.0, 8.0), (1.5, 5.3)),
        (CARE_HOME, (2.0, 8.0), (13.0, 2.0)),
        (TURTLEBOT3, (-1.8, -0.5), (1.8, 0.5)),
        (TURTLEBOT3, (-0.5, -1.7), (0.6, 1.6)),
    ],
)
def test_smoothed_plans_stay_out_of_inscribed_and_lethal_cells(yaml_path, a, b):
    costmap = inflated(yaml_path)
    raw = plan(costmap, a, b, RAW)
    path = plan(costmap, a, b)
    assert costmap.costs_at(path.points[:, 0], path.points[:, 1]).max() < INSCRIBED
    assert path_is_clear(costmap, cell_costs(costmap, RAW), path.points)
    assert path.length <= raw.length + 1e-9
    assert turning(path.points) < turning(raw.points)
    assert np.hypot(*np.diff(path.points, axis=0).T).max() <= 0.05 + 1e-9


def test_smoothing_falls_back_when_disabled_or_degenerate():
    costmap = Costmap(np.zeros((10, 10), np.uint8), 0.1)
    costs = cell_costs(costmap, RAW)
    pts = np.array([[0.15, 0.15], [0.55, 0.15]])
    assert smooth_path(costmap, costs, pts, SmoothingConfig(enabled=False)) == pytest.approx(pts)
    out = smooth_path(costmap, costs, pts, SmoothingConfig())
    assert out[0] == pytest.approx(pts[0]) and out[-1] == pytest.approx(pts[-1]) and len(out) == 9


def test_headings_follow_the_tangent_and_end_at_the_goal_yaw():
    pts = np.array([[0.0, 0.0], [0.0, 1.0], [0.0, 2.0], [-1.0, 2.0]])
    h = headings(pts)
    assert h[:2] == pytest.approx([math.pi / 2, math.pi / 2])
    assert h[2] == pytest.approx(math.atan2(1.0, -1.0))
    assert h[-1] == pytest.approx(math.pi)
    assert headings(pts, goal_yaw=4.0)[-1] == pytest.approx(4.0 - 2 * math.pi)


def test_shortcut_after_a_segment_through_an_untraversable_cell_warns_nothing():
    """The path's ends are the robot's and the goal's own positions, not cell centres: a segment from there may cross
    an untraversable cell (inf cost). The prefix sums are inf from that segment on, and inf - inf must not be taken
    (it was, on willow: RuntimeWarning and a NaN budget)."""
    data = np.zeros((20, 20), np.uint8)
    data[10, 11] = LETHAL
    costmap = Costmap(data, 0.05, (0.0, 0.0))
    costs = cell_costs(costmap, PlannerConfig())

    def cell(r: int, c: int) -> tuple[float, float]:
        return ((c + 0.5) * 0.05, (r + 0.5) * 0.05)

    points = np.array([cell(10, 5), cell(10, 8), cell(10, 14), cell(10, 16), cell(11, 17), cell(12, 18)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = shortcut(costmap, costs, points)
    assert np.array_equal(out[0], points[0]) and np.array_equal(out[-1], points[-1])
    top, _ = segment_costs(costmap, costs, out[:-1], out[1:])
    assert np.isinf(top).sum() == 1  # the given segment through the lethal cell stays; no new one crosses it
    assert len(out) < len(points)  # and the straight stretch after it was shortcut
