"""Global planner: optimal against scipy's Dijkstra, keeps clear of walls, clear failures, real maps."""

from __future__ import annotations

import math
from pathlib import Path as FsPath

import numpy as np
import pytest
from conftest import TEST_DATA, TURTLEBOT3
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from mobika_server.config import PACKAGE_ROOT
from mobika_server.mapping.costmap_grid import (
    INSCRIBED,
    LETHAL,
    NO_INFORMATION,
    Costmap,
)
from mobika_server.mapping.map_io import load_map
from mobika_server.messages import Pose2D
from mobika_server.planning import compiled
from mobika_server.planning.global_planner import (
    NoPathError,
    PlannerConfig,
    cell_costs,
    plan,
    search,
)

CARE_HOME = PACKAGE_ROOT / "config" / "worlds" / "care_home.yaml"
WILLOW = TEST_DATA / "maps" / "willow-2010-02-18-0.10.yaml"
RAW = PlannerConfig(smoothing={"enabled": False})


def inflate(lethal: np.ndarray, resolution: float, inscribed: float = 0.25, radius: float = 0.55, k: float = 3.0):
    """costmap_2d inflation: 254 on obstacles, 253 within the inscribed radius, 252·exp(-k(d - r)) out to radius."""
    d = ndimage.distance_transform_edt(~lethal) * resolution
    cost = np.where(d <= inscribed, INSCRIBED, np.floor(252.0 * np.exp(-k * (d - inscribed))))
    cost[d > radius] = 0
    cost[lethal] = LETHAL
    return cost.astype(np.uint8)


def map_costmap(path: FsPath) -> Costmap:
    grid = load_map(path)
    data = inflate(grid.data >= 65, grid.resolution)
    data[(grid.data < 0) & (data < INSCRIBED)] = NO_INFORMATION
    return Costmap(data, grid.resolution, grid.origin[:2])


def scipy_graph(costs: np.ndarray):
    """The planner's graph (8 neighbours, step length x entered cell's cost) as a scipy CSR matrix."""
    h, w = costs.shape
    idx = np.arange(h * w).reshape(h, w)
    ok = np.isfinite(costs)
    src, dst, weight = [], [], []
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr or dc:
                a = (slice(max(0, -dr), h - max(0, dr)), slice(max(0, -dc), w - max(0, dc)))
                b = (slice(max(0, dr), h - max(0, -dr)), slice(max(0, dc), w - max(0, -dc)))
                m = ok[a] & ok[b]
                src.append(idx[a][m])
                dst.append(idx[b][m])
                weight.append(math.hypot(dr, dc) * costs[b][m])
    edges = (np.concatenate(src), np.concatenate(dst))
    return coo_matrix((np.concatenate(weight), edges), shape=(h * w, h * w)).tocsr()


def scipy_cost(costs: np.ndarray, start: tuple[int, int], goal: tuple[int, int], graph=None) -> float:
    """The same graph solved by scipy (``graph``: :func:`scipy_graph` of ``costs``, built here if not given)."""
    w = costs.shape[1]
    graph = scipy_graph(costs) if graph is None else graph
    return float(dijkstra(graph, indices=start[0] * w + start[1])[goal[0] * w + goal[1]])


def steps_cost(costs: np.ndarray, cells: np.ndarray) -> float:
    d = np.abs(np.diff(cells, axis=0))
    assert d.max() <= 1 and d.sum(axis=1).min() >= 1, "cells must be 8-connected neighbours"
    return float((np.where(d.sum(axis=1) == 2, math.sqrt(2.0), 1.0) * costs[cells[1:, 0], cells[1:, 1]]).sum())


def world(costmap: Costmap, cell: tuple[int, int]) -> tuple[float, float]:
    x, y = costmap.cell_to_world(*cell)
    return float(x), float(y)


