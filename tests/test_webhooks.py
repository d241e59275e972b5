"""Webhooks: signed per Standard Webhooks (checked by the standardwebhooks library), retried with backoff, stored,
listed, replayed; a 410 disables the endpoint. A real HTTP server on loopback receives them."""

from __future__ import annotations

import base64
import hashlib
import hmac
import itertools
import json
import sqlite3
from datetime import datetime
from types import SimpleNamespace

import pytest
from alerts_receivers import (
    EPOCH,
    SECRET,
    WebhookReceiver,
    light_config,
    webhook_target,
)
from apiharness import run_app
from standardwebhooks.webhooks import Webhook

from mobika_server.care.alerts import store as alerts_store
from mobika_server.care.alerts.component import AlertsComponent
from mobika_server.care.alerts.dispatch import Sender
from mobika_server.config import load_config
from mobika_server.errors import ConfigError
from mobika_server.integrations.webhooks.retry import backoff, outcome, retry_after
from mobika_server.integrations.webhooks.signing import headers, sign
from mobika_server.store.db import _statements


def _t(iso: str) -> float:
    return datetime.fromisoformat(iso).timestamp()


def test_signature_is_hmac_sha256_of_id_timestamp_body_and_the_library_accepts_it():
    key = bytes(range(32))
    body = b'{"type":"alert.escalated","data":{}}'
    expected = base64.b64encode(hmac.new(key, b"msg_1.1700000000." + body, hashlib.sha256).digest()).decode()
    assert sign(key, "msg_1", 1700000000, body) == "v1," + expected
    h = headers(SECRET, "msg_1", 1700000000, body)
    assert Webhook(SECRET).sign("msg_1", datetime.fromtimestamp(1700000000), body) == h["webhook-signature"]
    with pytest.raises(ValueError):
        sign(key, "msg.1", 1, body)


def test_retry_schedule_outcomes_and_retry_after():
    assert [outcome(s) for s in (200, 204, 301, 404, 410, 429, 500, None)] == [
        "delivered", "delivered", "retry", "retry", "gone", "retry", "retry", "retry"
    ]
    assert [backoff(n, 5, 4, 3600, 0.5, 0.1) for n in (1, 2, 3, 4, 5, 6)] == [5, 20, 80, 320, 1280, 3600]
    assert backoff(1, 5, 4, 3600, 0.0, 0.1) == pytest.approx(4.5)
    assert retry_after("120", 0) == 120 and retry_after(None, 0) is None and retry_after("soon", 0) is None
    assert retry_after("Wed, 21 Oct 2026 07:28:00 GMT", 1792567650.0) == pytest.approx(30.0)


def test_bad_webhook_config_is_refused_naming_the_key(tmp_path):
    for bad, says in (
        ('secret = "nope"', "must start with 'whsec_'"),
        (f'secret = "whsec_{base64.b64encode(b"short").decode()}"', "24 to 64 bytes"),
    ):
        text = f'[alerts]\n[alerts.targets.hook]\ntype = "webhook"\nurl = "http://127.0.0.1:9/x"\n{bad}\n'
        with pytest.raises(ConfigError, match="alerts.targets.hook") as err:
            load_config(light_config(tmp_path, text))
        assert says in str(err.value)
    with pytest.raises(ConfigError, match="unknown target 'pager'"):
        load_config(light_config(tmp_path, '[alerts]\nladder = [{after = 0, targets = ["pager"]}]\n'))


