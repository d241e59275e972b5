"""Alerts: one model (raise, dedupe, ack, resolve with who and when), its API, the dashboard ladder step, restarts."""

from __future__ import annotations

from apiharness import run_app
from conftest import write_sim_config

from mobika_server.config import load_config

EPOCH = 1_797_400_800.0  # 2026-12-16T06:00:00Z


def test_raise_list_acknowledge_resolve_with_who_and_when(tmp_path):
    cfg = load_config(write_sim_config(tmp_path))

    async def scenario(h):
        alerts = h.robot.components["alerts"]
        a = await alerts.raise_alert(
            "fall", "critical", "Anna fell in room 3", resident_id="anna", place={"location": "room_3"}, source="test"
        )
        assert a["state"] == "open" and a["kind"] == "fall" and a["place"] == {"location": "room_3"}
        assert a["created_at"] == "2026-12-16T06:00:00.000Z"
        again = await alerts.raise_alert("fall", "critical", "again", dedupe_key="k")
        same = await alerts.raise_alert("fall", "critical", "same event", dedupe_key="k")
        assert same["id"] == again["id"] and same["message"] == "again"
        listed = (await h.get("/api/v1/alerts?state=open", role="tablet")).json()
        assert [x["id"] for x in listed] == [again["id"], a["id"]]
        assert (await h.get("/api/v1/alerts?kind=fall&since=2026-12-16T06:00:00Z")).json()[0]["kind"] == "fall"
        assert (await h.get("/api/v1/alerts?since=2026-12-17T00:00:00Z")).json() == []
        await h.sleep(5.0)
        r = await h.post(f"/api/v1/alerts/{a['id']}/ack", {"by": "Nurse Berta"})
        assert r.status_code == 200, r.text
        acked = r.json()
        assert acked["state"] == "acknowledged" and acked["acknowledged_by"] == "Nurse Berta"
        assert acked["acknowledged_at"].startswith("2026-12-16T06:00:05")
        assert (await h.post(f"/api/v1/alerts/{a['id']}/ack")).status_code == 409
        assert (await h.post(f"/api/v1/alerts/{a['id']}/ack", role="tablet")).status_code == 403
        resolved = (await h.post(f"/api/v1/alerts/{a['id']}/resolve")).json()
        assert resolved["state"] == "resolved" and resolved["resolved_by"] == "operator"
        detail = (await h.get(f"/api/v1/alerts/{a['id']}", role="tablet")).json()
        assert [s["targets"] for s in detail["steps"]] == [["dashboard"]]
        assert [(d["target"], d["state"]) for d in detail["deliveries"]] == [("dashboard", "delivered")]
        assert detail["next_step_at"] is None
        return (await h.get("/api/v1/alerts/999")).status_code

    assert run_app(cfg, scenario, epoch=EPOCH) == 404
