"""Issue 23's evidence chain in headless Chromium on the real daemon: a nurse places the room on the map, admits a
resident and schedules a dose entirely in the dashboard (the test makes neither through the API); the dose falls
due, the robot brings it, the paired kiosk (a second page) shows it, the resident confirms it, the ward lists it."""

from __future__ import annotations

import time
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta
from pathlib import Path

import httpx
import pytest
from browserharness import OPERATOR, browser, login, open_page, run_daemon, wait_for  # noqa: F401
from conftest import TOKENS
from test_dashboard_forms import place_room

SCREENS = Path(__file__).resolve().parent.parent / "var" / "screenshots"
START = (1.5, 5.3)  # where the robot starts in care_home.toml (the corridor): her room is placed there
DUE_MARGIN = 5.0  # [s] real time from choosing the due minute to the form's submit (three fields and a click: 0.6 s)
# the robot's clock runs SCALE times as fast, at the day rates (the robot stays in her room: nothing drives): the whole
# minute the dose is due at comes within 5-15 s of real time instead of 5-65 s; its late window of a minute is 10 s
SCALE = 6.0
DUE_WAIT = 240.0  # [s] real time: due within two minutes, then the delivery, on a heavily loaded machine


@pytest.fixture
def server(tmp_path: Path) -> Iterator[str]:
    with run_daemon(tmp_path, server_extra=f"time_scale = {SCALE}", rates="day") as base:
        yield base


def _api(server: str, path: str) -> object:
    r = httpx.get(f"{server}/api/v1{path}", headers=OPERATOR, timeout=10.0)
    assert r.status_code == 200, r.text
    return r.json()


def _until(fn, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if value := fn():
            return value
        time.sleep(0.1)
    pytest.fail(f"{what} did not happen within {timeout} s")


def test_a_dose_scheduled_in_the_dashboard_is_brought_shown_on_the_kiosk_and_confirmed(
    browser, server: str  # noqa: F811
) -> None:
    SCREENS.mkdir(parents=True, exist_ok=True)
    with open_page(browser, timezone_id="UTC") as nurse, open_page(browser, timezone_id="UTC") as kiosk:
        r = httpx.post(f"{server}/api/v1/pairing/codes", json={"label": "Anna's tablet"}, headers=OPERATOR)
        assert r.status_code == 201, r.text
        kiosk.set_viewport_size({"width": 1280, "height": 800})
        kiosk.goto(r.json()["url"])  # paired through the QR code's link, as the kiosk tests do
        kiosk.wait_for_selector("[data-screen=home] .clock", timeout=60_000)

        nurse.set_viewport_size({"width": 1366, "height": 768})
        login(nurse, server)
        place_room(nurse, server, "Room 1", START)
        nurse.click("#resident-add")
        nurse.fill("#rf-name", "Anna Schmidt")
        nurse.fill("#rf-id", "anna")
        wait_for(nurse, server, "[...document.getElementById('rf-room').options].some((o) => o.value === 'Room 1')")
        nurse.select_option("#rf-room", "Room 1")
        nurse.select_option("#rf-language", "en")
        nurse.fill("#rf-timezone", "UTC")
        nurse.click("#resident-form button[type=submit]")
        wait_for(nurse, server, "document.querySelector('#resident-rows li[data-id=\"anna\"]') !== null")

        wait_for(nurse, server, "document.getElementById('reminder-resident').value === 'anna'")
        nurse.click("#reminder-add")
        nurse.select_option("#mf-kind", "medication")
        nurse.fill("#mf-title", "Ramipril 5 mg")
        nurse.fill("#mf-text", "One tablet with water, please.")
        nurse.fill("#mf-late", "1")  # a short late window: the robot is near, the test need not wait long
        # the next whole minute of the robot's clock at least DUE_MARGIN of real time ahead: only the time fields and
        # the submit are left to do
        now = datetime.fromisoformat(_api(server, "/status")["time"].replace("Z", "+00:00"))
        due = (now + timedelta(seconds=DUE_MARGIN * SCALE + 60)).replace(second=0, microsecond=0)
        nurse.fill("#mf-date", due.date().isoformat())
        nurse.fill("#mf-times input", due.strftime("%H:%M"))
        nurse.select_option("#mf-repeat", "once")
        nurse.click("#reminder-form button[type=submit]")
        wait_for(nurse, server, "document.querySelectorAll('#reminder-rows li[data-id]').length === 1")
        nurse.evaluate("document.getElementById('reminders-card').scrollIntoView()")
        nurse.screenshot(path=str(SCREENS / "chain-1-dashboard-scheduled.png"))
        [dose] = _api(server, "/reminders?resident=anna")
        assert dose["next_due"] == due.strftime("%Y-%m-%dT%H:%M:00Z"), dose
        assert dose["late_window"] == 60 and dose["kind"] == "medication", dose

        kiosk.wait_for_function("() => document.body.dataset.screen === 'reminder'", timeout=DUE_WAIT * 1000)
        assert kiosk.locator("h1").text_content() == "Ramipril 5 mg"
        assert "For Anna Schmidt" in kiosk.locator(".prompt-body").text_content()
        kiosk.screenshot(path=str(SCREENS / "chain-2-kiosk-reminder.png"))
        occ = _until(lambda: next((o for o in _api(server, "/reminders/occurrences?resident=anna")
                                   if o["state"] == "shown"), None), 60.0, "the dose shown (the kiosk acknowledged it)")
        kiosk.click("[data-action=done]")
        kiosk.wait_for_function("() => document.body.dataset.screen === 'answered'", timeout=30_000)
        assert kiosk.locator("h1").text_content() == "Thank you."
        kiosk.screenshot(path=str(SCREENS / "chain-3-kiosk-thanks.png"))
        final = _until(lambda: (o := _api(server, f"/reminders/occurrences/{occ['id']}"))["state"] == "confirmed"
                       and o, 30.0, "the dose confirmed")
        states = [h["state"] for h in final["history"]]
        assert states == ["scheduled", "delivering", "shown", "confirmed"], final["history"]
        assert final["history"][-1]["by"] == "tablet" and final["due"] == dose["next_due"]

        nurse.goto(f"{server}/ward/#token={TOKENS['operator']}")
        item = nurse.locator(f"li[data-occurrence='{occ['id']}'] .occ-state")
        nurse.wait_for_function(
            f"() => document.querySelector(\"li[data-occurrence='{occ['id']}'] .occ-state\")?.textContent"
            " === 'confirmed'", timeout=30_000)
        assert item.text_content() == "confirmed"
        nurse.screenshot(path=str(SCREENS / "chain-4-ward-confirmed.png"), full_page=True)
