"""What a simulated contact touched (sim/contact.py), and eval approach saying so per collision (issue 24)."""

import math

from conftest import WORLDS

from mobika_server.evaluation import approach
from mobika_server.messages import Pose2D
from mobika_server.sim.contact import touched
from mobika_server.sim.world import load_world

HEIGHT = 1.25  # [m] the robot's


def test_a_person_s_torso_a_leg_a_pillar_and_a_sofa_are_told_apart() -> None:
    arena = load_world(WORLDS / "turtlebot3_world.toml")
    c = touched(arena, Pose2D(1.668, -0.052, math.radians(-115.0)), HEIGHT, 37.0)  # the eval's contact
    assert (c.kind, c.name, c.part) == ("person", "east", "torso")
    assert math.hypot(c.point[0] - 1.77, c.point[1] - -0.28) < 0.01 and 0.24 < c.clearance < 0.26
    low = touched(arena, Pose2D(1.9, -0.5 + 0.1 + 0.06 + 0.2, 0.0), 0.5, 0.0)  # below the torso: the leg
    assert (low.kind, low.name, low.part) == ("person", "east", "leg")
    assert math.isclose(low.clearance, 0.2, abs_tol=1e-6)
    pillar = touched(arena, Pose2D(1.1, 0.4, 0.0), HEIGHT, 0.0)  # north of the pillar at (1.1, 0)
    assert pillar.kind == "wall" and pillar.name == "" and abs(pillar.point[0] - 1.1) < 0.15 and pillar.point[1] < 0.4
    lab = load_world(WORLDS / "lab.toml")
    sofa = touched(lab, Pose2D(2.5, 1.3, 0.0), HEIGHT, 0.0)
    assert (sofa.kind, sofa.name) == ("object", "sofa/base") and sofa.clearance < 0.6  # the part touched


def test_eval_approach_lists_each_collision_with_what_was_hit_and_the_robot_pose() -> None:
    c = touched(load_world(WORLDS / "turtlebot3_world.toml"), Pose2D(1.668, -0.052, math.radians(-115.0)), HEIGHT, 37)
    text = approach.describe(c.as_dict())
    assert text == "person east's torso at (1.77, -0.28); robot at (1.67, -0.05) facing -115 deg"
