"""An occurrence read while its new state is being written: the state and the history agree, events come first."""

import asyncio

from apiharness import Harness, run_app
from test_reminders import EPOCH, care_config, reminder, wait_state
from test_residents import ANNA, add_places


def test_an_occurrence_read_while_it_is_shown_is_not_shown_before_its_history_and_its_show_event(tmp_path):
    cfg = care_config(tmp_path)

    async def scenario(h: Harness) -> dict:
        await add_places(h)
        await h.post("/api/v1/residents", ANNA)
        await h.post("/api/v1/reminders", reminder(schedule={"start": "2026-10-25T07:00"}))
        oid = (await h.get("/api/v1/reminders/occurrences")).json()[0]["id"]
        assert (await wait_state(h, oid, {"delivering"}, 60))["state"] == "delivering"
        comp = h.robot.components["reminders"]
        shown = h.robot.hub.subscribe("reminders", 64)
        while comp._lock.locked():
            await asyncio.sleep(0)
        read = asyncio.ensure_future(comp.occurrence(oid))
        await asyncio.sleep(0)  # the read is at the store when the robot arrives and shows the reminder
        await comp._show(comp._open[oid], 1)
        during = await read
        events = []
        while not shown.queue.empty():
            events.append(shown.queue.get_nowait()["event"])
        return {"during": during, "after": await comp.occurrence(oid), "events": events}

    r = run_app(cfg, scenario, epoch=EPOCH)
    during, after = r["during"], r["after"]
    assert during["state"] == during["history"][-1]["state"] == "delivering", during
    assert after["state"] == after["history"][-1]["state"] == "shown", after
    assert r["events"] == ["state", "show"], r["events"]
