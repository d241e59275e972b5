"""Navigation evidence in the simulated care home (lockstep, seeded): the localization scenarios of `mobika-server
eval navigation` (kidnaps, a lying person, a loaded loop); the drive ones are in test_navigation_scenarios.py."""

import re
from functools import cache

import pytest

from mobika_server.evaluation import localization as loc
from mobika_server.evaluation import navigation as nav

# one seeded kidnap run answers both the lost-and-stopped and the relocalized checks (deterministic: lockstep, seeded)
kidnap = cache(lambda seed: nav.kidnap(None, seed=seed))


@pytest.mark.parametrize("seed", [1, 2])
def test_a_kidnapped_robot_reports_lost_and_stops(seed: int) -> None:
    r = kidnap(seed)
    assert r["reported_lost_after_s"] is not None and r["reported_lost_after_s"] <= 3.0
    assert r["task_state"] == "failed" and r["task_reason"] == "localization lost"
    assert r["moved_after_lost_m"] < 0.05


def test_after_a_kidnap_the_robot_relocalizes_by_itself_old_task_failed_new_task_succeeds() -> None:
    r = kidnap(1)
    assert r["relocalized_after_s"] is not None and r["relocalized_after_s"] <= 20.0
    assert r["old_task_state"] == "failed" and r["new_task_state"] == "succeeded"


def test_seeded_kidnaps_relocalize_without_false_locks() -> None:
    r = loc.kidnaps(None, seed=3, count=4)
    assert r["false_locks"] == 0
    assert r["relocalized"] + len(r["not_relocalized"]) == 4 and r["relocalized"] >= 2
    assert r["time_max_s"] <= 15.0
    # the only ones left are the resident rooms, identical but for a few beams through their doors: a
    # standing robot cannot tell them apart, and says so instead of guessing
    for m in r["not_relocalized"]:
        assert "places fit the scan about equally" in m
        ys = [float(v) for v in re.findall(r", (-?[0-9.]+)\)", m)]
        assert ys and all(y > 6.1 for y in ys)  # north of the corridor: the resident rooms


def test_a_lying_person_by_the_route_and_the_goals_never_makes_it_lost() -> None:
    r = loc.lying_person(None, seed=1)
    assert r["succeeded"] == r["tasks"] == 4
    assert r["lost_samples"] == 0 and r["collisions"] == 0
    assert r["min_clearance_m"] < 1.0  # the robot stood beside the body, which hides mapped walls ...
    # ... whose beams the person mask leaves out of the match, held where the body was last seen
    # ([localization] ignore_persons_hold): what is matched stays inliers (below 0.8 before the hold) ...
    assert r["min_inlier_fraction"] >= 0.8
    assert r["min_consistency"] >= 0.9  # ... and what is seen of the map agrees
    assert r["max_error_cm"] <= 5.0


def test_a_loaded_loop_at_time_scale_3_never_makes_it_lost() -> None:
    r = loc.loaded_loop(None, seed=1)
    assert r["time_scale"] == 3.0 and r["stalls"] >= 10 and r["max_stall_ms"] >= 300
    assert r["succeeded"] == r["tasks"] and r["lost_samples"] == 0 and r["collisions"] == 0
