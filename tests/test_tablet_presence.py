"""The kiosks' presence and 'shown means seen': which kiosk is online and when it was last seen, a reminder shown
only when a kiosk acknowledges it, 'tablet offline' raised and resolved, reminders escalated as 'tablet offline'
(never 'no answer'), in lockstep; and the WebSocket heartbeat on the real daemon."""

from __future__ import annotations

import asyncio
import json
from typing import Any

import httpx
import pytest
import websockets
from apiharness import Harness, run_app
from conftest import TOKENS, auth, write_sim_config
from daemon import Daemon
from test_reminders import EPOCH, FAST_LOOK, reminder, wait_state
from test_residents import ANNA, add_places

from mobika_server.care.tablet.presence import Presence
from mobika_server.config import load_config

TIME_SCALE = 4.0
STALE_AFTER = 4.0  # [s] [websocket] stale_after of the daemon below
KIOSK_CONFIG = FAST_LOOK + "\n[tablet]\noffline_alert_after = {offline}\nack_timeout = 5\n"


def config(tmp_path, offline: float = 60):
    return load_config(write_sim_config(tmp_path, extra=KIOSK_CONFIG.format(offline=offline), rates="day"))


async def kiosk(h: Harness, device: str, beating: dict[str, bool]) -> None:
    """A kiosk on the WebSocket as the stream sees it: connected, heartbeating every 3 s while beating['on']."""
    tablet = h.robot.components["tablet"]
    tablet.kiosk_connected(device)
    try:
        while beating["on"]:
            tablet.kiosk_seen(device)
            await h.sleep(3.0)
    finally:
        tablet.kiosk_gone(device)


async def show_events(h: Harness, sub: Any, oid: int, seconds: float) -> list[dict]:
    out = []
    for _ in range(int(seconds * 10)):
        while not sub.queue.empty():
            ev = sub.queue.get_nowait()
            if ev["event"] == "show" and ev["occurrence_id"] == oid:
                out.append(ev)
        if out:
            return out
        await h.sleep(0.1)
    return out


def test_presence_counts_a_kiosk_online_while_connected_and_heartbeating():
    p = Presence(stale_after=9.0, t0=100.0)
    assert p.online(100.0) == [] and p.offline_for(105.0) == 5.0  # none yet: offline since the start
    p.connected("k1", 110.0)
    assert p.online(112.0) == ["k1"] and p.offline_for(112.0) == 0.0 and p.last_seen("k1") == 110.0
    p.seen("k1", 115.0)
    assert p.is_online("k1", 124.0) and not p.is_online("k1", 124.5)  # silent for more than 9 s: stale
    assert p.offline_for(130.0) == pytest.approx(130.0 - 124.0)  # offline from when it went stale
    p.seen("k1", 131.0)
    p.disconnected("k1", 132.0)
    assert p.online(132.0) == [] and p.offline_for(140.0) == 8.0 and p.last_seen("k1") == 131.0
    p.connected("k2", 141.0)
    p.connected("k2", 141.5)  # two tabs of one kiosk: one closing leaves it online
    p.disconnected("k2", 142.0)
    assert p.online(143.0) == ["k2"]
    p.forget("k2", 144.0)
    assert p.online(144.0) == [] and p.last_seen("k2") is None


