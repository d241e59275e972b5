"""The simulator's collision model (sim/collision.py): built with the simulator, rebuilt when the world changes."""

import numpy as np
from conftest import WORLDS

from mobika_server.sim.collision import CollisionModel
from mobika_server.sim.entities import SimObject
from mobika_server.sim.world import load_world

HEIGHT = 1.25  # [m] the robot's


def test_the_rasters_are_built_with_the_model_not_at_the_first_moving_step() -> None:
    world = load_world(WORLDS / "care_home.toml")
    model = CollisionModel(world, HEIGHT)
    assert model.built_for == (world.static_version, world.persons_version)


def test_a_box_added_to_the_world_is_met_at_the_next_query() -> None:
    world = load_world(WORLDS / "turtlebot3_world.toml")
    model = CollisionModel(world, HEIGHT)
    x, y = -1.1, 1.6  # [m] a free spot of the arena
    before = model.clearance(x, y)
    assert before > 0.3
    square = np.array([[x + 0.1, y - 0.1], [x + 0.3, y - 0.1], [x + 0.3, y + 0.1], [x + 0.1, y + 0.1]])
    world.add_object(SimObject("box", "furniture", [square], 0.0, 0.8))
    assert model.built_for[0] != world.static_version
    assert abs(model.clearance(x, y) - 0.1) < 0.06
    assert model.built_for == (world.static_version, world.persons_version)
