"""Reminders through the API in lockstep: validation, delivery to the person, answers, escalation, restarts."""

import math
from datetime import UTC, datetime

from apiharness import Harness, run_app
from conftest import BUILDING_CAMERAS, write_sim_config
from test_residents import ANNA, add_places

from mobika_server.config import load_config

# 2026-10-25 05:59:50 UTC = 06:59:50 in Berlin, five hours after daylight-saving time ended there: a reminder at
# 07:00 falls due 10 s after the robot starts
EPOCH = datetime(2026, 10, 25, 5, 59, 50, tzinfo=UTC).timestamp()
DAILY_7 = {"start": "2026-10-20T07:00", "rrule": "FREQ=DAILY"}
# a resident searched for is looked for at each place turning at the fastest speed allowed
FAST_LOOK = "[reminders]\nlook_around_speed = 1.5"


def care_config(tmp_path):
    # the building's cameras see Anna in the lounge: the robot goes straight to her (222 -> 135 virtual s for the
    # escalation test); searching her places is test_camera_search.py's part, and Greta's below
    return load_config(write_sim_config(tmp_path, extra=FAST_LOOK + BUILDING_CAMERAS, rates="day"))


def reminder(**kw):
    return {"resident_id": "anna", "kind": "medication", "title": "Blood pressure", "text": "One tablet, please",
            "schedule": DAILY_7, **kw}


async def wait_state(h: Harness, oid: int, states: set, seconds: float) -> dict:
    for _ in range(int(seconds)):
        occ = (await h.get(f"/api/v1/reminders/occurrences/{oid}")).json()
        if occ["state"] in states:
            return occ
        await h.sleep(1.0)
    return occ


def test_bad_schedules_are_refused_naming_the_field(tmp_path):
    cfg = load_config(write_sim_config(tmp_path, rates="day"))

    async def scenario(h: Harness) -> dict:
        await add_places(h)
        await h.post("/api/v1/residents", ANNA)
        bad = {
            "rrule": reminder(schedule={"start": "2026-10-20T07:00", "rrule": "FREQ=SOMETIMES"}),
            "minutely": reminder(schedule={"start": "2026-10-20T07:00", "rrule": "FREQ=MINUTELY"}),
            "timezone": reminder(schedule={"start": "2026-10-20T07:00", "timezone": "Europe/Atlantis"}),
            "start": reminder(schedule={"start": "tomorrow at seven"}),
            "offset": reminder(schedule={"start": "2026-10-20T07:00+02:00"}),
            "resident_id": reminder(resident_id="nobody"),
            "kind": reminder(kind="cake"),
            "escalate_after": reminder(late_window=7200, escalate_after=600),
        }
        out = {k: await h.post("/api/v1/reminders", body) for k, body in bad.items()}
        out["listed"] = (await h.get("/api/v1/reminders")).json()
        out["tablet"] = await h.post("/api/v1/reminders", reminder(), role="tablet")
        out["missing"] = await h.post("/api/v1/reminders/occurrences/999/confirm", role="tablet")
        return out

    out = run_app(cfg, scenario, epoch=EPOCH)
    fields = {"rrule": "schedule.rrule", "minutely": "schedule.rrule", "timezone": "schedule.timezone",
              "start": "schedule.start", "offset": "schedule.start", "resident_id": "resident_id", "kind": "kind",
              "escalate_after": "escalate_after"}
    for key, field in fields.items():
        assert out[key].status_code == 422, (key, out[key].text)
        assert field in out[key].json()["error"]["message"], (key, out[key].text)
    assert "Europe/Atlantis" in out["timezone"].json()["error"]["message"]
    assert out["listed"] == []
    assert out["tablet"].status_code == 403
    assert out["missing"].status_code == 404