def test_a_reminder_counts_as_shown_only_when_the_kiosk_acknowledges_it_and_unacknowledged_is_tablet_offline(tmp_path):
    cfg = config(tmp_path)

    async def scenario(h: Harness) -> dict:
        sub = h.robot.hub.subscribe("reminders", 256)
        beating = {"on": True}
        job = asyncio.ensure_future(kiosk(h, "tablet", beating))
        await add_places(h)
        await h.post("/api/v1/residents", ANNA)
        await h.post("/api/v1/reminders", reminder())
        # the first is shown and confirmed by 07:01:12 (seed 1): the second falls due 48 s later, not 168 s of standing
        await h.post("/api/v1/reminders", reminder(title="Water", kind="drink", schedule={"start": "2026-10-25T07:02"}))
        first, second = (await h.get("/api/v1/reminders/occurrences?resident=anna")).json()[:2]
        shown = await show_events(h, sub, first["id"], 300)
        before_ack = (await h.get(f"/api/v1/reminders/occurrences/{first['id']}")).json()
        wrong = await h.post("/api/v1/tablet/seen", {"occurrence_id": first["id"], "ask": 2}, role="tablet")
        by_operator = await h.post("/api/v1/tablet/seen", {"occurrence_id": first["id"], "ask": 1})
        bad = await h.post("/api/v1/tablet/seen", {"occurrence_id": "one", "ask": 1}, role="tablet")
        missing = await h.post("/api/v1/tablet/seen", {"occurrence_id": 999, "ask": 1}, role="tablet")
        ack = await h.post("/api/v1/tablet/seen", {"occurrence_id": first["id"], "ask": 1}, role="tablet")
        again = await h.post("/api/v1/tablet/seen", {"occurrence_id": first["id"], "ask": 1}, role="tablet")
        confirm = await h.post(f"/api/v1/reminders/occurrences/{first['id']}/confirm", role="tablet")
        done = (await h.get(f"/api/v1/reminders/occurrences/{first['id']}")).json()
        unacked = await show_events(h, sub, second["id"], 600)  # the kiosk is online but never acknowledges this
        await wait_state(h, second["id"], {"escalated", "shown"}, 60)
        await h.sleep(1.0)  # the state is set, then stored with its history line
        escalated = (await h.get(f"/api/v1/reminders/occurrences/{second['id']}")).json()
        alerts = (await h.get("/api/v1/alerts")).json()
        beating["on"] = False
        await job
        return locals()

    r = run_app(cfg, scenario, epoch=EPOCH)
    assert r["shown"] and r["before_ack"]["state"] == "delivering", r["before_ack"]  # at the resident, not yet seen
    assert r["before_ack"]["history"][-1]["detail"].startswith("at the resident: sent to the tablet (ask 1)")
    assert r["wrong"].status_code == 409 and "ask 2" in r["wrong"].json()["error"]["message"]
    assert r["by_operator"].status_code == 403
    assert r["bad"].status_code == 422 and "occurrence_id" in r["bad"].json()["error"]["message"]
    assert r["missing"].status_code == 404
    assert r["ack"].status_code == 200 and r["ack"].json()["state"] == "shown", r["ack"].text
    assert r["again"].status_code == 409  # acknowledged once
    assert r["confirm"].json()["state"] == "confirmed"
    states = [e["state"] for e in r["done"]["history"]]
    assert states == ["scheduled", "delivering", "delivering", "shown", "confirmed"], r["done"]["history"]
    assert r["done"]["history"][3]["by"] == "tablet 'tablet'"  # the configured tablet token's kiosk
    esc = r["escalated"]
    assert r["unacked"] and esc["state"] == "escalated", esc
    states = [e["state"] for e in esc["history"]]
    assert "shown" not in states, esc["history"]
    details = " | ".join(e["detail"] for e in esc["history"])
    assert "tablet offline: the kiosk did not acknowledge ask 1 within 5 s" in details and "no answer" not in details
    alert = next(a for a in r["alerts"] if str(a["id"]) == esc["alert_id"])
    assert "tablet offline" in alert["message"] and "no answer" not in alert["message"]


def test_no_kiosk_online_raises_tablet_offline_escalates_reminders_as_such_and_resolves_when_one_is_back(tmp_path):
    cfg = config(tmp_path, offline=5)

    async def scenario(h: Harness) -> dict:
        await add_places(h)
        await h.post("/api/v1/residents", ANNA)
        code = (await h.post("/api/v1/pairing/codes", {"label": "robot 1"})).json()["code"]
        device = (await h.client.post("/api/v1/pairing/redeem", json={"code": code})).json()["device"]
        never = (await h.get("/api/v1/pairing/tablets")).json()
        await h.post("/api/v1/reminders", reminder())
        occ = (await h.get("/api/v1/reminders/occurrences?resident=anna")).json()[0]
        await wait_state(h, occ["id"], {"escalated", "shown", "delivering"}, 60)
        await h.sleep(1.0)  # the state is set, then stored with its history line
        escalated = (await h.get(f"/api/v1/reminders/occurrences/{occ['id']}")).json()
        raised = (await h.get("/api/v1/alerts?kind=device_fault")).json()
        beating = {"on": True}
        job = asyncio.ensure_future(kiosk(h, device["id"], beating))
        await h.sleep(4.0)
        online = (await h.get("/api/v1/pairing/tablets")).json()
        back = (await h.get("/api/v1/alerts?kind=device_fault")).json()
        beating["on"] = False
        await job
        gone = (await h.get("/api/v1/pairing/tablets")).json()
        return locals()

    r = run_app(cfg, scenario, epoch=EPOCH)
    assert r["never"][0]["online"] is False and r["never"][0]["last_seen"] is None
    esc = r["escalated"]
    assert esc["state"] == "escalated", esc
    details = " | ".join(e["detail"] for e in esc["history"])
    assert "reminder_unconfirmed: tablet offline: no kiosk online for" in details, details
    assert [e["state"] for e in esc["history"]] == ["scheduled", "escalated", "escalated"]  # the robot never drove
    offline = [a for a in r["raised"] if a["dedupe_key"] == "tablet_offline"]
    assert len(offline) == 1 and offline[0]["state"] == "open" and offline[0]["severity"] == "warning"
    assert offline[0]["message"].startswith("tablet offline: no kiosk connected for")
    assert r["online"][0]["online"] is True and r["online"][0]["last_seen"] is not None
    resolved = next(a for a in r["back"] if a["id"] == offline[0]["id"])
    assert resolved["state"] == "resolved", resolved
    assert r["gone"][0]["online"] is False and r["gone"][0]["last_seen"] is not None


