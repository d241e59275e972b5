"""Events and webhooks per app: the robot's events as typed app events filtered by each app's scopes, on the
stream's ``app_events`` topic and as Standard Webhooks signed with each webhook's own secret (a real HTTP server on
loopback verifies them with the standardwebhooks library), retried with backoff, replayed; a 410 disables one."""

from __future__ import annotations

import itertools
import json
from datetime import datetime
from typing import Any

import pytest
from alerts_receivers import EPOCH, WebhookReceiver, light_config
from apiharness import Harness, run_app
from standardwebhooks.webhooks import Webhook

from mobika_server.api.routers import ws
from mobika_server.apps.events import AppEvent, RobotWatch, matches
from mobika_server.auth import Role
from mobika_server.config import load_config
from mobika_server.errors import ConfigError
from mobika_server.messages import BatteryState
from mobika_server.scopes import Principal, Scope

HOOKS = '[apps.webhooks]\nhosts = ["127.0.0.1"]\nbackoff_initial = 5.0\nbackoff_factor = 4.0\njitter = 0.0\n'
ANNA = {"id": "anna", "name": "Anna Berg", "room": "home"}


def _bearer(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


async def _anna(h: Harness) -> None:
    assert (await h.put("/api/v1/locations/home", {"x": 1.0, "y": 5.3, "theta": 0.0})).status_code == 200
    r = await h.post("/api/v1/residents", ANNA)
    assert r.status_code == 201, r.text


async def _app(h: Harness, name: str, *scopes: str) -> tuple[str, str]:
    r = await h.post("/api/v1/apps", {"name": name, "scopes": list(scopes)})
    assert r.status_code == 201, r.text
    return r.json()["app"]["id"], r.json()["token"]


def test_an_event_shows_resident_data_only_with_residents_read_and_only_with_its_own_scope():
    ev = AppEvent("alert.raised", {"alert": {"id": 1, "resident_id": "anna"}},
                  {"alert": {"message": "Anna Berg fell", "resident": {"name": "Anna Berg"}}}, at="t")
    assert ev.visible(frozenset({Scope.ROBOT_READ})) is None
    assert matches(["alert.*"], "alert.raised") and matches(["*"], "task.failed")
    assert not matches(["alert.resolved", "task.*"], "alert.raised")
    assert ev.visible(frozenset({Scope.ALERTS_READ})) == {"alert": {"id": 1, "resident_id": "anna"}}
    whole = ev.message(frozenset({Scope.ALERTS_READ, Scope.RESIDENTS_READ}))
    assert whole == {"type": "alert.raised", "timestamp": "t", "data": {"alert": {
        "id": 1, "resident_id": "anna", "message": "Anna Berg fell", "resident": {"name": "Anna Berg"}}}}


def test_the_robot_watch_reports_persons_battery_and_devices_once_per_change():
    w = RobotWatch(low=0.2, critical=0.05)
    p1 = {"id": "p1", "x": 1.0, "y": 2.0, "posture": "standing"}
    assert w.update([p1], BatteryState(0, 25.0, 1.0, 0.5, False), {}) == []  # the first look is the baseline
    seen = [e.type for e in w.update([p1], BatteryState(1, 23.0, 1.0, 0.15, False), {"lidar": "no data"})]
    assert seen == ["battery.low", "device.fault"]
    seen = [e.type for e in w.update([{**p1, "id": "p2"}], BatteryState(2, 22.0, 1.0, 0.04, False), {"lidar": "x"})]
    assert seen == ["person.appeared", "person.lost", "battery.critical"]
    seen = [e.type for e in w.update([], BatteryState(3, 26.0, -2.0, 0.04, True), {})]
    assert seen == ["person.lost", "battery.charging", "device.recovered"]


def test_webhooks_are_signed_with_each_apps_secret_filtered_by_scope_retried_replayed_and_410_disables(tmp_path):
    with_names = WebhookReceiver([503, 500, 200])
    without = WebhookReceiver([410])
    cfg = load_config(light_config(tmp_path, HOOKS))

    async def scenario(h: Harness) -> dict[str, Any]:
        out: dict[str, Any] = {}
        await _anna(h)
        a_id, a_token = await _app(h, "care board", "alerts:read", "residents:read", "apps:webhooks")
        b_id, b_token = await _app(h, "ward display", "alerts:read", "robot:read", "apps:webhooks")
        c_id, c_token = await _app(h, "game", "robot:read", "apps:webhooks")
        post = h.client.post
        r = await post(f"/api/v1/apps/{a_id}/webhooks", json={"url": with_names.url, "events": ["alert.raised"]},
                       headers=_bearer(a_token))
        assert r.status_code == 201, r.text
        with_names.verifier = Webhook(r.json()["secret"])
        a_hook = r.json()["webhook"]["id"]
        r = await post(f"/api/v1/apps/{b_id}/webhooks", json={"url": without.url, "events": ["alert.raised"]},
                       headers=_bearer(b_token))
        without.verifier = Webhook(r.json()["secret"])
        b_hook = r.json()["webhook"]["id"]
        out["refused"] = [
            await post(f"/api/v1/apps/{c_id}/webhooks", json={"url": without.url, "events": ["alert.*"]},
                       headers=_bearer(c_token)),
            await post(f"/api/v1/apps/{c_id}/webhooks", json={"url": "http://10.0.0.5/x", "events": ["task.*"]},
                       headers=_bearer(c_token)),
            await post(f"/api/v1/apps/{c_id}/webhooks", json={"url": without.url, "events": ["alert.flew"]},
                       headers=_bearer(c_token)),
            await post(f"/api/v1/apps/{a_id}/webhooks", json={"url": without.url, "events": ["task.*"]},
                       headers=_bearer(c_token)),
            await h.client.get(f"/api/v1/apps/{a_id}/webhooks", headers=_bearer(b_token)),
        ]
        alerts = h.robot.components["alerts"]
        await alerts.raise_alert("fall", "critical", "Anna Berg fell in her room", resident_id="anna")
        await h.sleep(30.0)
        await alerts.raise_alert("help", "critical", "Anna Berg pressed help", resident_id="anna")
        await h.sleep(30.0)
        base = f"/api/v1/apps/{a_id}/webhooks/{a_hook}/deliveries"
        out["a_deliveries"] = (await h.client.get(base, headers=_bearer(a_token))).json()
        first = out["a_deliveries"][-1]["id"]
        out["a_first"] = (await h.client.get(f"{base}/{first}", headers=_bearer(a_token))).json()
        out["replay"] = await post(f"{base}/{first}/replay", headers=_bearer(a_token))
        await h.sleep(1.0)
        out["b_hooks"] = (await h.client.get(f"/api/v1/apps/{b_id}/webhooks", headers=_bearer(b_token))).json()
        out["b_deliveries"] = (await h.get(f"/api/v1/apps/{b_id}/webhooks/{b_hook}/deliveries")).json()
        out["enabled"] = (await h.post(f"/api/v1/apps/{b_id}/webhooks/{b_hook}/enable")).json()
        return out

    with with_names.running(), without.running():
        out = run_app(cfg, scenario, epoch=EPOCH)
    assert [r.status_code for r in out["refused"]] == [422, 422, 422, 403, 403]
    fields = [r.json()["error"]["details"][0]["field"] for r in out["refused"][:3]]
    assert fields == ["events.0", "url", "events.0"], [r.text for r in out["refused"]]
    assert "needs scope alerts:read" in out["refused"][0].text and "not allowed" in out["refused"][1].text
    assert "manages only its own webhooks" in out["refused"][3].text
    # A (residents:read) got both raised alerts, the first after two retries, and the replay; all verified
    got = with_names.requests
    assert all(r["verified"] for r in got) and all(r["verified"] for r in without.requests)
    raised = [r for r in got if r["body"]["type"] == "alert.raised"]
    assert len(raised) == len(got) == 5 and len({r["id"] for r in got}) == 2  # 3 attempts, the replay, the second
    assert [r["status"] for r in got if r["id"] == raised[0]["id"]] == [503, 500, 200, 200]
    assert raised[0]["body"]["data"]["alert"]["resident"]["name"] == "Anna Berg"
    assert raised[0]["body"]["data"]["alert"]["message"] == "Anna Berg fell in her room"
    gaps = [round(datetime.fromisoformat(b["at"]).timestamp() - datetime.fromisoformat(a["at"]).timestamp(), 1)
            for a, b in itertools.pairwise(out["a_first"]["attempts_log"][:3])]
    assert gaps == [5.0, 20.0]  # backoff_initial, then ×4, in virtual time
    assert out["replay"].status_code == 202
    # B (no residents:read) never sees a name; its 410 disabled the webhook: the second alert was not sent
    assert len(without.requests) == 1
    body = json.dumps(without.requests[0]["body"])
    assert "Anna" not in body and "message" not in body and without.requests[0]["body"]["data"]["alert"]["id"]
    assert out["b_hooks"][0]["enabled"] is False and "410" in out["b_hooks"][0]["reason"]
    assert [d["state"] for d in out["b_deliveries"]] == ["failed"]
    assert out["enabled"]["enabled"] is True


def test_the_app_events_topic_shows_each_subscriber_what_its_scopes_allow(tmp_path):
    cfg = load_config(light_config(tmp_path))

    async def scenario(h: Harness) -> dict[str, list[dict[str, Any]]]:
        await _anna(h)
        got: dict[str, list[dict[str, Any]]] = {}
        sessions = []
        for name, scopes in (("names", {Scope.ROBOT_READ, Scope.ALERTS_READ, Scope.RESIDENTS_READ}),
                             ("plain", {Scope.ROBOT_READ, Scope.ALERTS_READ}), ("robot", {Scope.ROBOT_READ})):
            sent: list[dict[str, Any]] = got.setdefault(name, [])

            class Socket:
                app = h.app

                async def send_text(self, text: str, sent: list[dict[str, Any]] = sent) -> None:
                    sent.append(json.loads(text))

            session = ws.Session(h.robot, Socket(), Principal(Role.APP, frozenset(scopes)))
            await session.handle({"op": "subscribe", "topic": "app_events"})
            sessions.append(session)
        await h.robot.components["alerts"].raise_alert("fall", "critical", "Anna Berg fell", resident_id="anna")
        await h.sleep(2.0)
        for s in sessions:
            s.close()
        return got

    got = run_app(cfg, scenario, epoch=EPOCH)
    events = {k: [m["data"] for m in v if m["type"] == "app_events"] for k, v in got.items()}
    assert [e["type"] for e in events["names"]] == ["alert.raised", "alert.escalated"]
    assert events["names"][0]["data"]["alert"]["resident"]["name"] == "Anna Berg"
    assert [e["type"] for e in events["plain"]] == ["alert.raised", "alert.escalated"]
    assert "Anna" not in json.dumps(events["plain"]) and events["robot"] == []


def test_bad_app_webhook_hosts_and_page_origins_are_refused_naming_the_key(tmp_path):
    for text, key, says in (
        ('[apps.webhooks]\nhosts = ["hooks.example.org:443"]\n', "apps.webhooks.hosts", "without scheme, port"),
        ('[apps.webhooks]\nhosts = ["http://x/"]\n', "apps.webhooks.hosts", "without scheme, port"),
        ('[apps]\npage_origins = ["http://192.0.2.7:8100/mood/"]\n', "apps.page_origins", "scheme://host[:port]"),
    ):
        with pytest.raises(ConfigError, match=key) as err:
            load_config(light_config(tmp_path, text))
        assert says in str(err.value)
    cfg = load_config(light_config(tmp_path, '[apps.webhooks]\nhosts = ["[::1]", "Hooks.Example.org"]\n'))
    assert cfg.apps.webhooks.hosts == ["::1", "hooks.example.org"]