def test_delivery_is_signed_retried_with_backoff_stored_listed_and_replayed(tmp_path):
    receiver = WebhookReceiver([503, 500, 200])
    extra = (
        '[alerts]\nladder = [{after = 0, targets = ["dashboard", "hook"]}]\n'
        + webhook_target("hook", receiver.url, backoff_initial=5.0, backoff_factor=4.0, jitter=0.0)
    )
    cfg = load_config(light_config(tmp_path, extra))
    steps = []

    async def scenario(h):
        alert = await h.robot.components["alerts"].raise_alert("help", "critical", "Anna pressed help")
        await h.sleep(30.0)
        listed = (await h.get("/api/v1/webhooks/deliveries")).json()
        assert len(listed) == 1 and listed[0]["state"] == "delivered" and listed[0]["attempts"] == 3
        one = (await h.get(f"/api/v1/webhooks/deliveries/{listed[0]['id']}", role="tablet")).json()
        r = await h.post(f"/api/v1/webhooks/deliveries/{listed[0]['id']}/replay")
        assert r.status_code == 202, r.text
        await h.sleep(1.0)
        again = (await h.get(f"/api/v1/webhooks/deliveries/{listed[0]['id']}")).json()
        steps.extend((await h.get(f"/api/v1/alerts/{alert['id']}")).json()["steps"])
        assert (await h.post("/api/v1/webhooks/deliveries/999/replay")).status_code == 404
        assert (await h.post(f"/api/v1/webhooks/deliveries/{listed[0]['id']}/replay", role="tablet")).status_code == 403
        return alert, one, again

    with receiver.running():
        alert, one, again = run_app(cfg, scenario, epoch=EPOCH)
    assert [r["status"] for r in receiver.requests] == [503, 500, 200, 200]
    assert all(r["verified"] for r in receiver.requests)
    assert len({r["id"] for r in receiver.requests}) == 1  # one message id across retries and the replay
    body = receiver.requests[0]["body"]
    assert body["type"] == "alert.escalated" and body["data"]["alert"]["id"] == alert["id"]
    assert body["data"]["alert"]["message"] == "Anna pressed help" and body["data"]["step"] == {"n": 0, "step": 0, "repeat": 0}
    log = one["attempts_log"]
    assert [a["status"] for a in log] == [503, 500, 200] and all(a["response"] == "ok" for a in log)
    gaps = [round(_t(b["at"]) - _t(a["at"]), 1) for a, b in itertools.pairwise(log)]
    assert gaps == [5.0, 20.0]  # backoff_initial, then ×4, in virtual time
    assert again["state"] == "delivered" and [a["status"] for a in again["attempts_log"]] == [503, 500, 200, 200]
    assert one["msg_id"] == receiver.requests[0]["id"]  # fixed when the ladder stored the step: its sent time
    assert body["timestamp"] == json.loads(one["payload"])["timestamp"] == steps[0]["sent_at"]


def test_the_ladder_stores_a_webhooks_message_with_its_step_in_one_transaction(tmp_path):
    conn = sqlite3.connect(tmp_path / "alerts.db", isolation_level=None)
    for script in alerts_store.MIGRATIONS:
        for statement in _statements(script):
            conn.execute(statement)
    aid = conn.execute("INSERT INTO alerts(kind, severity, message, created) VALUES ('help', 'critical', 'x', 1.0)"
                       ).lastrowid
    made = []

    def message(target, alert, step, at):
        made.append((target, alert["id"], step["n"], at))
        return (f"msg_{target}", "{}") if target == "hook" else None

    step = (aid, 0, 0, 0, 1.0, 2.0, [("dashboard", "dashboard"), ("hook", "webhook")])
    (_, view, (dash, hook)), = alerts_store.insert_steps(conn, [step], message)
    assert made == [("dashboard", aid, 0, 2.0), ("hook", aid, 0, 2.0)] and view["sent_at"] == alerts_store.iso(2.0)
    assert (hook["msg_id"], hook["payload"], hook["attempts"], hook["state"]) == ("msg_hook", "{}", 0, "pending")
    assert dash["msg_id"] is None and dash["payload"] is None
    later = (aid, 1, 0, 1, 3.0, 4.0, [("hook", "webhook")])
    with pytest.raises(sqlite3.IntegrityError):  # a new step stored, then the same step again: neither stays
        alerts_store.insert_steps(conn, [later, step], message)
    assert conn.execute("SELECT COUNT(*) FROM alert_deliveries").fetchone()[0] == 2
    assert conn.execute("SELECT COUNT(*) FROM alert_steps").fetchone()[0] == 1


