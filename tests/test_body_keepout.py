"""The approached person's torso discs: they cover the shoulders, grown by the robot, and never reach its ends."""

import math

import numpy as np

from mobika_server.messages import Pose2D
from mobika_server.tasks.body_keepout import MARGIN, SHOULDER_HALF, TORSO_HALF_DEPTH, torso_keepout

RADIUS = 0.25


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
