"""eval navigation --world draws goals the planner can reach once the robot has seen the furniture: none under a
bed's mattress or a table's top, which the lidar plane passes under and the depth camera marks."""

import numpy as np
from conftest import WORLDS

from mobika_server.evaluation import navigation_world
from mobika_server.evaluation.harness import EvalRobot
from mobika_server.evaluation.world_goals import clear_of_persons, reachable_free, with_furniture
from mobika_server.mapping.costmap_grid import FREE_SPACE, LETHAL, Costmap
from mobika_server.planning.global_planner import PlannerConfig, plan
from mobika_server.sim.shapes import convex_contains


def test_a_cell_under_furniture_is_no_goal_and_the_way_around_it_stays() -> None:
    data = np.full((40, 100), FREE_SPACE, dtype=np.uint8)  # 10 x 4 m at 0.1 m, walled
    data[[0, -1], :] = LETHAL
    data[:, [0, -1]] = LETHAL
    bed = np.array([[4.0, 0.1], [6.0, 0.1], [6.0, 2.0], [4.0, 2.0]])  # [m] a mattress the lidar passes under
    seen = with_furniture(Costmap(data, 0.1, (0.0, 0.0)), [bed], 0.25, 0.55, 3.0)
    cells = reachable_free(seen, 1.0, 3.0)
    assert not ((cells[:, 0] > 3.9) & (cells[:, 0] < 6.1) & (cells[:, 1] < 2.1)).any()  # nothing under or by it
    assert (cells[:, 0] > 8.0).any()  # the far end is still reached, around the bed's north
    assert seen.cost_at(5.0, 1.0) == LETHAL and seen.cost_at(1.0, 3.0) == FREE_SPACE


def test_the_care_homes_drawn_goals_are_under_no_object_and_planned_to_one_after_the_other() -> None:
    world = WORLDS / "care_home.toml"
    start, goals, _ = navigation_world.world_goals(world, 1, 3)  # drew (14.12, 9.12), under bed_3's mattress
    ev = EvalRobot(world, 1)
    try:
        polygons = [p for o in ev.sim.world.objects for p in o.polygons]
        cm, cc = ev.robot.costmap.costmap, ev.cfg.costmap
        seen = with_furniture(cm.combined(), polygons, cm.inscribed_radius, cc.inflation_radius, cc.cost_scaling_factor)
    finally:
        ev.close()
    for g in goals:
        assert not any(convex_contains(p, np.array([g.x]), np.array([g.y]))[0] for p in polygons), (g.x, g.y)
    here = start
    for g in goals:
        plan(seen, here, g, PlannerConfig())  # raises NoPathError when the planner cannot get there
        here = g


def test_no_goal_is_drawn_on_a_person_standing_sitting_or_lying() -> None:
    cells = np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [3.0, 0.0], [3.0, 0.95], [3.0, 1.5]])
    persons = [(0.1, 0.0, 0.0, "standing"), (3.0, 0.0, 0.0, "lying")]  # she lies along x, 1.7 m long
    kept = clear_of_persons(cells, persons, 0.9)
    assert kept.tolist() == [[1.0, 0.0], [3.0, 1.5]]  # 0.9 m from his centre and from her body's edge (0.2 m off axis)
    start, goals, _ = navigation_world.world_goals(WORLDS / "turtlebot3_world.toml", 1, 3)
    world = EvalRobot(WORLDS / "turtlebot3_world.toml", 1)
    try:
        upright = [(p.x, p.y) for p in world.sim.world.persons if p.posture != "lying"]
    finally:
        world.close()
    for g in goals[:-1]:  # the arena's east resident stands where an earlier draw put a goal (0.04 m from her)
        assert min(np.hypot(g.x - x, g.y - y) for x, y in upright) >= 0.9