def test_410_gone_disables_the_endpoint_until_an_operator_enables_it(tmp_path):
    receiver = WebhookReceiver([410, 200])
    extra = '[alerts]\nladder = [{after = 0, targets = ["hook"]}]\n' + webhook_target("hook", receiver.url)
    cfg = load_config(light_config(tmp_path, extra))

    async def scenario(h):
        alerts = h.robot.components["alerts"]
        await alerts.raise_alert("fall", "critical", "first")
        await h.sleep(2.0)
        endpoints = (await h.get("/api/v1/webhooks/endpoints")).json()
        await alerts.raise_alert("fall", "critical", "second")
        await h.sleep(2.0)
        states = [d["state"] for d in (await h.get("/api/v1/webhooks/deliveries")).json()]
        replay = await h.post(f"/api/v1/webhooks/deliveries/{(await h.get('/api/v1/webhooks/deliveries')).json()[0]['id']}/replay")
        enabled = await h.post("/api/v1/webhooks/endpoints/hook/enable")
        await alerts.raise_alert("fall", "critical", "third")
        await h.sleep(2.0)
        final = [d["state"] for d in (await h.get("/api/v1/webhooks/deliveries")).json()]
        return endpoints, states, replay, enabled.json(), final

    with receiver.running():
        endpoints, states, replay, enabled, final = run_app(cfg, scenario, epoch=EPOCH)
    assert endpoints[0]["enabled"] is False and "410" in endpoints[0]["reason"]
    assert states == ["skipped", "failed"]  # newest first: the second alert was not sent at all
    assert replay.status_code == 409 and "disabled" in replay.json()["error"]["message"]
    assert enabled["enabled"] is True
    assert final == ["delivered", "skipped", "failed"]
    assert [r["status"] for r in receiver.requests] == [410, 200]


def test_a_delivery_waiting_for_its_retry_resumes_after_a_restart_with_the_same_message(tmp_path):
    receiver = WebhookReceiver([500, 200])
    extra = '[alerts]\nladder = [{after = 0, targets = ["hook"]}]\n' + webhook_target(
        "hook", receiver.url, backoff_initial=60.0, jitter=0.0
    )
    cfg = load_config(light_config(tmp_path, extra))

    async def before(h):
        await h.robot.components["alerts"].raise_alert("fall", "critical", "before the restart")
        await h.sleep(10.0)  # the first attempt failed; the retry is due at 60 s
        return (await h.get("/api/v1/webhooks/deliveries")).json()[0]

    async def after(h):
        await h.sleep(2.0)
        return (await h.get("/api/v1/webhooks/deliveries")).json()

    with receiver.running():
        waiting = run_app(cfg, before, epoch=EPOCH)
        resumed = run_app(cfg, after, epoch=EPOCH + 100.0)  # down past the retry's due time
    assert waiting["state"] == "pending" and waiting["attempts"] == 1 and _t(waiting["next_attempt_at"]) == EPOCH + 60.0
    assert len(resumed) == 1 and resumed[0]["state"] == "delivered" and resumed[0]["attempts"] == 2
    assert [r["status"] for r in receiver.requests] == [500, 200]
    assert receiver.requests[0]["id"] == receiver.requests[1]["id"] and all(r["verified"] for r in receiver.requests)


def test_a_message_that_cannot_be_made_leaves_the_step_to_be_stored(caplog):
    class Broken(Sender):
        def message(self, alert, step, at):
            raise ValueError("cannot render")

    ladder = SimpleNamespace(senders={"hook": Broken("hook", None), "dashboard": Sender("dashboard", None)})
    assert AlertsComponent._message(ladder, "hook", {"id": 7}, {}, 1.0) is None  # sent later, fails there alone
    assert AlertsComponent._message(ladder, "dashboard", {"id": 7}, {}, 1.0) is None
    assert "alert 7: no message for hook yet: cannot render" in caplog.text
