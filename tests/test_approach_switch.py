"""The approach tracker against flicker: a cheaper cell replaces the held goal once cheaper for switch_after."""

from __future__ import annotations

import math

import numpy as np

from mobika_server.mapping.costmap_grid import Costmap
from mobika_server.messages import Pose2D
from mobika_server.planning.approach import ApproachConfig, ApproachTracker, plan_approach

RES = 0.05
CFG = ApproachConfig(visibility=False)
PERSON = Pose2D(3.0, 3.0, math.pi / 2)  # sitting, facing +y: the side sectors lie east and west of them
BEHIND = [Pose2D(3.0 + dx, 5.5) for dx in (0.0, -0.04, 0.04, -0.02, 0.03)]  # the sides tie from here


def flat() -> Costmap:
    return Costmap(np.zeros((round(6.0 / RES), round(6.0 / RES)), dtype=np.uint8), RES, (0.0, 0.0))


def side(x: float) -> float:
    return math.copysign(1.0, x - PERSON.x)


def test_a_cheaper_cell_replaces_the_held_goal_only_after_switch_after_without_a_break() -> None:
    costmap, tracker = flat(), ApproachTracker(CFG)
    first = tracker.update(plan_approach(costmap, BEHIND[0], PERSON, "sitting", CFG), BEHIND[0], 0.0)
    other = Pose2D(3.0 - 2.5 * side(first.x), 3.0)  # beside the other sector: its cells are clearly cheaper
    plan = plan_approach(costmap, other, PERSON, "sitting", CFG)
    assert side(plan.goal.x) != side(first.x)
    for t in (0.1, 0.5, 1.0):
        assert tracker.update(plan, other, t) == first and tracker.reason == "kept"
    tracker.update(plan_approach(costmap, BEHIND[0], PERSON, "sitting", CFG), BEHIND[0], 1.05)  # a break
    for t in (1.1, 1.6, 2.05):
        assert tracker.update(plan, other, t) == first and tracker.reason == "kept"
    assert tracker.update(plan, other, 2.1) == plan.goal and tracker.reason == "improved"