def test_a_reminder_goes_to_the_resident_is_confirmed_on_the_tablet_and_an_unanswered_one_escalates(tmp_path):
    cfg = care_config(tmp_path)

    async def scenario(h: Harness) -> dict:
        shown = h.robot.hub.subscribe("reminders", 64)
        await add_places(h)
        await h.post("/api/v1/residents", ANNA)
        created = (await h.post("/api/v1/reminders", reminder())).json()
        later = (await h.post("/api/v1/reminders", reminder(
            title="Water", kind="drink", schedule={"start": "2026-10-25T07:01"}, reask_interval=10, reask_count=1,
        ))).json()
        today = (await h.get("/api/v1/reminders/occurrences?from=2026-10-25T00:00:00Z&to=2026-10-26T00:00:00Z")).json()
        first = today[0]
        assert first["state"] == "scheduled" and first["due"] == "2026-10-25T06:00:00Z"
        occ = await wait_state(h, first["id"], {"shown"}, 300)
        events = []
        for _ in range(20):  # the state is stored before the tablet is told: the event follows within the tick
            while not shown.queue.empty():
                events.append(shown.queue.get_nowait())
            if any(e["event"] == "show" for e in events):
                break
            await h.sleep(0.1)
        event = next(e for e in events if e["event"] == "show")
        axis = h.robot.axis_state()
        truth = h.robot.sim_truth()
        confirm = await h.post(f"/api/v1/reminders/occurrences/{first['id']}/confirm", role="tablet")
        again = await h.post(f"/api/v1/reminders/occurrences/{first['id']}/snooze", role="tablet")
        await h.sleep(2.0)
        tasks = (await h.get("/api/v1/tasks")).json()["tasks"]
        second = today[1]
        await wait_state(h, second["id"], {"escalated"}, 600)
        await h.sleep(1.0)
        escalated = (await h.get(f"/api/v1/reminders/occurrences/{second['id']}")).json()
        alerts = (await h.get("/api/v1/alerts")).json()
        history = (await h.get("/api/v1/reminders/occurrences?resident=anna")).json()
        return locals()

    r = run_app(cfg, scenario, epoch=EPOCH)
    assert r["created"]["next_due"] == "2026-10-25T06:00:00Z"  # 07:00 in Berlin on the day the clocks went back
    assert r["occ"]["state"] == "shown", r["occ"]
    pushed = [e["occurrence"]["state"] for e in r["events"] if e["event"] == "state" and e["occurrence"]["id"] == r["first"]["id"]]
    assert pushed == ["scheduled", "delivering", "shown"], r["events"]  # every stored state is pushed on the topic
    ev = r["event"]
    assert ev["event"] == "show" and ev["kind"] == "medication" and ev["text"] == "One tablet, please"
    assert ev["resident"] == {"id": "anna", "name": "Anna Schmidt", "language": "de", "form_of_address": ""}
    # shown once the tablet reached her sitting height (the axis reported its move done), not on the way there
    assert abs(r["axis"].height - cfg.axis.presets.sitting) < 0.01 and not r["axis"].moving, r["axis"]
    assert "the axis reported" in r["occ"]["history"][-1]["detail"], r["occ"]["history"]
    anna = next(p for p in r["truth"]["persons"] if p["id"] == "resident_anna")
    robot = r["truth"]["robot"]
    assert math.hypot(robot["x"] - anna["x"], robot["y"] - anna["y"]) < 1.2
    assert r["confirm"].status_code == 200 and r["confirm"].json()["state"] == "confirmed"
    assert r["again"].status_code == 409
    reminder_tasks = [t for t in r["tasks"] if t["type"] == "reminder"]
    assert reminder_tasks[-1]["state"] == "succeeded" and reminder_tasks[-1]["priority"] == 40
    states = [e["state"] for e in r["history"][0]["history"]]
    assert states == ["scheduled", "delivering", "shown", "confirmed"], r["history"][0]
    assert r["history"][0]["history"][-1]["by"] == "tablet"
    esc = r["escalated"]
    assert esc["state"] == "escalated", esc
    assert [e["state"] for e in esc["history"]].count("shown") == 2  # asked, asked again, then escalated
    first_shown = next(e["at"] for e in esc["history"] if e["state"] == "shown")
    assert esc["shown_at"] == first_shown, esc  # the first show, not the last ask
    alert = next(a for a in r["alerts"] if str(a["id"]) == esc["alert_id"])
    assert alert["kind"] == "reminder_unconfirmed" and alert["resident_id"] == "anna"


