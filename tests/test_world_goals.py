"""Goals on any world: reachable free cells, seeded far goals, and the approach eval's start or its fallback."""

import math

import numpy as np
import pytest

from mobika_server.evaluation.world_goals import (
    beside_lying,
    body_distance,
    far_goals,
    reachable_free,
    stand_or_fallback,
)
from mobika_server.mapping.costmap_grid import FREE_SPACE, INSCRIBED, LETHAL, Costmap
from mobika_server.messages import Pose2D


def two_rooms() -> Costmap:
    """10 x 4 m at 0.1 m: a room x 0..6 m, a wall at x = 6 m, and a closed hallway x 6.1..10 m (no door)."""
    data = np.full((40, 100), FREE_SPACE, dtype=np.uint8)
    data[[0, -1], :] = LETHAL
    data[:, [0, -1]] = LETHAL
    data[:, 60] = LETHAL
    data[:, [59, 61]] = INSCRIBED
    return Costmap(data, 0.1, (0.0, 0.0))


def test_the_reachable_free_cells_are_those_of_the_starts_part_only() -> None:
    cells = reachable_free(two_rooms(), 1.0, 2.0)
    assert len(cells) and cells[:, 0].max() < 6.0  # never in the closed hallway behind the wall
    assert len(reachable_free(two_rooms(), 6.05, 2.0)) == 0  # on the wall: nothing


def test_far_goals_are_seeded_reachable_far_apart_and_end_back_at_the_start() -> None:
    cm, start = two_rooms(), Pose2D(1.0, 2.0, 0.0)
    cells = reachable_free(cm, start.x, start.y)
    goals = far_goals(cells, start, 4, np.random.default_rng(3))
    again = far_goals(cells, start, 4, np.random.default_rng(3))
    assert [(g.x, g.y, g.theta) for g in goals] == [(g.x, g.y, g.theta) for g in again]
    assert goals[-1] == start and all(g.x < 6.0 for g in goals)
    assert math.hypot(goals[0].x - start.x, goals[0].y - start.y) > 3.0  # far, not the nearest free cell


def test_the_start_is_kept_where_the_robot_can_stand_even_near_a_person() -> None:
    start = Pose2D(1.0, 2.0, 0.5)
    assert stand_or_fallback(two_rooms(), start, [(1.5, 2.0)], 1.0, 1.3) == start


def test_a_start_the_robot_cannot_stand_at_falls_back_to_a_cell_that_reaches_every_person() -> None:
    cm = two_rooms()
    on_wall = Pose2D(6.0, 2.0, 0.0)
    persons = [(2.0, 2.0), (4.0, 1.0)]
    pick = stand_or_fallback(cm, on_wall, persons, 1.0, 1.3)
    assert pick.x < 6.0 and min(math.hypot(pick.x - x, pick.y - y) for x, y in persons) >= 1.0
    assert cm.cost_at(pick.x, pick.y) == FREE_SPACE
    with pytest.raises(ValueError, match="reaches every person"):  # one person in the room, one in the hallway
        stand_or_fallback(cm, on_wall, [(2.0, 2.0), (8.0, 2.0)], 1.0, 1.3)


def test_goals_beside_a_lying_body_stand_clear_of_it_by_its_head_then_its_feet() -> None:
    person = (3.0, 2.0, 0.0)  # head to the east (x 2.15..3.85, y 1.8..2.2)
    d = body_distance(np.array([3.0, 3.85, 5.0]), np.array([2.0, 2.2, 2.0]), person)
    assert d.tolist() == pytest.approx([0.0, 0.0, 1.15])  # inside, on its edge, 1.15 m beyond its head
    cells = reachable_free(two_rooms(), 1.0, 2.0, max_cost=FREE_SPACE)
    head, feet = beside_lying(cells, person, 0.6, 1.0)
    for goal in (head, feet):
        assert 0.6 <= float(body_distance(goal.x, goal.y, person)) <= 1.0
        assert abs(math.atan2(2.0 - goal.y, 3.0 - goal.x) - goal.theta) < 1e-9  # facing the body
    assert head.x > 3.0 > feet.x
    assert beside_lying(cells, person, 5.0, 6.0) == []  # no free cell that far in the room: no goal
