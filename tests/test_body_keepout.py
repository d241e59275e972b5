"""The approached person's torso discs: they cover the shoulders, grown by the robot, and never reach its ends."""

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
from mobika_server.tasks.body_keepout import MARGIN, SHOULDER_HALF, TORSO_HALF_DEPTH, torso_keepout

RADIUS = 0.25
EAST = Pose2D(1.9, -0.5, math.pi)  # the arena's east resident (turtlebot3_world.toml), standing, facing west


def inside_a_core(discs, x: float, y: float) -> bool:
    return any(math.hypot(x - cx, y - cy) < hard for cx, cy, hard, _soft in discs)


def test_a_robot_centre_outside_every_core_keeps_its_radius_from_the_torso() -> None:
    person = Pose2D(2.0, 1.0, math.radians(30))  # facing 30 deg
    far_robot, far_goal = Pose2D(6.0, 1.0), Pose2D(2.0 + 0.8 * math.cos(0.5), 1.0 + 0.8 * math.sin(0.5))
    discs = torso_keepout(person, "standing", RADIUS, far_robot, far_goal)
    assert len(discs) == 5 and all(soft > hard for *_c, hard, soft in discs)
    c, s = math.cos(person.theta), math.sin(person.theta)
    fwd, side = np.meshgrid(np.linspace(-TORSO_HALF_DEPTH, TORSO_HALF_DEPTH, 9), np.linspace(-SHOULDER_HALF, SHOULDER_HALF, 17))
    torso = np.column_stack([person.x + fwd.ravel() * c - side.ravel() * s, person.y + fwd.ravel() * s + side.ravel() * c])
    for a in np.linspace(0, 2 * math.pi, 72, endpoint=False):  # robot centres all round, 0.2-0.6 m from the centre
        for r in np.linspace(0.2, 0.6, 41):
            x, y = person.x + r * math.cos(a), person.y + r * math.sin(a)
            if not inside_a_core(discs, x, y):
                assert np.min(np.hypot(torso[:, 0] - x, torso[:, 1] - y)) >= RADIUS + MARGIN - 0.01
    assert not inside_a_core(discs, person.x + 0.45 * c, person.y + 0.45 * s)  # the paper's r_min in front stays free


def test_the_cores_stop_short_of_the_robot_and_the_goal_and_a_lying_person_gets_none() -> None:
    person = Pose2D(0.0, 0.0, 0.0)
    robot, goal = Pose2D(0.30, 0.0), Pose2D(0.0, 0.42)  # in front of her chest, beside her shoulder
    discs = torso_keepout(person, "sitting", RADIUS, robot, goal)
    assert discs and not inside_a_core(discs, robot.x, robot.y) and not inside_a_core(discs, goal.x, goal.y)
    for cx, cy, hard, _soft in discs:
        assert hard <= math.hypot(robot.x - cx, robot.y - cy) - 0.05 + 1e-9
        assert hard <= math.hypot(goal.x - cx, goal.y - cy) - 0.05 + 1e-9
    assert torso_keepout(person, "lying", RADIUS, robot, goal) == []


def torso_gap(points: np.ndarray, person: Pose2D) -> float:
    """Smallest distance [m] from the points to the simulated standing torso's box (0.26 x 0.44 m footprint)."""
    c, s = math.cos(-person.theta), math.sin(-person.theta)
    dx, dy = points[:, 0] - person.x, points[:, 1] - person.y
    fx, fy = c * dx - s * dy, s * dx + c * dy
    return float(np.hypot(np.maximum(np.abs(fx) - TORSO_HALF_DEPTH, 0.0), np.maximum(np.abs(fy) - SHOULDER_HALF, 0.0)).min())


def arena_costmap() -> Costmap:
    """The arena's map and what the lidar sees of the east resident (two legs), inflated as the costmap does."""
    grid = load_map(WORLDS / "turtlebot3_world.yaml")
    data = np.where(grid.data >= 50, LETHAL, 0).astype(np.uint8)
    costmap = Costmap(data, grid.resolution, grid.origin[:2])
    x, y = costmap.cell_to_world(*np.mgrid[0 : data.shape[0], 0 : data.shape[1]])
    for cx, cy, r, _z0, _z1 in body_primitives(EAST.x, EAST.y, EAST.theta, "standing")[1]:
        data[np.hypot(x - cx, y - cy) <= r + 0.025] = LETHAL
    return Costmap(inflate_costmap(data, grid.resolution, RADIUS, 0.55, 3.0), grid.resolution, grid.origin[:2])


def test_the_arena_plan_to_a_front_goal_passes_her_shoulder_without_the_discs_and_keeps_off_it_with_them() -> None:
    start, goal = Pose2D(1.4, 0.52, 0.0), Pose2D(1.425, -0.475, 0.0)  # round the pillar to 0.475 m before her
    costmap = arena_costmap()
    assert torso_gap(plan(costmap, start, goal).points, EAST) < RADIUS  # her legs alone: the plan touches her
    kept = plan(with_keepout(costmap, torso_keepout(EAST, "standing", RADIUS, start, goal)), start, goal)
    assert torso_gap(kept.points, EAST) >= RADIUS
    assert math.hypot(*(kept.points[-1] - (goal.x, goal.y))) < 0.05  # and still ends at the goal


def test_the_approach_task_asks_every_plan_of_its_drive_with_the_torso_discs() -> None:
    ev = EvalRobot(WORLDS / "turtlebot3_world.toml", 1, approach.DETECTORS["omniscient"])
    asked: list[list] = []
    plain = ev.robot.nav.request_plan

    def request_plan(start, goal, keepout=(), current=None):
        asked.append(list(keepout))
        return plain(start, goal, keepout, current)

    ev.robot.nav.request_plan = request_plan
    try:
        ev.place(Pose2D(0.5, 0.5, 0.0))
        task = ev.robot.submit_approach("east", "front", None, 50)
        ev.run.advance(2.0)
        state = task.state.value
    finally:
        ev.close()
    assert state == "running" and asked
    near = [[d for d in k if math.hypot(d[0] - EAST.x, d[1] - EAST.y) < 0.2] for k in asked]
    assert all(len(n) == 5 for n in near), near
