"""The escalation ladder in virtual time: steps at their delays, the last one repeating at 3 a.m. until someone
acknowledges, every step stored, and a restart resuming an open alert's ladder without sending a step twice."""

from __future__ import annotations

from datetime import datetime

import pytest
from alerts_receivers import EPOCH, WebhookReceiver, light_config, webhook_target
from apiharness import run_app

from mobika_server.care.alerts.ladder import Ladder
from mobika_server.config import load_config

LADDER = '[alerts]\nrepeat_interval = 60.0\nladder = [{after = 0, targets = ["dashboard"]}, {after = 30, targets = ["dashboard", "hook"]}]\n'


def _t(iso: str) -> float:
    return datetime.fromisoformat(iso).timestamp()


def test_ladder_schedule_is_pure_and_never_repeats_a_step():
    ladder = Ladder([0.0, 30.0, 120.0], interval=60.0, repeat_max=3)
    assert [(s.n, s.step, s.repeat, s.due) for s in ladder.due(100.0, 0, 100.0)] == [(0, 0, 0, 100.0)]
    assert ladder.due(100.0, 1, 129.9) == [] and ladder.next_due(100.0, 1) == 130.0
    assert [(s.step, s.repeat) for s in ladder.due(100.0, 1, 400.0)] == [(1, 0), (2, 0), (2, 3)]  # catch-up: latest repeat
    assert ladder.next_due(100.0, 6) is None and ladder.due(100.0, 6, 1e9) == []
    with pytest.raises(ValueError):
        Ladder([0.0, 0.0], 60.0, 1)


def test_steps_at_their_delays_then_the_last_repeats_until_acknowledged(tmp_path):
    receiver = WebhookReceiver([200])
    cfg = load_config(light_config(tmp_path, LADDER + webhook_target("hook", receiver.url)))
    events: list[str] = []

    async def scenario(h):
        alerts = h.robot.components["alerts"]
        sub = h.robot.hub.subscribe("alerts", maxsize=100)
        a = await alerts.raise_alert("fall", "critical", "Anna fell at night", resident_id="anna")
        await h.sleep(20.0)
        early = (await h.get(f"/api/v1/alerts/{a['id']}")).json()
        await h.sleep(200.0)  # t = 220 s: steps at 0, 30, 90, 150, 210
        await h.post(f"/api/v1/alerts/{a['id']}/ack", {"by": "night nurse"})
        await h.sleep(200.0)
        while not sub.queue.empty():
            events.append(sub.queue.get_nowait()["event"])
        return early, (await h.get(f"/api/v1/alerts/{a['id']}")).json()

    with receiver.running():
        early, final = run_app(cfg, scenario, epoch=EPOCH)
    assert [s["n"] for s in early["steps"]] == [0] and _t(early["next_step_at"]) == EPOCH + 30
    steps = final["steps"]
    assert [(s["step"], s["repeat"]) for s in steps] == [(0, 0), (1, 0), (1, 1), (1, 2), (1, 3)]
    assert [round(_t(s["sent_at"]) - EPOCH, 1) for s in steps] == [0.0, 30.0, 90.0, 150.0, 210.0]
    assert [s["targets"] for s in steps[1:]] == [["dashboard", "hook"]] * 4
    assert final["state"] == "acknowledged" and final["acknowledged_by"] == "night nurse"
    assert final["next_step_at"] is None
    assert sorted({d["state"] for d in final["deliveries"]}) == ["delivered"] and len(final["deliveries"]) == 10
    assert len(receiver.requests) == 5 and all(r["verified"] for r in receiver.requests)
    assert len({r["id"] for r in receiver.requests}) == 5  # each step (and the acknowledgement) is its own message
    types = [r["body"]["type"] for r in receiver.requests]
    assert types == ["alert.escalated"] * 4 + ["alert.acknowledged"]
    ack = receiver.requests[-1]["body"]["data"]["alert"]
    assert ack["state"] == "acknowledged" and ack["acknowledged_by"] == "night nurse"
    assert events == ["raised"] + ["escalated"] * 5 + ["acknowledged"]


def test_an_open_alerts_ladder_resumes_after_a_restart_without_sending_a_step_twice(tmp_path):
    receiver = WebhookReceiver([200])
    cfg = load_config(light_config(tmp_path, LADDER + webhook_target("hook", receiver.url)))

    async def before(h):
        a = await h.robot.components["alerts"].raise_alert("help", "critical", "help in room 2")
        await h.sleep(40.0)  # steps 0 and 1 sent
        return a["id"]

    async def after(h):
        detail = (await h.get(f"/api/v1/alerts/{alert_id}")).json()
        await h.sleep(60.0)
        return detail, (await h.get(f"/api/v1/alerts/{alert_id}")).json()

    with receiver.running():
        alert_id = run_app(cfg, before, epoch=EPOCH)
        # down from t = 40 s to t = 200 s: repeats due at 90 and 150 s were missed; the latest is sent once on start
        resumed, later = run_app(cfg, after, epoch=EPOCH + 200.0)
    assert [s["n"] for s in resumed["steps"]] == [0, 1, 3]
    assert round(_t(resumed["steps"][-1]["sent_at"]) - EPOCH) == 200 and round(_t(resumed["steps"][-1]["due_at"]) - EPOCH) == 150
    assert [round(_t(s["sent_at"]) - EPOCH) for s in later["steps"]] == [0, 30, 200, 210]
    assert len(receiver.requests) == 3  # steps 1, 3 (late) and 4: none twice


def test_a_bad_ladder_is_refused_naming_the_key(tmp_path):
    from mobika_server.errors import ConfigError

    for text, says in (
        ('ladder = [{after = 60, targets = ["dashboard"]}, {after = 30, targets = ["dashboard"]}]', "strictly increase"),
        ('ladder = [{after = 90000, targets = ["dashboard"]}]', "alerts.ladder.0.after"),
        ('ladder = [{after = 0, targets = []}]', "alerts.ladder.0.targets"),
        ("repeat_interval = 5.0", "alerts.repeat_interval"),
        ('ladder = [{after = 0, targets = ["dashboard"], delay = 3}]', "alerts.ladder.0.delay: unknown option"),
    ):
        with pytest.raises(ConfigError, match="alerts") as err:
            load_config(light_config(tmp_path, f"[alerts]\n{text}\n"))
        assert says in str(err.value), str(err.value)
