"""eval navigation --world: a lying person the world holds is driven beside and past, never over."""

from conftest import WORLDS

from mobika_server.evaluation import localization as loc
from mobika_server.evaluation import navigation_world


def test_a_worlds_own_lying_person_is_driven_beside_and_past_never_over() -> None:
    # the arena's fallen person along the south wall: goals by the head and by the feet, between the pillars
    world = WORLDS / "turtlebot3_world.toml"
    start, _, beside = navigation_world.world_goals(world, 1, 2)
    assert beside is not None and beside[0].id == "fallen" and len(beside[1]) == 3
    assert [dwell for _, dwell in beside[1]] == [30.0, 30.0, 0.0]  # beside the head, beside the feet, the start
    person, legs = beside
    r = loc.lying_person(world, 1, person, [(goal, min(dwell, 5.0)) for goal, dwell in legs], start)  # 5 s dwell
    assert r["succeeded"] == r["tasks"] == 3, r["failed"]
    assert r["collisions"] == 0 and r["min_clearance_m"] > 0.1
    assert r["lost_samples"] == 0 and r["max_error_cm"] <= 5.0