def test_a_resident_not_found_is_searched_for_at_their_places_then_escalated(tmp_path):
    cfg = care_config(tmp_path)

    async def scenario(h: Harness) -> dict:
        await add_places(h)
        ghost = {**ANNA, "id": "greta", "name": "Greta", "person_id": "resident_greta"}  # not in the building
        await h.post("/api/v1/residents", ghost)
        await h.post("/api/v1/reminders", reminder(
            resident_id="greta", kind="custom", title="Post", schedule={"start": "2026-10-25T07:00"}, late_window=0,
            escalate_after=900,
        ))
        occ = (await h.get("/api/v1/reminders/occurrences")).json()[0]
        done = await wait_state(h, occ["id"], {"escalated"}, 900)
        await h.sleep(1.0)
        task = next(t for t in (await h.get("/api/v1/tasks")).json()["tasks"] if t["type"] == "reminder")
        alerts = (await h.get("/api/v1/alerts")).json()
        return {"occ": (await h.get(f"/api/v1/reminders/occurrences/{occ['id']}")).json(), "task": task,
                "alerts": alerts, "done": done}

    r = run_app(cfg, scenario, epoch=EPOCH)
    assert r["occ"]["state"] == "escalated", r["occ"]
    assert r["task"]["state"] == "failed" and r["task"]["reason"] == "resident not found"
    assert r["task"]["progress"]["searched"] == ["room_1", "lounge"]
    alert = next(a for a in r["alerts"] if str(a["id"]) == r["occ"]["alert_id"])
    assert alert["kind"] == "resident_not_found" and alert["place"] == {"location": "room_1"}


def test_a_reminder_waits_for_a_running_task_and_an_urgent_one_preempts_it(tmp_path):
    cfg = care_config(tmp_path)

    async def scenario(h: Harness) -> dict:
        await add_places(h)
        await h.post("/api/v1/residents", ANNA)
        far = {"type": "navigate", "goal": {"x": 13.5, "y": 5.3, "theta": 0.0}}  # 12 m down the corridor
        busy = (await h.post("/api/v1/tasks", far)).json()
        await h.post("/api/v1/reminders", reminder(schedule={"start": "2026-10-25T07:00"}))
        await h.sleep(12.0)
        tasks = (await h.get("/api/v1/tasks")).json()["tasks"]
        queued = next(t for t in tasks if t["type"] == "reminder")
        occ = (await h.get("/api/v1/reminders/occurrences")).json()[0]
        for _ in range(120):  # the reminder starts as soon as the navigate ends
            t = (await h.get(f"/api/v1/tasks/{queued['id']}")).json()
            if t["state"] == "running":
                break
            await h.sleep(1.0)
        urgent_goal = {"x": 4.0, "y": 5.3, "theta": 0.0}  # free corridor (the lounge location lies too near a wall)
        urgent = (await h.post("/api/v1/tasks", {"type": "navigate", "goal": urgent_goal, "priority": 90})).json()
        await h.sleep(1.0)
        preempted = (await h.get(f"/api/v1/tasks/{queued['id']}")).json()
        shown = await wait_state(h, occ["id"], {"shown"}, 400)
        return {"busy": busy, "queued": queued, "preempted": preempted, "urgent": urgent, "shown": shown}

    r = run_app(cfg, scenario, epoch=EPOCH)
    assert r["busy"]["priority"] == 50
    assert r["queued"]["state"] == "queued" and r["queued"]["priority"] == 40
    assert r["preempted"]["state"] == "canceled" and r["preempted"]["reason"] == "preempted"
    hist = r["shown"]["history"]
    assert r["shown"]["state"] == "shown", r["shown"]
    preempted_at = next(i for i, e in enumerate(hist) if "preempted" in e["detail"])
    assert [e["state"] for e in hist[preempted_at:]] == ["delivering", "shown"]  # asked (again) after the urgent task


def test_a_delivery_cut_by_a_restart_is_made_late_by_the_new_robot_once(tmp_path):
    cfg = care_config(tmp_path)

    async def before(h: Harness) -> dict:
        await add_places(h)
        await h.post("/api/v1/residents", ANNA)
        await h.post("/api/v1/reminders", reminder(schedule={"start": "2026-10-25T07:00"}))
        occ = (await h.get("/api/v1/reminders/occurrences")).json()[0]
        return await wait_state(h, occ["id"], {"delivering"}, 200)

    cut = run_app(cfg, before, epoch=EPOCH)
    assert cut["state"] == "delivering", cut

    async def after(h: Harness) -> dict:
        await wait_state(h, cut["id"], {"shown"}, 300)
        await h.post(f"/api/v1/reminders/occurrences/{cut['id']}/confirm", role="tablet")
        return (await h.get(f"/api/v1/reminders/occurrences/{cut['id']}")).json()

    done = run_app(cfg, after, epoch=EPOCH + 600)  # back ten minutes later, within the 30 min window
    states = [e["state"] for e in done["history"]]
    assert states == ["scheduled", "delivering", "scheduled", "delivering", "shown", "confirmed"], done["history"]
    assert done["history"][2]["detail"] == "delivery interrupted by a restart"
    assert "min after due" in done["history"][3]["detail"]


