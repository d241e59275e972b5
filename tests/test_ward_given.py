"""The ward in headless Chromium on the real daemon: a nurse records "given by <name> at <time>" on a due dose the
robot cannot bring (e-stop latched); a time in the future is refused next to the field; English and German."""

from __future__ import annotations

import time
from datetime import datetime, timedelta
from pathlib import Path
from zoneinfo import ZoneInfo

import httpx
from browserharness import OPERATOR, browser, fresh_server, open_page  # noqa: F401 - fixtures

from mobika_server.staff import UserStore

SCREENS = Path(__file__).resolve().parent.parent / "var" / "screenshots"
ZONE = "Europe/Berlin"
DUE_WAIT = 150.0  # [s] real time: the dose falls due within seconds; the loaded machine may be slow to notice
LEAD = 8.0  # [s] real time from now to the doses' start (to the second): the reminders are stored long before


def _post(server: str, path: str, body: dict) -> dict:
    r = httpx.post(f"{server}/api/v1{path}", headers=OPERATOR, json=body, timeout=10.0)
    assert r.status_code in (200, 201), r.text
    return r.json()


def _occurrences(server: str) -> list[dict]:
    return httpx.get(f"{server}/api/v1/reminders/occurrences?resident=anna", headers=OPERATOR, timeout=10.0).json()


def test_a_nurse_records_on_the_ward_that_she_gave_a_dose_in_english_and_german(
    browser, fresh_server: str, tmp_path  # noqa: F811
) -> None:
    UserStore(tmp_path / "data" / "users.json").add("maria", "Schwester Maria", "operator", "geheim-123")
    server = fresh_server
    r = httpx.put(f"{server}/api/v1/locations/Room_1", headers=OPERATOR, json={"x": 6.5, "y": 7.3, "theta": 0.0})
    assert r.status_code == 200, r.text
    _post(server, "/residents", {"id": "anna", "name": "Anna Schmidt", "room": "Room_1", "timezone": ZONE})
    _post(server, "/stop", {"reason": "ward test"})  # the robot cannot bring the doses: they stay due
    start = (datetime.now().astimezone() + timedelta(seconds=LEAD)).replace(microsecond=0)  # not the next minute
    local = start.astimezone(ZoneInfo(ZONE)).strftime("%Y-%m-%dT%H:%M:%S")
    for title in ("Blood pressure", "Blutdruck"):
        _post(server, "/reminders", {"resident_id": "anna", "kind": "medication", "title": title,
                                     "schedule": {"start": local}})
    deadline = time.monotonic() + DUE_WAIT
    while any(not o["alert_id"] for o in _occurrences(server)) and time.monotonic() < deadline:
        time.sleep(1.0)  # due and undeliverable: the alert is raised the moment it falls due
    occs = {o["title"]: o for o in _occurrences(server)}
    assert set(occs) == {"Blood pressure", "Blutdruck"}, occs  # both stored before they were due
    assert all(o["state"] == "scheduled" and o["alert_id"] for o in occs.values()), occs
    for lang, title, words in (("en", "Blood pressure", "given by Schwester Maria at "),
                               ("de", "Blutdruck", "gegeben von Schwester Maria um ")):
        oid = occs[title]["id"]
        with open_page(browser, timezone_id=ZONE) as page:
            page.set_viewport_size({"width": 1366, "height": 768})
            page.goto(f"{server}/ward/?lang={lang}")
            page.fill("#login-user", "maria")
            page.fill("#login-password", "geheim-123")
            page.click("#login-form button[type=submit]")
            item = page.locator(f"li[data-occurrence='{oid}']")
            item.locator("button[data-action='given']").click()
            field = item.locator(".given-form input[name='at']")
            now = field.input_value()
            future = (datetime.strptime(now, "%H:%M") + timedelta(minutes=30)).strftime("%H:%M")
            if future < now:  # past midnight: the day's last minute is in the future too
                future = "23:59"
            field.fill(future)
            item.locator(".given-form button[type=submit]").click()
            page.wait_for_function(
                f"() => document.querySelector(\"li[data-occurrence='{oid}'] .given-form .form-error\")"
                ".textContent.includes('at: ')")
            assert field.get_attribute("aria-invalid") == "true"
            assert "in the future" in item.locator(".form-error").text_content()
            page.screenshot(path=str(SCREENS / f"ward-given-refused-{lang}.png"), full_page=True)
            field.fill(now)
            item.locator(".given-form button[type=submit]").click()
            item.locator(".occ-note").wait_for()
            # the default left as it was sends no time: the server records its own now, a minute on if the clock
            # turned since the form opened
            later = (datetime.strptime(now, "%H:%M") + timedelta(minutes=1)).strftime("%H:%M")
            assert item.locator(".occ-note").text_content() in (words + now, words + later)
            assert item.locator(".occ-state").text_content() == ("confirmed" if lang == "en" else "bestätigt")
            assert item.locator("button[data-action='given']").count() == 0  # answered: nothing to record
            page.screenshot(path=str(SCREENS / f"ward-given-{lang}.png"), full_page=True)
        got = httpx.get(f"{server}/api/v1/reminders/occurrences/{oid}", headers=OPERATOR, timeout=10.0).json()
        assert got["state"] == "confirmed" and got["history"][-1]["by"] == "Schwester Maria", got
        alert = httpx.get(f"{server}/api/v1/alerts/{got['alert_id']}", headers=OPERATOR, timeout=10.0).json()
        assert alert["state"] == "resolved" and alert["resolved_by"] == "Schwester Maria", alert