@pytest.mark.usefixtures("grid_search")
def test_random_grids_are_solved_optimally_like_scipy_dijkstra():
    rng = np.random.default_rng(3)
    for _ in range(60):
        h, w = (int(v) for v in rng.integers(2, 30, 2))
        data = np.where(rng.random((h, w)) < rng.uniform(0.0, 0.4), LETHAL, 0)
        data = np.where(data == 0, rng.integers(0, 253, (h, w)) * (rng.random((h, w)) < 0.5), data).astype(np.uint8)
        costs = cell_costs(Costmap(data, 0.05), RAW)
        free = np.argwhere(data < INSCRIBED)
        if len(free) < 2:
            continue
        a, b = (tuple(int(v) for v in free[i]) for i in rng.integers(len(free), size=2))
        expected = scipy_cost(costs, a, b)
        if math.isinf(expected):
            with pytest.raises(NoPathError) as err:
                search(costs, a, b)
            assert err.value.reason == "no path"
            continue
        cells, cost = search(costs, a, b)
        assert cost == pytest.approx(expected, rel=1e-12)
        assert tuple(cells[0]) == a and tuple(cells[-1]) == b
        if a != b:
            assert steps_cost(costs, cells) == pytest.approx(cost, rel=1e-12)


@pytest.mark.usefixtures("grid_search")
def test_hand_built_grid_takes_the_cheaper_detour():
    data = np.zeros((5, 9), np.uint8)
    data[1:4, 4] = 200  # a costly band straight ahead, free around it
    data[0, 4] = data[4, 4] = LETHAL
    costmap = Costmap(data, 0.1)
    cfg = PlannerConfig(neutral_cost=50.0, cost_weight=200.0, smoothing={"enabled": False})
    cells, cost = search(cell_costs(costmap, cfg), (2, 0), (2, 8))
    assert cost == pytest.approx(7 * 50.0 + (50.0 + 200.0 * 200 / 252))  # straight: the band costs less than a detour
    data[1:4, 4] = 252
    data[2, 4] = LETHAL
    cells, cost = search(cell_costs(costmap, cfg), (2, 0), (2, 8))
    assert cost == pytest.approx(scipy_cost(cell_costs(costmap, cfg), (2, 0), (2, 8)), rel=1e-12)
    assert {tuple(c) for c in cells} & {(1, 4), (3, 4)}
    path = plan(costmap, world(costmap, (2, 0)), world(costmap, (2, 8)), cfg)
    assert path.cost == pytest.approx(cost * 0.1 / 50.0)
    assert path.points[0] == pytest.approx(world(costmap, (2, 0)))
    assert path.points[-1] == pytest.approx(world(costmap, (2, 8)))


def test_path_keeps_to_the_middle_of_a_corridor_and_off_the_inner_corner():
    res = 0.05
    walls = np.ones((120, 120), bool)
    walls[10:50, 10:110] = False  # a 2 m wide corridor east ...
    walls[10:110, 70:110] = False  # ... turning north
    costmap = Costmap(inflate(walls, res), res)
    start, goal = (1.3, 1.5), (4.5, 4.7)
    aware = plan(costmap, start, goal)
    blind = plan(costmap, start, goal, PlannerConfig(cost_weight=0.0))
    aware_costs = costmap.costs_at(aware.points[:, 0], aware.points[:, 1])
    blind_costs = costmap.costs_at(blind.points[:, 0], blind.points[:, 1])
    assert aware_costs.max() < 60  # clearance > 0.73 m everywhere
    assert blind_costs.max() > aware_costs.max()  # the shortest path cuts the corner close to the wall
    assert aware_costs.max() < INSCRIBED and blind_costs.max() < INSCRIBED


def test_failures_are_reported_with_a_reason():
    data = np.zeros((40, 40), np.uint8)
    data[20, :] = LETHAL  # a wall splits the map
    data[30:36, 30:36] = LETHAL
    costmap = Costmap(data, 0.05, (-1.0, -1.0))
    cases = [
        ((-0.5, -0.5), (-0.5, 0.5), "no path"),
        (world(costmap, (20, 5)), (-0.5, -0.5), "start in obstacle"),
        ((-0.5, -0.5), world(costmap, (33, 33)), "goal in obstacle"),
        ((5.0, 5.0), (-0.5, -0.5), "start outside map"),
        ((-0.5, -0.5), (-0.5, -9.0), "goal outside map"),
    ]
    cfg = PlannerConfig(goal_tolerance=0.1)
    for start, goal, reason in cases:
        with pytest.raises(NoPathError) as err:
            plan(costmap, start, goal, cfg)
        assert err.value.reason == reason, (start, goal)
        assert reason in str(err.value)


