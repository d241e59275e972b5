"""eval emergency, small: two seeded falls (idle and detector only; delivering a reminder and a fall-mat report)
and one false alarm, through the whole response in lockstep (the CLI runs 20 falls and 3 false alarms)."""

from mobika_server.evaluation import emergency


def test_small_emergency_evaluation_reaches_every_fallen_resident_and_reports_the_false_alarm():
    r = emergency.run(emergency.SMALL)
    s = r["summary"]
    assert s["falls"] == 2 and s["successes"] == 2, r["falls"]
    assert s["collisions"] == 0
    assert s["detector_only_falls"] == 1 and 10.0 <= s["detection_latency_s"][0] <= 12.0  # lying_time 10 s + a batch
    assert s["reminder_trials"] == 1 and s["reminders_preempted"] == 1 and s["reminders_delivered_after"] == 1
    assert s["alerts_per_ladder"] == 2 and s["returned_home"] == 2
    assert s["one_emergency_per_fall"] == 2
    assert s["merged_reports"] >= 1  # the fall mat's report and the detector's are one emergency
    assert s["false_alarms_nobody_found"] == 1, r["false_alarms"]
    assert all(1.0 <= x for x in s["ratio_to_physical_limit"])
    for f in r["falls"]:  # the report comes after the fall (detector: lying_time later), the arrival after both
        assert 0.0 < f["report_to_beside_s"] < f["event_to_beside_s"], f
    assert [f["alert_severity"] for f in r["falls"]] == ["critical", "critical"]  # "yes", then "no" + "no"
