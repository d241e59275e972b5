"""The approach's drive keeps off the approached person's torso, which the lidar below it does not see (issue 24:
the arena's east person was touched at the shoulder on the way to a goal in front of her)."""

import math

import numpy as np
from conftest import WORLDS

from mobika_server.evaluation import approach
from mobika_server.evaluation.harness import EvalRobot
from mobika_server.mapping.costmap_grid import LETHAL, Costmap
from mobika_server.mapping.inflation import inflate_costmap
from mobika_server.mapping.map_io import load_map
from mobika_server.messages import Pose2D
from mobika_server.navigation.service import with_keepout
from mobika_server.planning.global_planner import plan
from mobika_server.sim.body import body_primitives
from mobika_server.tasks.approach import ApproachTaskConfig
from mobika_server.tasks.approached_body import torso_keepout

RADIUS = 0.25
TASK = ApproachTaskConfig()
PERSON = Pose2D(2.0, 2.0, math.pi)  # standing, facing west; legs 0.1 m either side, the torso 0.26 x 0.44 m
EAST = Pose2D(1.9, -0.5, math.pi)  # the arena's east person (turtlebot3_world.toml)


def torso_gap(points: np.ndarray, person: Pose2D) -> float:
    """Smallest distance [m] from the points to the simulated standing torso's box (its footprint)."""
    c, s = math.cos(-person.theta), math.sin(-person.theta)
    dx, dy = points[:, 0] - person.x, points[:, 1] - person.y
    fx, fy = c * dx - s * dy, s * dx + c * dy
    ex, ey = np.maximum(np.abs(fx) - 0.13, 0.0), np.maximum(np.abs(fy) - 0.22, 0.0)
    return float(np.hypot(ex, ey).min())


def arena_costmap() -> Costmap:
    """The arena's map and what the lidar sees of the east person (two legs), inflated as the costmap does."""
    grid = load_map(WORLDS / "turtlebot3_world.yaml")
    data = np.where(grid.data >= 50, LETHAL, 0).astype(np.uint8)
    costmap = Costmap(data, grid.resolution, grid.origin[:2])
    x, y = costmap.cell_to_world(*np.mgrid[0 : data.shape[0], 0 : data.shape[1]])
    for cx, cy, r, _z0, _z1 in body_primitives(EAST.x, EAST.y, EAST.theta, "standing")[1]:
        data[np.hypot(x - cx, y - cy) <= r + 0.025] = LETHAL
    return Costmap(inflate_costmap(data, grid.resolution, RADIUS, 0.55, 3.0), grid.resolution, grid.origin[:2])


def test_the_plan_to_a_front_goal_keeps_the_robot_off_the_torso() -> None:
    """The eval's plan from the north corridor to 0.475 m before her passed 0.214 m from her shoulder."""
    start, goal = Pose2D(1.4, 0.52, 0.0), Pose2D(1.425, -0.475, 0.0)
    costmap = arena_costmap()
    assert torso_gap(plan(costmap, start, goal).points, EAST) < RADIUS  # her legs alone: the plan touches her
    discs = torso_keepout(EAST, "standing", start, goal, RADIUS, TASK.torso_width, TASK.torso_depth)
    kept = plan(with_keepout(costmap, discs), start, goal)
    assert torso_gap(kept.points, EAST) >= RADIUS
    assert math.hypot(*(kept.points[-1] - (goal.x, goal.y))) < 0.05


def test_the_keepout_covers_the_torso_never_the_goal_or_the_robot_and_not_a_lying_person() -> None:
    goal, robot = Pose2D(1.525, 2.0), Pose2D(2.0, 3.0)
    discs = torso_keepout(PERSON, "sitting", robot, goal, RADIUS, TASK.torso_width, TASK.torso_depth)
    assert len(discs) == 3
    rng = np.random.default_rng(3)
    pts = rng.uniform(0.0, 4.0, (20000, 2))
    near = np.array([torso_gap(p[None], PERSON) < RADIUS for p in pts])  # the robot there touches the torso box
    inside = np.zeros(len(pts), dtype=bool)
    for x, y, hard, soft in discs:
        inside |= np.hypot(pts[:, 0] - x, pts[:, 1] - y) < hard
        assert soft > hard
        assert math.hypot(goal.x - x, goal.y - y) > hard and math.hypot(robot.x - x, robot.y - y) > hard
    assert near.any() and inside[near].all()
    assert torso_keepout(PERSON, "lying", robot, goal, RADIUS, TASK.torso_width, TASK.torso_depth) == []
    close = Pose2D(1.6, 2.0)  # the robot already at 0.4 m: no core reaches it
    assert all(math.hypot(close.x - x, close.y - y) > h for x, y, h, _s in
               torso_keepout(PERSON, "standing", close, goal, RADIUS, TASK.torso_width, TASK.torso_depth))


def test_the_approach_task_plans_its_drive_with_the_torso_keepout() -> None:
    ev = EvalRobot(WORLDS / "turtlebot3_world.toml", 1, approach.DETECTORS["omniscient"])
    asked: list[list] = []
    nav = ev.robot.nav
    plain = nav.request_plan

    def request_plan(start, goal, keepout=()):
        asked.append(list(keepout))
        return plain(start, goal, keepout)

    nav.request_plan = request_plan
    try:
        ev.place(Pose2D(0.5, 0.5, 0.0))
        task = ev.robot.submit_approach("east", "front", None, 50)
        ev.run.advance(2.0)
        state = task.state.value
    finally:
        ev.close()
    assert state == "running" and asked
    near = [[d for d in k if math.hypot(d[0] - EAST.x, d[1] - EAST.y) < 0.2] for k in asked]
    assert all(len(n) == 3 for n in near), near  # the torso's three discs in every plan the drive asked for
