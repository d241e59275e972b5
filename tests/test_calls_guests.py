"""Guest links with recurring visiting hours (DST-correct, in the resident's zone), contacts' photos on the ringing
screen, and the link's QR code."""

from datetime import UTC, datetime

from apiharness import Harness, run_app
from conftest import auth, write_sim_config

from mobika_server.calls.guests import visit_window
from mobika_server.calls.hours import check_hours
from mobika_server.config import load_config

CALLS = "[calls]\nring_timeout = 5.0\ntick = 0.5\n"
PNG = b"\x89PNG\r\n\x1a\n" + bytes(200)  # a PNG's signature is what the photo check reads
DAILY = {"start": "2026-12-24T15:00", "rrule": "FREQ=DAILY", "duration": 7200.0}


def _t(text: str) -> float:
    return datetime.fromisoformat(text).replace(tzinfo=UTC).timestamp()


def _bearer(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def test_daily_visiting_hours_keep_the_wall_clock_across_the_change_to_summer_time():
    hours = check_hours({"start": "2027-03-26T15:00", "rrule": "FREQ=DAILY", "duration": 7200.0}, "Europe/Berlin")
    link = {"valid_from": _t("2027-03-26T00:00"), "valid_until": _t("2027-04-05T00:00"), "hours": hours}
    # Saturday 27 March, winter time (UTC+1): 15:00-17:00 is 14:00-16:00 UTC
    assert visit_window(link, _t("2027-03-27T14:30")) == (_t("2027-03-27T16:00"), None)
    # Sunday 28 March, summer time (UTC+2): 15:00-17:00 is 13:00-15:00 UTC
    assert visit_window(link, _t("2027-03-28T13:30")) == (_t("2027-03-28T15:00"), None)
    assert visit_window(link, _t("2027-03-28T15:30")) == (None, _t("2027-03-29T13:00"))
    assert visit_window(link, _t("2027-03-28T12:59")) == (None, _t("2027-03-28T13:00"))
    # none left before the link expires; before the link's start the next window is its first
    assert visit_window(link, _t("2027-04-04T16:00")) == (None, None)
    assert visit_window(link, _t("2027-03-25T14:00")) == (None, _t("2027-03-26T14:00"))


def test_a_link_with_visiting_hours_says_when_the_next_opens_and_calls_only_within_them(tmp_path):
    cfg = load_config(write_sim_config(tmp_path, extra=CALLS))
    link = {"resident_id": "anna", "name": "Maria", "valid_for": 7 * 86400.0, "call_length": 7200.0,
            "single_use": False, "hours": DAILY}

    async def scenario(h: Harness) -> dict:
        out = {}
        assert (await h.put("/api/v1/locations/home", {"x": 1.0, "y": 5.3, "theta": 0.0})).status_code == 200
        assert (await h.post("/api/v1/residents", {"id": "anna", "name": "Anna", "room": "home"})).status_code == 201
        bad = [{**link, "hours": None}, {**link, "hours": {**DAILY, "rrule": "FREQ=MINUTELY"}},
               {**link, "hours": {**DAILY, "start": "2026-12-24T15:00+01:00"}},
               {**link, "hours": {**DAILY, "duration": 60.0}}]
        out["bad"] = [(await h.post("/api/v1/guests", b)).json()["error"]["details"][0]["field"] for b in bad]
        made = (await h.post("/api/v1/guests", link)).json()
        out["made"] = made["hours"], made["open_now"], made["next_open"], made["qr_svg"][:18]
        token = _bearer(made["token"])
        own = (await h.client.get("/api/v1/guest", headers=token)).json()
        out["own_before"] = own["open_now"], own["next_open"], own["hours"]["rrule"]
        out["call_before"] = (await h.client.post("/api/v1/calls", json={}, headers=token)).json()["error"]["message"]
        await h.sleep(61.0)  # 15:00:01 in Berlin
        out["own_during"] = (await h.client.get("/api/v1/guest", headers=token)).json()["open_until"]
        call = (await h.client.post("/api/v1/calls", json={}, headers=token)).json()
        out["deadline"] = call["state"], h.robot.components["calls"].calls[call["id"]].max_length
        return out

    out = run_app(cfg, scenario, epoch=_t("2026-12-24T13:59:00"))  # 14:59 in Berlin (UTC+1)
    assert out["bad"] == ["valid_for", "hours.rrule", "hours.start", "hours.duration"]
    hours, open_now, next_open, qr = out["made"]
    assert hours == {**DAILY, "timezone": "Europe/Berlin"} and open_now is False
    assert next_open == "2026-12-24T14:00:00Z" and qr == "data:image/svg+xml"
    assert out["own_before"] == (False, "2026-12-24T14:00:00Z", "FREQ=DAILY")
    assert out["call_before"] == "outside the visiting hours: the next visit opens at 2026-12-24 15:00 Europe/Berlin"
    assert out["own_during"] == "2026-12-24T16:00:00Z"
    state, max_length = out["deadline"]
    assert state == "ringing" and 7197.0 <= max_length <= 7199.0  # the window ends at 17:00, before 7,200 s


def test_a_contacts_photo_is_checked_stored_and_rings_with_the_guest_who_is_that_contact(tmp_path):
    cfg = load_config(write_sim_config(tmp_path, extra=CALLS))

    async def scenario(h: Harness) -> dict:
        out = {}
        c = h.client
        assert (await h.put("/api/v1/locations/home", {"x": 1.0, "y": 5.3, "theta": 0.0})).status_code == 200
        anna = {"id": "anna", "name": "Anna", "room": "home"}
        assert (await h.post("/api/v1/residents", anna)).status_code == 201

        def upload(data: bytes, kind: str, role: str = "operator"):
            return c.post("/api/v1/residents/anna/photos", content=data,
                          headers={**auth(role), "Content-Type": kind})

        out["refused"] = [(r.status_code, r.json()["error"]["message"]) for r in [
            await upload(b"GIF89a" + bytes(100), "image/gif"), await upload(PNG, "image/jpeg"),
            await upload(PNG + bytes(60000), "image/png")]]
        out["as_tablet"] = (await upload(PNG, "image/png", "tablet")).status_code
        photo = (await upload(PNG, "image/png")).json()
        out["photo"] = photo["type"], photo["bytes"], photo["url"]
        got = await c.get(photo["url"], headers=auth("tablet"))
        out["got"] = got.status_code, got.headers["content-type"], got.content == PNG
        out["as_app"] = (await c.get(photo["url"], headers=auth("app"))).status_code
        unknown = {**anna, "contacts": [{"name": "Maria", "photo": "0" * 16}]}
        del unknown["id"]
        out["unknown"] = (await h.put("/api/v1/residents/anna", unknown)).json()["error"]["details"][0]["field"]
        known = {**unknown, "contacts": [{"name": "Maria Schmidt", "relation": "daughter", "photo": photo["photo"]}]}
        assert (await h.put("/api/v1/residents/anna", known)).status_code == 200
        body = {"resident_id": "anna", "name": "Maria", "contact": "Maria Schmidt", "single_use": False}
        out["no_contact"] = (await h.post("/api/v1/guests", {**body, "contact": "Otto"})).json()["error"]["message"]
        made = (await h.post("/api/v1/guests", body)).json()
        call = (await c.post("/api/v1/calls", json={}, headers=_bearer(made["token"]))).json()
        out["remote"] = call["remote"]
        return out

    out = run_app(cfg, scenario)
    assert out["refused"] == [
        (422, "photo: a JPEG, PNG or WebP image is needed"),
        (422, "photo: the image is image/png, not image/jpeg"),
        (422, "photo: 60208 bytes: 60000 at most ([residents] photo_max_bytes; the dashboard scales photos down "
              "before sending)"),
    ]
    assert out["as_tablet"] == 403
    assert out["photo"][:2] == ("image/png", 208) and out["photo"][2].startswith("/api/v1/residents/anna/photos/")
    assert out["got"] == (200, "image/png", True) and out["as_app"] == 403
    assert out["unknown"] == "contacts.0.photo"
    assert out["no_contact"] == "contact: anna has no contact 'Otto'"
    assert out["remote"] == {"type": "guest", "name": "Maria", "link": out["remote"]["link"], "photo": out["photo"][2]}


def test_the_guests_map_and_the_robots_place_on_it_only_during_the_guests_connected_call(tmp_path):
    from mobika_server.auth import Role
    from test_calls import FakeSession

    cfg = load_config(write_sim_config(tmp_path, extra=CALLS))

    async def scenario(h: Harness) -> dict:
        out = {}
        assert (await h.put("/api/v1/locations/home", {"x": 1.0, "y": 5.3, "theta": 0.0})).status_code == 200
        assert (await h.post("/api/v1/residents", {"id": "anna", "name": "Anna", "room": "home"})).status_code == 201
        body = {"resident_id": "anna", "name": "Maria", "single_use": False, "permissions": {"locations": ["home"]}}
        made = (await h.post("/api/v1/guests", body)).json()
        token = _bearer(made["token"])
        meta = (await h.client.get("/api/v1/guest/map", headers=token)).json()
        png = await h.client.get(meta["png"], headers=token)
        out["map"] = meta["resolution"] > 0, png.headers["content-type"], png.content[:4]
        out["where_idle"] = (await h.client.get("/api/v1/guest/where", headers=token)).status_code
        calls = h.robot.components["calls"]
        call = (await h.client.post("/api/v1/calls", json={}, headers=token)).json()
        assert (await h.post(f"/api/v1/calls/{call['id']}/accept", role="tablet")).status_code == 200
        guest = FakeSession(Role.GUEST, h.robot.tokens.device_of(made["token"]))
        kiosk = FakeSession(Role.TABLET, "k1")
        for s in (guest, kiosk):
            await calls.ws_message(s, {"op": "call", "kind": "join", "call": call["id"]})
        for s in (guest, kiosk):
            await calls.ws_message(s, {"op": "call", "kind": "peer", "call": call["id"], "state": "connected"})
        assert (await h.client.post("/api/v1/guest/go", json={"location": "home"}, headers=token)).status_code == 200
        where = (await h.client.get("/api/v1/guest/where", headers=token)).json()
        pose = h.robot.pose()
        out["where"] = where["going_to"], abs(where["pose"]["x"] - pose.x) < 0.05
        out["as_operator"] = (await h.get("/api/v1/guest/where")).status_code
        return out

    out = run_app(cfg, scenario)
    assert out["map"] == (True, "image/png", b"\x89PNG")
    assert out["where_idle"] == 409
    assert out["where"] == ("home", True)
    assert out["as_operator"] == 403


def test_every_refusal_a_guest_sees_carries_a_stable_reason_code_and_its_parameters(tmp_path):
    cfg = load_config(write_sim_config(tmp_path, extra=CALLS))
    base = {"resident_id": "anna", "name": "Maria", "valid_for": 3600.0, "single_use": False,
            "permissions": {"drive": False, "locations": ["home"]}}

    async def scenario(h: Harness) -> dict:
        assert (await h.put("/api/v1/locations/home", {"x": 1.0, "y": 5.3, "theta": 0.0})).status_code == 200
        assert (await h.post("/api/v1/residents", {"id": "anna", "name": "Anna", "room": "home"})).status_code == 201
        hours = (await h.post("/api/v1/guests", {**base, "valid_for": 7 * 86400.0, "hours": DAILY})).json()
        pin = (await h.post("/api/v1/guests", {**base, "pin": "4711"})).json()
        once = (await h.post("/api/v1/guests", {**base, "single_use": True})).json()
        gone = (await h.post("/api/v1/guests", base)).json()
        other = (await h.post("/api/v1/guests", base)).json()
        call = h.client.post
        out = {
            "outside_hours": (await call("/api/v1/calls", json={}, headers=_bearer(hours["token"]))),
            "pin_needed": (await call("/api/v1/calls", json={}, headers=_bearer(pin["token"]))),
            "wrong_pin": (await call("/api/v1/calls", json={"pin": "1234"}, headers=_bearer(pin["token"]))),
            "ringing": (await call("/api/v1/calls", json={}, headers=_bearer(once["token"]))),
            "busy": (await call("/api/v1/calls", json={}, headers=_bearer(other["token"]))),
            "not_in_call": (await call("/api/v1/guest/go", json={"location": "home"},
                                       headers=_bearer(other["token"]))),
        }
        ringing = out["ringing"].json()["id"]
        hang = await call(f"/api/v1/calls/{ringing}/hangup", json={}, headers=_bearer(once["token"]))
        assert hang.status_code == 200, hang.text
        out["used"] = await call("/api/v1/calls", json={}, headers=_bearer(once["token"]))
        assert (await h.client.delete(f"/api/v1/guests/{gone['id']}", headers=auth("operator"))).status_code == 200
        out["revoked"] = await h.client.get("/api/v1/guest", headers=_bearer(gone["token"]))
        return {k: (r.status_code, r.json().get("error", {}).get("reason")) for k, r in out.items()}

    out = run_app(cfg, scenario, epoch=_t("2026-12-24T13:59:00"))
    assert out.pop("ringing")[0] == 201
    assert out["outside_hours"] == (403, {"code": "outside_hours", "params": {"next": "2026-12-24T14:00:00Z"}})
    assert out["pin_needed"] == (403, {"code": "pin_needed", "params": {}})
    assert out["wrong_pin"] == (403, {"code": "wrong_pin", "params": {}})
    assert out["busy"] == (409, {"code": "busy", "params": {}})
    assert out["not_in_call"] == (409, {"code": "not_in_call", "params": {}})
    assert out["used"] == (403, {"code": "used", "params": {}})
    # a revoked link's token is gone: the auth layer answers 401 before the link is looked at (no reason code); the
    # guest's page words every 401 as "unknown or withdrawn"
    assert out["revoked"] == (401, None)