@pytest.fixture(scope="module")
def daemon(tmp_path_factory: pytest.TempPathFactory):
    """The robot's clock 4 times as fast as the host's: a tablet's heartbeats still come in wall time. A silent client
    is closed after 4 s (the default is 9), pinged every 1.5 s (3)."""
    extra = f"[tablet]\n[websocket]\nstale_after = {STALE_AFTER}\nping_interval = 1.5\n"
    d = Daemon(write_sim_config(tmp_path_factory.mktemp("heartbeat"), extra=extra, rates="day",
                                server_extra=f"time_scale = {TIME_SCALE}"))
    yield d
    d.stop()


def test_the_websocket_heartbeats_both_ways_and_a_silent_kiosk_is_closed_and_offline(daemon):
    url = daemon.base.replace("http", "ws") + "/api/v1/ws"

    async def main() -> dict:
        out: dict[str, Any] = {}
        async with websockets.connect(url, additional_headers=auth("tablet")) as ws:
            await ws.send(json.dumps({"op": "ping"}))
            kinds: list[str] = []
            while not {"pong", "ping"} <= set(kinds):
                kinds.append(json.loads(await asyncio.wait_for(ws.recv(), 5))["type"])
            out["kinds"] = kinds
            out["online"] = await asyncio.to_thread(_tablet_presence, daemon.base)
            with pytest.raises(websockets.ConnectionClosed) as closed:  # silent from now on
                while True:
                    await asyncio.wait_for(ws.recv(), 15)
            out["code"], out["reason"] = closed.value.rcvd.code, closed.value.rcvd.reason
        out["after"] = await asyncio.to_thread(_tablet_presence, daemon.base)
        return out

    out = asyncio.run(main())
    assert "pong" in out["kinds"] and "ping" in out["kinds"]
    assert out["online"] == ["tablet"]
    assert out["code"] == 4408 and out["reason"] == "heartbeat timeout"
    assert out["after"] == []


def _tablet_presence(base: str) -> list[str]:
    r = httpx.get(f"{base}/api/v1/diagnostics", headers={"Authorization": f"Bearer {TOKENS['operator']}"})
    return r.json()["components"]["tablet"]["online"]


def test_at_time_scale_4_a_kiosk_silent_for_2_wall_seconds_is_online_as_its_heartbeat_allows(daemon):
    """Presence is judged in the host's time: 2 s of silence is 8 s of robot time, over the 4 s of stale_after."""
    url = daemon.base.replace("http", "ws") + "/api/v1/ws"

    async def main() -> dict:
        async with websockets.connect(url, additional_headers=auth("tablet")) as ws:
            await ws.send(json.dumps({"op": "ping"}))
            while json.loads(await asyncio.wait_for(ws.recv(), 5))["type"] != "pong":
                pass
            await asyncio.sleep(STALE_AFTER / 2)
            online = await asyncio.to_thread(_tablet_presence, daemon.base)
            tablets = await asyncio.to_thread(_tablets, daemon.base)
            await ws.send(json.dumps({"op": "ping"}))
            return {"online": online, "tablets": tablets}

    out = asyncio.run(main())
    assert out["online"] == ["tablet"], out
    assert out["tablets"]["offline_for"] == 0.0, out


def _tablets(base: str) -> dict:
    r = httpx.get(f"{base}/api/v1/diagnostics", headers={"Authorization": f"Bearer {TOKENS['operator']}"})
    return r.json()["components"]["tablet"]
