"""Path hysteresis: a replan keeps the followed path while it is passable and about as cheap, and drops it otherwise."""

from __future__ import annotations

import math

import numpy as np
from test_global_planner import inflate

from mobika_server.mapping.costmap_grid import LETHAL, Costmap
from mobika_server.messages import Pose2D
from mobika_server.planning.global_planner import PlannerConfig, cell_costs, plan
from mobika_server.planning.path_keep import polyline_cost, remainder

RES = 0.05
CFG = PlannerConfig()
NEVER = PlannerConfig(keep_ratio=0.0, keep_slack=0.0)


def pillar_room() -> Costmap:
    """A 6 x 4 m room with a 1 x 1 m pillar in the middle: two ways round it, north and south, of equal length."""
    lethal = np.zeros((80, 120), dtype=bool)
    lethal[[0, -1], :] = lethal[:, [0, -1]] = True
    lethal[30:50, 50:70] = True
    return Costmap(inflate(lethal, RES), RES, (0.0, 0.0))


START, GOAL = Pose2D(1.0, 2.0, 0.0), Pose2D(5.0, 2.0, 0.0)


def north(path) -> bool:
    return bool(path.points[len(path.points) // 2][1] > 2.0)


def test_a_path_costs_what_the_planner_says_along_free_space_and_inf_through_an_obstacle() -> None:
    costmap = pillar_room()
    costs = cell_costs(costmap, CFG)
    free = np.array([[0.5, 0.5], [0.5, 3.5]])  # 3 m along the west wall's free strip (cost 0 cells: neutral)
    assert polyline_cost(costmap, costs, free, CFG.neutral_cost) >= 3.0
    through = np.array([[1.0, 2.0], [5.0, 2.0]])  # straight through the pillar
    assert polyline_cost(costmap, costs, through, CFG.neutral_cost) == math.inf
    off = np.array([[1.0, 2.0], [9.0, 2.0]])
    assert polyline_cost(costmap, costs, off, CFG.neutral_cost) == math.inf


def test_the_remainder_starts_at_the_robot_via_its_projection_and_needs_the_robot_near_the_path() -> None:
    points = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    ahead = remainder(points, Pose2D(1.0, 0.1), 0.3)
    assert np.allclose(ahead, [[1.0, 0.1], [1.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    assert remainder(points, Pose2D(1.0, 0.5), 0.3) is None


def test_a_replan_keeps_the_way_round_being_driven_while_it_costs_about_the_same_and_drops_it_when_blocked() -> None:
    costmap = pillar_room()
    first = plan(costmap, START, GOAL, CFG)
    side = north(first)
    drove = Pose2D(START.x + 0.1, START.y, 0.0)  # a replan 0.1 m on
    data = costmap.data.copy()
    y0 = 60 if side else 20  # a mark on the way being driven makes it a little dearer (cost 100 over 0.3 m)
    data[y0 - 3:y0 + 3, 58:64] = np.maximum(data[y0 - 3:y0 + 3, 58:64], 100)
    dearer = Costmap(data, RES, (0.0, 0.0))
    assert north(plan(dearer, drove, GOAL, NEVER)) != side  # without hysteresis: the drive flips round the pillar
    kept = plan(dearer, drove, GOAL, CFG, first)
    assert north(kept) == side and np.allclose(kept.points[0], (drove.x, drove.y))
    blocked = costmap.data.copy()
    rows = slice(50, 80) if side else slice(0, 30)
    blocked[rows, 58:62] = LETHAL  # the way being driven is closed: the other way
    assert north(plan(Costmap(blocked, RES, (0.0, 0.0)), drove, GOAL, CFG, first)) != side
    far = plan(dearer, drove, Pose2D(5.0, 1.0, 0.0), CFG, first)  # another goal: a fresh plan
    assert math.hypot(far.points[-1][0] - 5.0, far.points[-1][1] - 1.0) < 0.05
