"""`eval autonomy`'s report of the low → dock → resume path: descents, charge dockings, paused runs that ran."""

from mobika_server.evaluation.autonomy import SHORT, low_path, rows


def test_the_report_counts_low_events_charge_dockings_and_resumed_runs() -> None:
    lows = [{"at": "23:37", "percentage": 0.1998, "during": "patrol"}]
    dockings = [
        {"state": "succeeded", "charging": True, "for_charge": True},
        {"state": "succeeded", "charging": True, "for_charge": False},  # an idle docking after a visit
        {"state": "canceled", "charging": False, "for_charge": False},
    ]
    paused = {("j1", 10.0): "evening round"}
    runs = [{"job_id": "j1", "due": 10.0, "state": "ran"}, {"job_id": "j2", "due": 20.0, "state": "ran"}]
    lp = low_path(lows, dockings, paused, runs)
    assert (lp["low_events"], lp["docked_for_charge"], lp["charged"]) == (1, 1, 1)
    assert (lp["paused_runs"], lp["resumed_runs"], lp["resumed"]) == (1, 1, ["evening round"])
    assert low_path(lows, dockings, paused, [{"job_id": "j1", "due": 10.0, "state": "skipped"}])["resumed_runs"] == 0


def test_the_short_day_starts_just_above_low_with_a_round_and_a_reachable_resume() -> None:
    assert SHORT.low_round > SHORT.start and 0.2 < SHORT.start_soc < 0.21 and 0.2 < SHORT.resume <= 0.3


def test_the_rows_show_the_low_path() -> None:
    lp = low_path([{"at": "23:37", "percentage": 0.1998, "during": "patrol"}],
                  [{"state": "succeeded", "charging": True, "for_charge": True}], {("j", 1.0): "evening round"},
                  [{"job_id": "j", "due": 1.0, "state": "ran"}])
    r = {"docking_summary": {"succeeded": 1, "tries": 1, "retries": 0, "places": 1, "charging_confirmed": 1,
                             "max_along_cm": 1.0, "max_lateral_cm": 0.1, "max_heading_deg": 0.2},
         "battery": {"min_percentage": 0.199, "critical": 0.05}, "plan_summary": {"ran": 1}, "plan_without_reason": [],
         "low_path": lp, "falls": [], "reminders": [], "collisions": 0, "sim_hours": 1.0, "wall_seconds": 1.0}
    table = {name: value for name, value, _ in rows(r)}
    assert table["low events (at, charge, during)"] == "1: 23:37 20.0 % patrol"
    assert table["docked for charge / charging"] == "1 / 1"
    assert table["runs paused for charging / resumed and ran"] == "1 / 1 (evening round)"
