"""The dashboard's reminders card in headless Chromium against the real daemon: today's occurrences per resident
with their states, the residents table, and an operator confirming an open reminder for a resident."""

from __future__ import annotations

from collections.abc import Iterator
from datetime import datetime, timedelta
from pathlib import Path
from zoneinfo import ZoneInfo

import browserharness
import httpx
import pytest
from browserharness import open_page, wait_for
from conftest import TOKENS, write_sim_config
from daemon import Daemon

browser = browserharness.browser
SCREENSHOT = Path(__file__).resolve().parent.parent / "var" / "screenshots" / "reminders.png"
OPERATOR = {"Authorization": f"Bearer {TOKENS['operator']}"}


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    daemon = Daemon(write_sim_config(tmp_path_factory.mktemp("reminders-dashboard")))
    try:
        base = daemon.base
        for name, pose in (("room_1", (2.5, 7.3)), ("room_2", (7.5, 7.3)), ("lounge", (3.0, 3.2))):
            r = httpx.put(f"{base}/api/v1/locations/{name}", json={"x": pose[0], "y": pose[1], "theta": 0.0}, headers=OPERATOR)
            assert r.status_code == 200, r.text
        for rid, name, room in (("anna", "Anna Schmidt", "room_1"), ("bernd", "Bernd Weber", "room_2")):
            r = httpx.post(f"{base}/api/v1/residents", headers=OPERATOR, json={
                "id": rid, "name": name, "room": room, "usual_places": ["lounge"], "person_id": f"resident_{rid}",
                "timezone": "UTC",
            })
            assert r.status_code == 201, r.text
        now = datetime.now(ZoneInfo("UTC"))
        for rid, kind, title, minutes in (("anna", "medication", "Ramipril", 60), ("anna", "drink", "Water", 120),
                                          ("bernd", "appointment", "Physiotherapy", 90)):
            at = now + timedelta(minutes=minutes)
            if at.date() != now.date():  # keep it today in the browser's (UTC) day
                at = now.replace(hour=23, minute=50 + minutes // 60)
            r = httpx.post(f"{base}/api/v1/reminders", headers=OPERATOR, json={
                "resident_id": rid, "kind": kind, "title": title, "schedule": {"start": at.strftime("%Y-%m-%dT%H:%M")},
            })
            assert r.status_code == 201, r.text
        yield base
    finally:
        daemon.stop()


def test_todays_reminders_per_resident_and_an_operator_confirms_one(browser, server: str) -> None:
    with open_page(browser, timezone_id="UTC") as page:
        page.goto(f"{server}/dashboard/#token={TOKENS['operator']}")
        wait_for(page, server, "document.querySelectorAll('#care-list li.care-occ').length === 3")
        groups = page.locator("#care-list li.care-resident h3").all_text_contents()
        assert groups == ["Anna Schmidt · room_1", "Bernd Weber · room_2"]
        assert page.locator("#care-list .care-pill-scheduled").count() == 3
        assert page.locator("#resident-list tr").count() == 2
        assert "resident_bernd" in page.locator("#resident-list").text_content()
        SCREENSHOT.parent.mkdir(parents=True, exist_ok=True)
        page.locator("#care-card").screenshot(path=str(SCREENSHOT))
        first = page.locator("#care-list li.care-occ").first
        oid = first.get_attribute("data-id")
        first.locator("button[data-confirm]").click()
        wait_for(page, server, f"document.querySelector('#care-list li[data-id=\"{oid}\"] .care-pill-confirmed') !== null")
        occ = httpx.get(f"{server}/api/v1/reminders/occurrences/{oid}", headers=OPERATOR).json()
        assert occ["state"] == "confirmed" and occ["history"][-1]["by"] == "operator"


def test_the_tablet_sees_the_reminders_without_buttons(browser, server: str) -> None:
    with open_page(browser, timezone_id="UTC") as page:
        page.goto(f"{server}/dashboard/#token={TOKENS['tablet']}")
        wait_for(page, server, "document.querySelectorAll('#care-list li.care-occ').length === 3")
        assert page.locator("#care-list button").count() == 0


def test_state_changes_are_pushed_to_the_open_page_over_its_one_websocket_without_polling(browser, server: str) -> None:
    with open_page(browser, timezone_id="UTC") as page:
        sockets: list[str] = []
        requests: list[str] = []
        page.on("websocket", lambda ws: sockets.append(ws.url))
        page.on("request", lambda r: requests.append(r.url))
        page.goto(f"{server}/dashboard/#token={TOKENS['operator']}")
        wait_for(page, server, "document.querySelectorAll('#care-list li.care-occ').length === 3")
        wait_for(page, server, "document.getElementById('conn').textContent === 'Live'")
        page.wait_for_timeout(500)  # the loads the sign-in and the socket's hello started have been answered
        loaded = len(requests)
        occs = httpx.get(f"{server}/api/v1/reminders/occurrences?state=scheduled", headers=OPERATOR).json()
        oid = occs[0]["id"]
        r = httpx.post(f"{server}/api/v1/reminders/occurrences/{oid}/confirm", headers=OPERATOR)  # another client
        assert r.status_code == 200, r.text
        wait_for(page, server, f"document.querySelector('#care-list li[data-id=\"{oid}\"] .care-pill-confirmed') !== null")
        r = httpx.post(f"{server}/api/v1/residents", headers=OPERATOR, json={
            "id": "carla", "name": "Carla Roth", "room": "room_2", "usual_places": [], "timezone": "UTC",
        })
        assert r.status_code == 201, r.text
        wait_for(page, server, "document.querySelectorAll('#resident-list tr').length === 3")
        assert "Carla Roth" in page.locator("#care-list").text_content()
        page.wait_for_timeout(11_000)  # longer than the 10 s the card used to poll at
        for _ in range(300):  # and the tablet card's 15 s poll (of the tablets and their log) has been once
            if any("/api/v1/pairing/tablets" in u for u in requests[loaded:]):
                break
            page.wait_for_timeout(100)
        assert any("/api/v1/pairing/tablets" in u for u in requests[loaded:])
        later = [u for u in requests[loaded:] if any(f"/api/v1/{p}" in u for p in ("reminders", "residents", "auth"))]
        assert not later, later  # nothing fetched (nor a new socket's ticket): both changes came over the socket
        assert [u.split("?")[0].split("/api")[1] for u in sockets] == ["/v1/ws"]  # one WebSocket for every card
