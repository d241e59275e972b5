"""The care evaluation's short day: an escalation, a restart with downtime, a late delivery, a miss, nothing lost."""


from mobika_server.evaluation import care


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
