"""Kidnapped in lockstep: in the care home's resident room (one of two alike) and in the ROS map's arena the robot
finds itself; carried off the map it says that it cannot, and stops."""

import math

from conftest import WORLDS

from mobika_server.evaluation import localization as loc
from mobika_server.evaluation.harness import EvalRobot
from mobika_server.messages import Pose2D


def test_a_kidnap_in_the_care_home_and_in_the_arena_is_found_never_falsely() -> None:
    # the care home's lands in resident room 2, which room 1 matches but for a few cm (reported ambiguous, never
    # found, before); the arena's drew a spot beyond the ROS map's unknown border (no place found, before)
    for world, start in (("care_home", Pose2D(1.5, 5.3, 0.0)), ("turtlebot3_world", Pose2D(-1.975, -0.025, 0.0))):
        r = loc.kidnaps(WORLDS / f"{world}.toml", 1, 1, start=start)
        assert r["relocalized"] == 1 and r["false_locks"] == 0, (world, r["not_relocalized"])


def test_carried_off_the_map_the_robot_says_it_cannot_find_itself_and_stops() -> None:
    ev = EvalRobot(WORLDS / "turtlebot3_world.toml", 1)
    try:
        ev.place(Pose2D(-1.975, -0.025, 0.0))
        ev.sim.set_truth(Pose2D(7.5, 2.8, 2.7))  # outside the arena: the map holds nothing known there
        for _ in range(400):  # 40 s
            ev.run.advance(0.1)
        st = ev.robot.relocalization.status()
        assert ev.robot.localization.quality == "lost"
        assert st["state"] == "gave_up" and st["message"].startswith("cannot find itself"), st["message"]
        still, searches = ev.sim.truth(), st["searches"]
        ev.run.advance(10.0)
        after = ev.sim.truth()
        assert math.hypot(after.x - still.x, after.y - still.y) < 0.01 and abs(after.theta - still.theta) < 0.01
        assert ev.robot.relocalization.status()["searches"] == searches  # no more searching in place
    finally:
        ev.close()
