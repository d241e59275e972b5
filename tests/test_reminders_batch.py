"""A scheduler step that hands many occurrences to the robot stores their new states in one write, not one each."""

from alerts_receivers import light_config
from apiharness import Harness, run_app
from test_reminders import EPOCH, reminder
from test_residents import ANNA, add_places

from mobika_server.care.reminders import component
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
