"""A scheduler step that hands many occurrences to the robot stores their new states in one write, not one each,
and lets the loop run between chunks of the occurrences it acts on."""

import asyncio
from collections import Counter

from alerts_receivers import light_config
from apiharness import Harness, run_app
from test_reminders import EPOCH, reminder
from test_residents import ANNA, add_places

from mobika_server.care.reminders import component
from mobika_server.care.reminders.component import Reminders
from mobika_server.config import load_config

AT_ONCE = {"start": "2026-10-25T07:01"}  # a one-off 60 s after the start below, the same minute for all
N = 40


def test_a_step_delivering_many_stores_their_states_in_one_write_and_publishes_each(tmp_path, monkeypatch):
    cfg = load_config(light_config(tmp_path))
    writes: list[list[tuple[int, str]]] = []
    save_states = component.save_states

    def counted(c, items):
        writes.append([(occ.id, occ.state.value) for occ, *_ in items])
        return save_states(c, items)

    monkeypatch.setattr(component, "save_states", counted)

    async def scenario(h: Harness) -> dict:
        await add_places(h)
        await h.post("/api/v1/residents", ANNA)
        for i in range(N):
            r = await h.post("/api/v1/reminders", reminder(title=f"dose {i}", schedule=AT_ONCE))
            assert r.status_code == 201, r.text
        ids = [o["id"] for o in (await h.get("/api/v1/reminders/occurrences")).json()]
        sub = h.robot.hub.subscribe("reminders", 1000)
        del writes[:]
        for _ in range(120):
            if any(s == "delivering" for w in writes for _, s in w):
                break
            await h.sleep(1.0)
        await h.sleep(0.5)
        views = [(await h.get(f"/api/v1/reminders/occurrences/{i}")).json() for i in ids]
        events = []
        while not sub.queue.empty():
            events.append(sub.queue.get_nowait())
        return {"ids": ids, "views": views, "events": events}

    out = run_app(cfg, scenario, epoch=EPOCH)
    assert len(out["ids"]) == N
    delivering = [w for w in writes if any(s == "delivering" for _, s in w)]
    assert len(delivering) == 1, f"{len(delivering)} store writes for {N} deliveries"
    assert sorted(i for i, s in delivering[0] if s == "delivering") == sorted(out["ids"])
    published = [e["occurrence"]["id"] for e in out["events"]
                 if e["event"] == "state" and e["occurrence"]["state"] == "delivering"]
    assert sorted(published) == sorted(out["ids"]), "not one 'state' event per delivery"
    for view in out["views"]:  # each stored with its own history line, as one write each stored it
        assert [e["state"] for e in view["history"]][:2] == ["scheduled", "delivering"], view["history"]
        assert view["history"][1]["detail"] == "attempt 1"


def test_a_step_acting_on_many_occurrences_lets_the_loop_run_every_chunk_and_still_stores_them_in_one_write(
    tmp_path, monkeypatch
):
    cfg = load_config(light_config(tmp_path))
    chunk = 8
    monkeypatch.setattr(component, "ACT_CHUNK", chunk)
    writes: list[list[str]] = []
    save_states, step, act = component.save_states, Reminders.step, Reminders._act
    steps: list[list[int]] = []  # per scheduler step: the loop turns another task had seen at each occurrence acted on
    turns = [0]

    def counted(c, items):
        writes.append([occ.state.value for occ, *_ in items])
        return save_states(c, items)

    async def probed_step(self):
        async def probe():
            while True:
                turns[0] += 1
                await asyncio.sleep(0)

        steps.append([])
        other = asyncio.ensure_future(probe())
        try:
            await step(self)
        finally:
            other.cancel()

    async def recorded_act(self, occ, t):
        steps[-1].append(turns[0])
        await act(self, occ, t)

    monkeypatch.setattr(component, "save_states", counted)
    monkeypatch.setattr(Reminders, "step", probed_step)
    monkeypatch.setattr(Reminders, "_act", recorded_act)

    async def scenario(h: Harness) -> None:
        await add_places(h)
        await h.post("/api/v1/residents", ANNA)
        for i in range(N):
            assert (await h.post("/api/v1/reminders", reminder(title=f"dose {i}", schedule=AT_ONCE))).status_code == 201
        del writes[:]
        for _ in range(120):
            if any(s == "delivering" for w in writes for s in w):
                break
            await h.sleep(1.0)

    run_app(cfg, scenario, epoch=EPOCH)
    delivering = [w for w in writes if "delivering" in w]
    assert len(delivering) == 1 and delivering[0].count("delivering") == N, "not one store write for the deliveries"
    big = [seen for seen in steps if len(seen) >= N]
    assert big, "no scheduler step acted on every occurrence"
    for seen in big:  # no more than a chunk of occurrences acted on without the loop running another task
        assert max(Counter(seen).values()) <= chunk, Counter(seen)
