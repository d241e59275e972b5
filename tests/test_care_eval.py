"""The care evaluation's short day: an escalation, a restart with downtime, a late delivery, a miss, nothing lost."""

import pytest

from mobika_server.evaluation import care


@pytest.mark.xfail(reason="known defect, open in issue 11: Bernd's 11:29 dose is never shown. He sits on the lounge "
                   "sofa beside Anna with Dora in the armchair; once the robot is near, the approach ends 'no reachable "
                   "pose: no reachable cell with a view of the person', and the retry falls after the restart", strict=False)
def test_the_short_day_matches_its_truth_across_a_restart():
    result = care.run(care.SHORT)
    s = result["summary"]
    rows = {r["title"]: r for r in result["occurrences"]}
    assert s["due"] == 3, result["occurrences"]
    assert s["mismatches"] == 0, result["occurrences"]
    assert (s["confirmed"], s["missed"], s["escalated"]) == (1, 1, 1)
    assert rows["Levothyroxine"]["truth"] == rows["Levothyroxine"]["state"] == "escalated"  # Bernd never answers
    assert rows["Call your son"]["truth"] == "missed"  # due while the robot was down, its window ended before
    assert rows["Metformin 500 mg"]["truth"] == rows["Metformin 500 mg"]["state"] == "confirmed"
    assert s["late_deliveries"] == 1  # Anna's dose fell due while the robot was down; its window allowed it
    assert s["lost_across_restart"] == 0 and s["shown_in_both_sessions"] == 0
    assert s["delay_n"] >= 1 and 0 < s["delay_max_s"] < 300
