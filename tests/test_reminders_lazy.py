"""Reminders at scale: a restart reads no rule and holds no waiting occurrence in memory, and still delivers on time;
the expansion at start waits until every component has started."""

import gc
from typing import Any, ClassVar

from alerts_receivers import light_config
from apiharness import Harness, run_app
from test_reminders import EPOCH, reminder
from test_residents import ANNA, add_places

from mobika_server.care.reminders import schedule
from mobika_server.component import Component
from mobika_server.components import COMPONENTS
from mobika_server.config import load_config
from mobika_server.config_base import Section

DAILY_NOON = {"start": "2026-10-20T12:00", "rrule": "FREQ=DAILY"}
SOON = {"start": "2026-10-25T07:02"}  # a one-off 70 s after the restart below


async def admit_with_noon_doses(h: Harness, n: int) -> None:
    """Anna admitted with ``n`` daily noon doses, "dose 0" to "dose n-1"."""
    await add_places(h)
    await h.post("/api/v1/residents", ANNA)
    for i in range(n):
        r = await h.post("/api/v1/reminders", reminder(title=f"dose {i}", schedule=DAILY_NOON))
        assert r.status_code == 201, r.text


def test_a_restart_parses_no_rule_holds_no_waiting_occurrence_and_delivers_the_next_one_on_time(tmp_path, monkeypatch):
    cfg = load_config(light_config(tmp_path))

    async def before(h: Harness) -> list:
        await admit_with_noon_doses(h, 30)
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
        out["held_reminders"] = [(sorted(r), gc.is_tracked(r)) for r in comp._reminders.values()]
        return out

    out = run_app(cfg, after, epoch=EPOCH + 60)
    assert out["parsed"] == 0, "a restart parsed stored rules"
    assert out["held"] == 0, "the waiting occurrences were loaded into memory at start"
    noon = [r["next_due"] for r in out["listed"] if r["title"].startswith("dose")]
    assert noon == ["2026-10-25T11:00:00Z"] * 30  # 12:00 in Berlin, the day daylight-saving time ended
    history = out["soon"]["history"]
    assert [e["state"] for e in history][:2] == ["scheduled", "delivering"], history
    assert history[1]["detail"] == "attempt 1", history  # taken up when due, not minutes late
    assert out["held_reminders"], "the delivered occurrence's reminder is held"
    for keys, tracked in out["held_reminders"]:  # plain values, nothing for a full collection to scan
        assert "needs_confirmation" in keys and "schedule" not in keys and not tracked


class LastToStart(Component):
    """Starts after every shipped component: counts the stored occurrences at each of its store calls."""

    name = "last_to_start"
    seen: ClassVar[list[int]] = []

    @classmethod
    def section(cls, cfg: Any) -> Section:
        return Section()

    async def start(self) -> None:
        for _ in range(3):
            LastToStart.seen.append(await self.core.store.call(
                lambda c: c.execute("SELECT state, COUNT(*) FROM occurrences GROUP BY state").fetchall()))


def test_the_expansion_and_the_scheduler_wait_until_every_component_has_started(tmp_path):
    """With many reminders the expansion's batches and a restart's first scheduler step fill the store's thread:
    the components after the reminders would start behind them (100,000 reminders: seconds)."""
    cfg = load_config(light_config(tmp_path))

    async def before(h: Harness) -> int:
        await admit_with_noon_doses(h, 5)
        return len((await h.get("/api/v1/reminders/occurrences")).json())

    assert run_app(cfg, before, epoch=EPOCH) == 5  # today's noon doses

    async def next_day(h: Harness) -> int:
        await h.sleep(3.0)
        return len((await h.get("/api/v1/reminders/occurrences")).json())

    LastToStart.seen.clear()
    expanded = run_app(cfg, next_day, components=(*COMPONENTS, LastToStart), epoch=EPOCH + 86400)
    assert LastToStart.seen == [[("scheduled", 5)]] * 3  # yesterday's doses, not missed yet, none of today's stored
    assert expanded == 10  # and once all had started, the next noon's doses were stored