def test_goal_inside_an_obstacle_moves_to_the_nearest_free_cell_within_tolerance():
    data = np.zeros((40, 40), np.uint8)
    data[10:20, 10:20] = LETHAL
    costmap = Costmap(data, 0.05)
    goal = world(costmap, (15, 18))  # 0.1 m inside the east face
    path = plan(costmap, world(costmap, (15, 35)), goal, PlannerConfig(goal_tolerance=0.3))
    end = path.points[-1]
    assert costmap.cost_at(*end) == 0
    assert math.hypot(end[0] - goal[0], end[1] - goal[1]) == pytest.approx(0.1)
    with pytest.raises(NoPathError, match="goal in obstacle"):
        plan(costmap, world(costmap, (15, 35)), world(costmap, (15, 15)), PlannerConfig(goal_tolerance=0.2))


def test_unknown_cells_are_avoided_unless_allowed():
    data = np.zeros((20, 30), np.uint8)
    data[:, 15] = NO_INFORMATION
    costmap = Costmap(data, 0.05)
    start, goal = world(costmap, (10, 2)), world(costmap, (10, 27))
    with pytest.raises(NoPathError, match="no path"):
        plan(costmap, start, goal)
    path = plan(costmap, start, goal, PlannerConfig(allow_unknown=True))
    assert path.length == pytest.approx(1.25, abs=1e-9)


def test_goal_pose_sets_the_final_heading():
    costmap = Costmap(np.zeros((40, 40), np.uint8), 0.05)
    path = plan(costmap, Pose2D(0.2, 0.2, 0.0), Pose2D(1.8, 1.0, 2.5))
    assert path.headings[-1] == pytest.approx(2.5)
    assert path.headings[0] == pytest.approx(math.atan2(0.8, 1.6), abs=0.05)
    assert path.length == pytest.approx(math.hypot(1.6, 0.8), abs=1e-6)


def test_care_home_between_rooms():
    costmap = map_costmap(CARE_HOME)
    lounge, room3, corridor = (6.5, 2.5), (12.0, 8.0), (1.5, 5.3)
    for a, b in ((lounge, room3), (corridor, lounge), (room3, corridor)):
        path = plan(costmap, a, b)
        costs = costmap.costs_at(path.points[:, 0], path.points[:, 1])
        assert costs.max() < INSCRIBED
        assert path.length >= math.hypot(b[0] - a[0], b[1] - a[1])
        assert path.points[0] == pytest.approx(a) and path.points[-1] == pytest.approx(b)
        gaps = np.hypot(*np.diff(path.points, axis=0).T)
        assert gaps.max() <= 0.05 + 1e-9
    path = plan(costmap, lounge, room3)
    door = (path.points[:, 1] > 4.4) & (path.points[:, 1] < 4.6)  # crosses the corridor's south wall at a door
    assert np.all((path.points[door, 0] > 4.0) & (path.points[door, 0] < 5.4) | (path.points[door, 0] > 10.0))


def test_turtlebot3_world_around_the_pillars():
    costmap = map_costmap(TURTLEBOT3)
    a, b = (-1.8, -0.5), (1.8, 0.5)
    path = plan(costmap, a, b)
    assert costmap.costs_at(path.points[:, 0], path.points[:, 1]).max() < INSCRIBED
    assert math.hypot(b[0] - a[0], b[1] - a[1]) <= path.length < 1.5 * math.hypot(b[0] - a[0], b[1] - a[1])
    raw = plan(costmap, a, b, RAW)
    s, g = costmap.world_to_cell(a[0], a[1]), costmap.world_to_cell(b[0], b[1])
    costs = cell_costs(costmap, RAW)
    expected = scipy_cost(costs, (int(s[0]), int(s[1])), (int(g[0]), int(g[1])))
    assert raw.cost == pytest.approx(expected * costmap.resolution / RAW.neutral_cost, rel=1e-12)


