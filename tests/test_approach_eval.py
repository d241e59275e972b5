"""`eval approach` in lockstep: the paper's lab (§V.B; 1 of its 10 rounds × 5 seated persons here, all 10 in
`mobika-server eval approach`) and a world of our own."""

import math

from conftest import DAY_SENSORS

from mobika_server.config import PACKAGE_ROOT
from mobika_server.evaluation import approach
from mobika_server.evaluation.harness import EvalRobot
from mobika_server.messages import Pose2D

LOCALIZATION = 0.02  # [m] the EKF's error against the truth the evaluation measures with
# [m] the camera model's 1-sigma position noise at the approach's range (0.03 m + 0.01 m per metre): the robot turns
# to face where it sees the person, the evaluation measures the facing against where they are
DETECTION = 0.04


ROUNDS = 1


def test_every_lab_approach_succeeds_without_collision_within_distance_and_sector() -> None:
    result = approach.run(None, rounds=ROUNDS, seed=1)
    s = result["summary"]
    finals = result["approaches"]
    assert s["approaches"] == 5 * ROUNDS and s["successes"] == 5 * ROUNDS
    assert s["collisions"] == 0 and s["without_line_of_sight"] == 0
    tol = s["xy_goal_tolerance"] + LOCALIZATION
    half = s["alpha_deg"] / 2.0
    side_lo, side_hi = s["side_mean_deg"] - half, s["side_mean_deg"] + half
    for f in finals:
        # the robot ends within the approach tolerance of a cell inside [r_min, r_max] and the sector
        assert s["r_min"] - tol <= f["distance_m"] <= s["r_max"] + tol, f
        slack = math.degrees(math.asin(min(1.0, tol / f["distance_m"])))
        if f["mode"] == "front":
            assert f["orientation_deg"] <= half + slack, f
        else:
            assert side_lo - slack <= f["orientation_deg"] <= side_hi + slack, f
        seen = math.degrees(math.asin(min(1.0, (tol + DETECTION) / f["distance_m"])))
        assert f["facing_error_deg"] <= s["yaw_goal_tolerance_deg"] + seen, f
        assert f["goal_error_m"] <= tol, f
    for mode in ("front", "sides"):
        assert s["modes"][mode]["recomputes_per_s"] >= 10.0
    # every approach starts beside the previously approached person: none is held there
    assert s["sequence"]["approaches"] == 5 * ROUNDS and s["sequence"]["wait_max_s"] < 3.0


def test_any_world_every_person_and_mode_with_a_view_of_the_person() -> None:
    # every person and mode is under test: most of the flat's persons are behind walls from its start, where the
    # robot's camera does not see them (with it they are "not seen": the search for them is the reminders' part).
    # The lidar and the camera at the day rates: the geometry of the approach is under test (the lab above keeps the
    # shipped rates: at 2 Hz of lidar its last sofa approach ended 1.018 m from her, beyond r_max + tolerance); the
    # control loop keeps its rate
    result = approach.run(PACKAGE_ROOT / "config" / "worlds" / "flat.toml", rounds=1, seed=1, detector="omniscient",
                          extra=DAY_SENSORS)
    s = result["summary"]
    persons = {"behind_wall": "sitting", "by_wardrobe": "standing", "in_doorway": "standing", "fallen": "lying"}
    expected = {f"{p}/{m}" for p, posture in persons.items() for m in approach.MODES[posture]}
    assert set(s["persons"]) == expected
    assert s["approaches"] == len(expected) + len(persons)  # from the start, then one round of the sequence
    assert s["successes"] == s["approaches"], [f for f in result["approaches"] if f["state"] != "succeeded"]
    assert s["without_line_of_sight"] == 0 and s["collisions"] == 0 and s["relocalized"] == 0
    for f in result["approaches"]:
        assert s["r_min"] - 0.05 <= f["distance_m"] <= s["r_max"] + 0.05, f
        assert f["goal_error_m"] <= s["xy_goal_tolerance"] + 0.02, f
    fallen = [f for f in result["approaches"] if f["person"] == "fallen"]
    assert all(abs(f["tablet_target_m"] - 0.10) < 1e-6 for f in fallen)  # the lying preset
    assert all(60.0 - 5.0 <= f["orientation_deg"] <= 120.0 + 5.0 for f in fallen)  # beside the upper body


def test_a_person_hidden_behind_another_is_looked_for_again_from_a_place_with_a_view() -> None:
    """Beside table_south, where the sequence of seeds 3 and 10 ended before table_east: she hides table_east from
    the tablet, so the full turn sees nothing; the robot is driven to the nearest place with a view and sees her
    from there."""
    ev = EvalRobot(approach.LAB, 1, approach.DETECTORS["camera"])
    try:
        ev.place(Pose2D(5.256, 3.064, 0.211))
        east = ev.sim.world.person("table_east")
        body = Pose2D(east.x, east.y, east.theta)
        z = approach.tablet_height(ev, east.posture)
        assert approach.sight_blocked(ev.sim.world, (5.256, 3.064), body, east.posture, z, exclude="table_east")
        seen, again = approach.look(ev, "table_east", 90.0)
        # (True, False): the camera model saw her past table_south in the turn (its noise is seeded: seed 1 does not)
        assert (seen, again) == (True, True)
        truth = ev.sim.truth()
        reach = math.hypot(truth.x - east.x, truth.y - east.y)
        assert approach.VIEW_RANGE[0] - 0.1 <= reach <= approach.VIEW_RANGE[1] + 0.1, reach
    finally:
        ev.close()
