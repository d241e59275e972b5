"""A nurse records that she gave a dose herself: confirmed, named and timed in the history (en/de), its alert
resolved; refused on a future dose (409), a time in the future (422 `at`), a nameless device token, the tablet."""

from __future__ import annotations

from datetime import datetime, timedelta
from zoneinfo import ZoneInfo

from apiharness import Harness, run_app
from test_reminders import EPOCH, care_config, reminder, wait_state
from test_residents import ANNA, add_places

from mobika_server.staff import UserStore

BERLIN = ZoneInfo("Europe/Berlin")


def test_a_nurse_records_a_dose_she_gave_and_a_future_dose_or_a_future_time_is_refused(tmp_path):
    cfg = care_config(tmp_path)
    UserStore(tmp_path / "data" / "users.json").add("maria", "Schwester Maria", "operator", "geheim-123")

    async def scenario(h: Harness) -> dict:
        login = await h.client.post("/api/v1/auth/login", json={"username": "maria", "password": "geheim-123"})
        maria = {"Authorization": f"Bearer {login.json()['token']}"}

        async def given(oid: int, body: dict | None = None, headers: dict = maria):
            return await h.client.post(f"/api/v1/reminders/occurrences/{oid}/given", json=body, headers=headers)

        await add_places(h)
        await h.post("/api/v1/residents", ANNA)
        await h.post("/api/v1/reminders", reminder(schedule={"start": "2026-10-25T07:00"}))
        first = (await h.get("/api/v1/reminders/occurrences")).json()[0]
        out = {"early": await given(first["id"])}  # 06:59:50: not due yet
        out["shown"] = await wait_state(h, first["id"], {"shown"}, 300)
        out["future_at"] = await given(first["id"], {"at": "23:59"})
        out["bad_at"] = await given(first["id"], {"at": "at noon"})
        out["nameless"] = await given(first["id"], {}, {"Authorization": "Bearer nobody"})
        out["device"] = await h.post(f"/api/v1/reminders/occurrences/{first['id']}/given", {})
        out["tablet"] = await h.post(f"/api/v1/reminders/occurrences/{first['id']}/given", {}, role="tablet")
        out["given"] = await given(first["id"], {"at": "07:00"})
        out["again"] = await given(first["id"])
        out["first"] = (await h.get(f"/api/v1/reminders/occurrences/{first['id']}")).json()
        await h.sleep(2.0)
        out["tasks"] = [t for t in (await h.get("/api/v1/tasks")).json()["tasks"] if t["type"] == "reminder"]
        # a dose the robot cannot bring (e-stop latched) is due and still scheduled: the nurse gives it
        now = datetime.fromtimestamp(h.robot.epoch_now(), BERLIN)
        start = (now + timedelta(seconds=10)).replace(microsecond=0)  # to the second: no wait for the next minute
        once = {"start": start.strftime("%Y-%m-%dT%H:%M:%S")}
        await h.post("/api/v1/reminders", reminder(title="Water pill", schedule=once))
        second = next(o for o in (await h.get("/api/v1/reminders/occurrences")).json() if o["title"] == "Water pill")
        out["not_due"] = await given(second["id"])
        await h.post("/api/v1/stop", {"reason": "test"})
        while h.robot.epoch_now() < start.timestamp() + 15:
            await h.sleep(1.0)
        out["waiting"] = (await h.get(f"/api/v1/reminders/occurrences/{second['id']}")).json()
        out["by_token"] = await h.post(f"/api/v1/reminders/occurrences/{second['id']}/given", {"by": "Pfleger Tom"})
        out["alerts"] = (await h.get("/api/v1/alerts")).json()
        return out

    r = run_app(cfg, scenario, epoch=EPOCH)
    assert r["early"].status_code == 409, r["early"].text
    assert "not due until 07:00 on 2026-10-25 (Europe/Berlin)" in r["early"].json()["error"]["message"]
    assert r["shown"]["state"] == "shown", r["shown"]
    for key in ("future_at", "bad_at"):
        assert r[key].status_code == 422, r[key].text
        assert r[key].json()["error"]["message"].startswith("at: "), r[key].text
    assert "in the future" in r["future_at"].json()["error"]["message"]
    assert r["nameless"].status_code == 401
    assert r["device"].status_code == 422 and "by: " in r["device"].json()["error"]["message"], r["device"].text
    assert r["tablet"].status_code == 403
    assert r["given"].status_code == 200, r["given"].text
    occ = r["first"]
    assert occ["state"] == "confirmed" and occ["answered_at"] == "2026-10-25T06:00:00Z", occ
    last = occ["history"][-1]
    assert (last["state"], last["by"]) == ("confirmed", "Schwester Maria"), last
    assert last["detail"] == "given by Schwester Maria at 07:00 on 2026-10-25 (Europe/Berlin)"
    assert last["texts"] == {"en": "given by Schwester Maria at 07:00", "de": "gegeben von Schwester Maria um 07:00"}
    assert all("texts" not in e for e in occ["history"][:-1])
    assert r["again"].status_code == 409 and "confirmed" in r["again"].json()["error"]["message"]
    assert r["tasks"][-1]["state"] == "succeeded", r["tasks"]  # the delivery ended: answered
    assert r["not_due"].status_code == 409
    assert r["waiting"]["state"] == "scheduled" and r["waiting"]["alert_id"], r["waiting"]  # due, undeliverable
    # held behind the latch it was never stored as delivering, nor one history line per 10 s retry
    assert [e["state"] for e in r["waiting"]["history"]] == ["scheduled", "scheduled"], r["waiting"]["history"]
    done = r["by_token"]
    assert done.status_code == 200 and done.json()["state"] == "confirmed", done.text
    alert = next(a for a in r["alerts"] if str(a["id"]) == r["waiting"]["alert_id"])
    assert alert["kind"] == "reminder_undeliverable" and alert["state"] == "resolved"
    assert alert["resolved_by"] == "Pfleger Tom"
