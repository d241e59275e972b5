"""Reminders at scale: a restart reads no rule and holds no waiting occurrence in memory, and still delivers on time."""

from alerts_receivers import light_config
from apiharness import Harness, run_app
from test_reminders import EPOCH, reminder
from test_residents import ANNA, add_places

from mobika_server.care.reminders import schedule
from mobika_server.config import load_config

DAILY_NOON = {"start": "2026-10-20T12:00", "rrule": "FREQ=DAILY"}
SOON = {"start": "2026-10-25T07:02"}  # a one-off 70 s after the restart below


def test_a_restart_parses_no_rule_holds_no_waiting_occurrence_and_delivers_the_next_one_on_time(tmp_path, monkeypatch):
    cfg = load_config(light_config(tmp_path))

    async def before(h: Harness) -> list:
        await add_places(h)
        await h.post("/api/v1/residents", ANNA)
        for i in range(30):
            r = await h.post("/api/v1/reminders", reminder(title=f"dose {i}", schedule=DAILY_NOON))
            assert r.status_code == 201, r.text
        assert (await h.post("/api/v1/reminders", reminder(title="soon", schedule=SOON))).status_code == 201
        return (await h.get("/api/v1/reminders/occurrences")).json()

    stored = run_app(cfg, before, epoch=EPOCH)
    assert len(stored) == 31  # today's noon dose of each, and the one-off

    parsed = []
    rrulestr = schedule.rrulestr
    monkeypatch.setattr(schedule, "rrulestr", lambda *a, **kw: parsed.append(a) or rrulestr(*a, **kw))

    async def after(h: Harness) -> dict:
        comp = h.robot.components["reminders"]
        out = {"parsed": len(parsed), "held": len(comp._open), "listed": (await h.get("/api/v1/reminders")).json()}
        soon = next(o for o in stored if o["title"] == "soon")
        for _ in range(120):
            occ = (await h.get(f"/api/v1/reminders/occurrences/{soon['id']}")).json()
            if occ["state"] != "scheduled":
                break
            await h.sleep(1.0)
        out["soon"] = occ
        return out

    out = run_app(cfg, after, epoch=EPOCH + 60)
    assert out["parsed"] == 0, "a restart parsed stored rules"
    assert out["held"] == 0, "the waiting occurrences were loaded into memory at start"
    noon = [r["next_due"] for r in out["listed"] if r["title"].startswith("dose")]
    assert noon == ["2026-10-25T11:00:00Z"] * 30  # 12:00 in Berlin, the day daylight-saving time ended
    history = out["soon"]["history"]
    assert [e["state"] for e in history][:2] == ["scheduled", "delivering"], history
    assert history[1]["detail"] == "attempt 1", history  # taken up when due, not minutes late