@pytest.mark.usefixtures("grid_search")
@pytest.mark.parametrize("path", [TURTLEBOT3, WILLOW], ids=["turtlebot3", "willow"])
def test_random_queries_on_real_maps_cost_what_scipy_finds(path: FsPath) -> None:
    """Ends on free and on inflated cells of the map's largest free area, and goals in areas it does not reach (a
    room walled off by the map, or by a lethal ring drawn into it where the map has none)."""
    costmap = map_costmap(path)
    costs = cell_costs(costmap, RAW)
    labels, _ = ndimage.label(np.isfinite(costs), structure=np.ones((3, 3), bool))
    if labels.max() < 2:
        r, c = (int(v) for v in np.argwhere(costmap.data == 0)[0])
        costs[r - 1 : r + 6, c - 1 : c + 6] = np.inf
        costs[r : r + 5, c : c + 5] = cell_costs(costmap, RAW)[r : r + 5, c : c + 5]
        labels, _ = ndimage.label(np.isfinite(costs), structure=np.ones((3, 3), bool))
    graph = scipy_graph(costs)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    main = np.argwhere(labels == sizes.argmax())
    inflated = np.argwhere((labels == sizes.argmax()) & (costmap.data > 0))
    elsewhere = np.argwhere((labels > 0) & (labels != sizes.argmax()))
    assert len(inflated) and len(elsewhere)
    rng = np.random.default_rng(7)

    def pick(cells: np.ndarray) -> tuple[int, int]:
        r, c = cells[rng.integers(len(cells))]
        return int(r), int(c)

    for a, b in [(pick(main), pick(main)) for _ in range(3)] + [(pick(inflated), pick(inflated)) for _ in range(3)]:
        cells, cost = search(costs, a, b)
        assert cost == pytest.approx(scipy_cost(costs, a, b, graph), rel=1e-12)
        assert tuple(cells[0]) == a and tuple(cells[-1]) == b
        assert steps_cost(costs, cells) == pytest.approx(cost, rel=1e-12)
    for _ in range(2):
        a, b = pick(main), pick(elsewhere)
        assert math.isinf(scipy_cost(costs, a, b, graph))
        with pytest.raises(NoPathError) as err:
            search(costs, a, b)
        assert err.value.reason == "no path"


def test_a_start_on_an_inscribed_cell_leaves_through_inscribed_cells_only() -> None:
    data = np.zeros((40, 40), np.uint8)
    data[25:, :] = LETHAL  # a wall
    data[20:25, :] = INSCRIBED  # its inscribed band
    costmap = Costmap(data, 0.05, (0.0, 0.0))
    start, goal = world(costmap, (23, 10)), world(costmap, (5, 30))
    path = plan(costmap, start, goal)
    assert np.allclose(path.points[-1], goal)
    costs = costmap.costs_at(path.points[:, 0], path.points[:, 1])
    assert costs.max() < LETHAL and costs[-5:].max() < INSCRIBED
    with pytest.raises(NoPathError, match="start in obstacle"):
        plan(costmap, start, goal, PlannerConfig(start_escape=0.0))
    with pytest.raises(NoPathError, match="no path"):  # free space lies beyond the escape radius
        plan(costmap, start, goal, PlannerConfig(start_escape=0.1))


def test_the_escape_zone_reaches_its_radius_and_a_goal_in_it_still_moves_to_free_space() -> None:
    data = np.zeros((40, 40), np.uint8)
    data[13:, :] = INSCRIBED  # free space ends 7 cells (0.35 m) above the start
    costmap = Costmap(data, 0.05, (0.0, 0.0))
    start = world(costmap, (20, 20))
    _, _, zone = costmap.escape_zone(20, 20, 0.35)
    assert zone.sum() == 149  # every cell centre within 0.35 m, the four at exactly 0.35 m on the axes too
    assert plan(costmap, start, world(costmap, (5, 20))).length > 0.0
    goal = world(costmap, (18, 20))  # inscribed, inside the start's escape zone
    path = plan(costmap, start, goal, PlannerConfig(goal_tolerance=0.5))
    assert costmap.cost_at(*path.points[-1]) < INSCRIBED  # moved to the nearest free cell, as any inscribed goal


