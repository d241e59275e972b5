"""Navigation evidence in the simulated care home (lockstep, seeded): the drive scenarios of `mobika-server eval
navigation` (the localization ones are in test_navigation_localization.py, a file of its own for xdist's loadfile)."""

from mobika_server.evaluation import navigation as nav


def test_ten_waypoint_patrol_on_biased_odometry() -> None:
    # a 5 s dwell at each waypoint instead of the eval's 45 s: the drive, not the standing, tests the EKF
    r = nav.patrol(None, seed=1, dwell=5.0)
    assert r["arrivals"] == r["waypoints"] == 10
    assert r["collisions"] == 0
    assert r["sim_minutes"] >= 3.0
    assert r["ekf_rms_cm"] <= 3.0 and r["ekf_rms_deg"] <= 1.0
    assert r["dead_reckoning_rms_cm"] > 10 * r["ekf_rms_cm"]


def test_with_the_depth_layer_the_robot_goes_around_the_table_top() -> None:
    r = nav.table_route(None, seed=1, depth=True)
    assert r["state"] == "succeeded"
    assert r["collisions"] == 0 and r["drove_under_table"] is False


def test_without_the_depth_layer_the_robot_hits_the_table_top() -> None:
    r = nav.table_route(None, seed=1, depth=False)
    assert r["collisions"] >= 1
    assert r["recoveries"] >= 1


def test_a_person_stepping_into_the_corridor_is_never_touched() -> None:
    r = nav.person_in_corridor(None, seed=1)
    assert r["collisions"] == 0
    assert r["min_clearance_m"] > 0.1
    assert r["state"] == "succeeded"
