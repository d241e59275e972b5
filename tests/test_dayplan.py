"""The day plan: staff schedule recurring jobs (RRULE in a time zone); each run starts, waits, or is skipped with
the reason; today's plan lists them; bad jobs get 422 naming the field."""

import math
from datetime import UTC, datetime
from pathlib import Path
from zoneinfo import ZoneInfo

from apiharness import Harness, run_app
from conftest import write_sim_config

from mobika_server.autonomy.dayplan import DayPlan, Job, Run, decide
from mobika_server.care.reminders.schedule import parse_schedule
from mobika_server.config import load_config

BERLIN = ZoneInfo("Europe/Berlin")


def _at(h: int, m: int = 0, day: int = 17) -> float:
    return datetime(2026, 12, day, h, m, tzinfo=BERLIN).timestamp()


def test_a_night_round_at_23_and_03_and_drinks_every_two_hours_from_nine() -> None:
    plan = DayPlan()
    night = parse_schedule("2026-12-01T23:00", "Europe/Berlin", "FREQ=DAILY;BYHOUR=23,3")
    drinks = parse_schedule("2026-12-01T09:00", "Europe/Berlin", "FREQ=HOURLY;INTERVAL=2;BYHOUR=9,11,13,15,17")
    plan.set_job(Job("night", {"name": "night round", "task": {"type": "patrol"}}, night), _at(0))
    plan.set_job(Job("drinks", {"name": "drinks", "task": {"type": "drinks_round"}}, drinks), _at(0))
    today = plan.between(_at(0), _at(0, day=18))
    assert [(r.name, datetime.fromtimestamp(r.due, BERLIN).hour) for r in today] == [
        ("night round", 3), ("drinks", 9), ("drinks", 11), ("drinks", 13), ("drinks", 15), ("drinks", 17),
        ("night round", 23)]
    assert all(r.state == "planned" for r in today)
    due = plan.due(_at(9, 1))
    assert [(r.name, r.state) for r in due] == [("night round", "pending"), ("drinks", "pending")]
    assert plan.superseded(due[0]) is False


def test_decide_waits_within_the_window_and_skips_after_it_with_the_reason() -> None:
    run = Run("j", "night round", "patrol", 1000.0)
    assert decide(run, 1010, 600, None, None, 35, False) == ("start", None)
    assert decide(run, 1010, 600, "charging (30 %)", None, 35, False) == ("wait", "charging (30 %)")
    assert decide(run, 1700, 600, "charging (30 %)", None, 35, False) == (
        "skip", "not started within its window: charging (30 %)")
    assert decide(run, 1010, 600, None, ("emergency", 200), 35, False)[0] == "wait"
    assert decide(run, 1010, 600, None, ("navigate", 10), 35, False) == ("start", None)  # it preempts that
    assert decide(run, 1010, 600, None, None, 35, True) == ("skip", "the next occurrence is due")
    run.state = "paused"  # a round paused for charging waits past its window
    assert decide(run, 5000, 600, "charging (50 %)", None, 35, False)[0] == "wait"


def test_the_api_plans_a_round_runs_it_and_lists_today(tmp_path: Path) -> None:
    cfg = load_config(write_sim_config(tmp_path, sim_extra="battery_start = 0.9"))
    epoch = datetime(2026, 12, 17, 21, 59, 0, tzinfo=UTC).timestamp()  # 22:59 in Berlin

    async def scenario(h: Harness) -> tuple:
        await h.put("/api/v1/locations/corridor", {"x": 3.0, "y": 5.3, "theta": 0.0})
        bad_type = await h.post("/api/v1/plan/jobs", {"name": "x", "task": {"type": "fly"},
                                                      "schedule": {"start": "2026-12-17T23:00"}})
        bad_place = await h.post("/api/v1/plan/jobs", {"name": "x", "task": {"type": "patrol", "locations": ["moon"]},
                                                       "schedule": {"start": "2026-12-17T23:00"}})
        bad_rule = await h.post("/api/v1/plan/jobs", {
            "name": "x", "task": {"type": "patrol", "locations": ["corridor"]},
            "schedule": {"start": "2026-12-17T23:00", "rrule": "FREQ=OFTEN"}})
        ok = await h.post("/api/v1/plan/jobs", {
            "name": "night round", "task": {"type": "patrol", "locations": ["corridor"], "look_around": False},
            "schedule": {"start": "2026-12-17T23:00", "timezone": "Europe/Berlin", "rrule": "FREQ=DAILY;BYHOUR=23,3"}})
        await h.sleep(120.0)
        today = (await h.get("/api/v1/plan/today")).json()
        viewer = await h.get("/api/v1/plan/today", role="tablet")
        return bad_type, bad_place, bad_rule, ok, today, viewer

    bad_type, bad_place, bad_rule, ok, today, viewer = run_app(cfg, scenario, epoch=epoch)
    assert bad_type.status_code == 422 and "task.type" in bad_type.json()["error"]["message"]
    assert bad_place.status_code == 422 and "task.locations[0]" in bad_place.json()["error"]["message"]
    assert bad_rule.status_code == 422 and "schedule.rrule" in bad_rule.json()["error"]["message"]
    assert ok.status_code == 201
    assert today["date"] == "2026-12-17" and today["timezone"] == "Europe/Berlin"
    [run] = today["runs"]
    assert run["local"] == "23:00" and run["name"] == "night round" and run["state"] == "ran", run
    assert viewer.status_code == 200
    assert not math.isnan(run["due"])


def test_a_paused_run_keeps_what_paused_it_while_it_waits() -> None:
    from mobika_server.autonomy.dayplan import paused_reason

    busy = "the robot is busy with a emergency task (priority 200)"
    assert paused_reason("preempted (by task 3f2a)", busy) == f"preempted (by task 3f2a); {busy}"
    assert paused_reason("paused for charging", "charging (21 %, resumes at 25 %)") == (
        "paused for charging; charging (21 %, resumes at 25 %)")
    again = paused_reason(paused_reason("preempted (by task 3f2a)", busy), "charging (21 %, resumes at 25 %)")
    assert again == "preempted (by task 3f2a); charging (21 %, resumes at 25 %)"  # not 'paused for charging'