@pytest.mark.parametrize(
    "shape, blocked, start, goal",
    [
        ((1, 12), [], (0, 0), (0, 11)),  # one row
        ((12, 1), [], (11, 0), (0, 0)),  # one column
        ((1, 12), [(0, 5)], (0, 0), (0, 11)),  # one row cut: unreachable
        ((9, 9), [(r, c) for r in range(1, 9) for c in range(1, 9) if (r, c) != (8, 8)], (0, 8), (8, 0)),  # the rim
        ((9, 9), [(7, 7), (7, 8), (8, 7)], (0, 0), (8, 8)),  # a walled-off corner: unreachable
        ((6, 7), [], (3, 3), (3, 3)),  # start == goal
    ],
    ids=["row", "column", "row-cut", "rim", "corner-walled-off", "start-is-goal"],
)
def test_edge_cases_cost_what_scipy_finds_on_both_searches(
    grid_search: str, monkeypatch: pytest.MonkeyPatch, shape, blocked, start, goal
) -> None:
    from mobika_server.planning import global_planner

    numpy_runs = []
    bidirectional = global_planner._bidirectional
    monkeypatch.setattr(global_planner, "_bidirectional", lambda *a: numpy_runs.append(a) or bidirectional(*a))
    data = np.zeros(shape, np.uint8)
    data[tuple(np.array(blocked, dtype=np.int64).reshape(-1, 2).T)] = LETHAL
    data[data == 0] = np.arange(int((data == 0).sum())) % 200  # uneven costs: one cheapest path
    costs = cell_costs(Costmap(data, 0.05), RAW)
    expected = scipy_cost(costs, start, goal)
    if math.isinf(expected):
        with pytest.raises(NoPathError, match="no path"):
            search(costs, start, goal)
    else:
        cells, cost = search(costs, start, goal)
        assert cost == pytest.approx(expected, rel=1e-12)
        assert cells.dtype == np.int64 and cells.shape[1] == 2
        assert tuple(cells[0]) == start and tuple(cells[-1]) == goal
        if start == goal:
            assert cost == 0.0 and len(cells) == 2
        else:
            assert steps_cost(costs, cells) == pytest.approx(cost, rel=1e-12)
            assert np.isfinite(costs[cells[:, 0], cells[:, 1]]).all()
    assert bool(numpy_runs) == (grid_search == "numpy" and start != goal)


def searched_like_scipy(costs: np.ndarray, rng: np.random.Generator) -> int:
    """A random pair of free cells searched and checked against scipy; 1 if it was compared, 0 if unreachable."""
    free = np.argwhere(np.isfinite(costs))
    a, b = (tuple(int(v) for v in free[i]) for i in rng.integers(len(free), size=2))
    expected = scipy_cost(costs, a, b)
    if math.isinf(expected) or a == b:
        return 0
    cells, cost = search(costs, a, b)
    assert cost == pytest.approx(expected, rel=1e-12)
    assert steps_cost(costs, cells) == pytest.approx(cost, rel=1e-12)
    return 1


@pytest.mark.skipif(compiled.gridsearch is None, reason="the _gridsearch extension is not built")
def test_costs_of_more_than_255_values_are_searched_as_doubles_like_scipy():
    """The A* reads a byte per cell where the costs hold at most 255 finite values; beyond that, the doubles."""
    rng = np.random.default_rng(5)
    compared = 0
    for _ in range(20):
        h, w = (int(v) for v in rng.integers(20, 40, 2))
        compared += searched_like_scipy(np.where(rng.random((h, w)) < 0.2, np.inf, rng.uniform(1.0, 9.0, (h, w))), rng)
    assert compared >= 10


@pytest.mark.usefixtures("grid_search")
def test_the_widest_cost_range_the_config_allows_is_searched_like_scipy():
    """neutral_cost 0.01 with cost_weight 1e5: ten million times the cheapest step (the A*'s buckets widen)."""
    cfg = PlannerConfig(neutral_cost=0.01, cost_weight=1e5)
    rng = np.random.default_rng(11)
    compared = 0
    for _ in range(10):
        data = rng.integers(0, 253, (40, 50)).astype(np.uint8)
        data[rng.random(data.shape) < 0.15] = LETHAL
        compared += searched_like_scipy(cell_costs(Costmap(data, 0.05), cfg), rng)
    assert compared >= 5
