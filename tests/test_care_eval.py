"""The care evaluation's short day: a restart with downtime in the middle, late delivery, a miss, nothing lost."""

from mobika_server.evaluation import care


def test_the_short_day_matches_its_truth_across_a_restart():
    result = care.run(care.SHORT)
    s = result["summary"]
    assert s["due"] == 3, result["occurrences"]
    assert s["mismatches"] == 0, result["occurrences"]
    assert (s["confirmed"], s["missed"], s["escalated"]) == (2, 1, 0)
    assert s["late_deliveries"] == 1  # the 12:00 dose fell due while the robot was down; its window allowed it
    assert s["lost_across_restart"] == 0 and s["shown_in_both_sessions"] == 0
    assert s["delay_n"] >= 1 and 0 < s["delay_max_s"] < 300