def test_a_reminder_shown_when_the_daemon_stopped_is_asked_again_after_the_restart_not_left_to_escalate(tmp_path):
    cfg = care_config(tmp_path)

    async def before(h: Harness) -> dict:
        await add_places(h)
        await h.post("/api/v1/residents", ANNA)
        await h.post("/api/v1/reminders", reminder(schedule={"start": "2026-10-25T07:00"}))
        occ = (await h.get("/api/v1/reminders/occurrences")).json()[0]
        return await wait_state(h, occ["id"], {"shown"}, 300)

    cut = run_app(cfg, before, epoch=EPOCH)
    assert cut["state"] == "shown", cut

    async def after(h: Harness) -> dict:
        shown = h.robot.hub.subscribe("reminders", 64)
        again = cut
        for _ in range(300):  # shown again: after the restart's own entries (the store still says 'shown' at first)
            again = (await h.get(f"/api/v1/reminders/occurrences/{cut['id']}")).json()
            if again["state"] == "shown" and len(again["history"]) > len(cut["history"]):
                break
            await h.sleep(1.0)
        events = []
        while not shown.queue.empty():
            events.append(shown.queue.get_nowait())
        await h.post(f"/api/v1/reminders/occurrences/{cut['id']}/confirm", role="tablet")
        done = (await h.get(f"/api/v1/reminders/occurrences/{cut['id']}")).json()
        return {"again": again, "events": events, "done": done}

    r = run_app(cfg, after, epoch=EPOCH + 300)  # back five minutes later, long before its one-hour deadline
    states = [e["state"] for e in r["done"]["history"]]
    assert states == ["scheduled", "delivering", "shown", "snoozed", "delivering", "shown", "confirmed"], states
    assert r["done"]["history"][3]["detail"].startswith("shown (ask 1) and unanswered when a restart interrupted it")
    assert any(e["event"] == "show" and e["occurrence_id"] == cut["id"] for e in r["events"]), r["events"]


def test_a_declined_medication_raises_a_reminder_declined_alert_and_a_declined_drink_does_not(tmp_path):
    cfg = care_config(tmp_path)

    async def scenario(h: Harness) -> dict:
        await add_places(h)
        await h.post("/api/v1/residents", ANNA)
        await h.post("/api/v1/reminders", reminder(schedule={"start": "2026-10-25T07:00"}))
        await h.post("/api/v1/reminders", reminder(kind="drink", title="Water", schedule={"start": "2026-10-25T07:00"}))
        med, drink = (await h.get("/api/v1/reminders/occurrences")).json()
        out = {}
        for occ in (med, drink):
            await wait_state(h, occ["id"], {"shown"}, 300)
            out[occ["kind"]] = await h.post(f"/api/v1/reminders/occurrences/{occ['id']}/decline", role="tablet")
        out["alerts"] = (await h.get("/api/v1/alerts")).json()
        out["med"] = (await h.get(f"/api/v1/reminders/occurrences/{med['id']}")).json()
        return out

    r = run_app(cfg, scenario, epoch=EPOCH)
    assert r["medication"].json()["state"] == r["drink"].json()["state"] == "declined"
    alerts = [a for a in r["alerts"] if a["source"] == "reminders"]
    assert len(alerts) == 1, alerts  # [reminders.declined] drink = "none" by default
    alert = alerts[0]
    assert (alert["kind"], alert["severity"], alert["resident_id"]) == ("reminder_declined", "warning", "anna")
    assert "Blood pressure" in alert["message"] and "declined on the tablet" in alert["message"]
    assert r["med"]["alert_id"] == str(alert["id"]) and alert["place"] == {"location": "room_1"}
