"""Guest links end to end in two headless Chromium instances (the kiosk and a guest's /call/ page, fake camera and
microphone): the kiosk rings with the caller's photo (a contact's) or their initial; during the call the guest's page
shows the map with the robot on it and the allowed places as buttons where they are; outside the visiting hours the
page says when the next visit opens and Call waits."""

from __future__ import annotations

from collections.abc import Iterator
from datetime import UTC, datetime, timedelta
from pathlib import Path

import httpx
import pytest
from browserharness import open_page
from conftest import TOKENS, write_sim_config
from daemon import Daemon
from test_calls_browser import WAIT, browsers  # noqa: F401 - the tablet's and the guest's Chromium
from test_guests_dashboard import _png

OPERATOR = {"Authorization": f"Bearer {TOKENS['operator']}"}
CONFIG = "[calls]\nring_timeout = 20.0\n[tablet]\nredeem_per_client = 50\n"
SHOTS = Path(__file__).resolve().parent.parent / "var" / "screenshots"


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    daemon = Daemon(write_sim_config(tmp_path_factory.mktemp("calls_guests_browser"), extra=CONFIG))
    try:
        base = daemon.base
        for name, x, y in (("anna_door", 1.5, 5.3), ("lounge", 3.0, 3.2)):
            r = httpx.put(f"{base}/api/v1/locations/{name}", json={"x": x, "y": y, "theta": 0.0}, headers=OPERATOR)
            assert r.status_code == 200, r.text
        photo = httpx.post(f"{base}/api/v1/residents", headers=OPERATOR, json={
            "id": "anna", "name": "Anna Schmidt", "room": "anna_door", "language": "en", "timezone": "UTC"})
        assert photo.status_code == 201, photo.text
        up = httpx.post(f"{base}/api/v1/residents/anna/photos", content=_png(96, 96, (30, 90, 160)),
                        headers={**OPERATOR, "Content-Type": "image/png"})
        assert up.status_code == 201, up.text
        r = httpx.put(f"{base}/api/v1/residents/anna", headers=OPERATOR, json={
            "name": "Anna Schmidt", "room": "anna_door", "language": "en", "timezone": "UTC",
            "contacts": [{"name": "Maria Schmidt", "relation": "daughter", "photo": up.json()["photo"]}]})
        assert r.status_code == 200, r.text
        yield base
    finally:
        daemon.stop()


def _link(base: str, **extra) -> dict:
    r = httpx.post(f"{base}/api/v1/guests", headers=OPERATOR, json={
        "resident_id": "anna", "name": "Maria", "contact": "Maria Schmidt", "valid_for": 3600.0, "single_use": False,
        "permissions": {"drive": True, "locations": ["anna_door", "lounge"]}, **extra})
    assert r.status_code == 201, r.text
    return r.json()


def _kiosk(base: str) -> str:
    return httpx.post(f"{base}/api/v1/pairing/codes", json={"label": "robot"}, headers=OPERATOR).json()["url"]


def test_the_kiosk_rings_with_the_callers_photo_and_the_guest_sees_the_robot_and_the_places_on_the_map(
        server, browsers, tmp_path):
    from test_kiosk import check  # axe 0 serious, text >= 24 px, targets >= 64 px, no scrolling, both orientations

    kiosk_browser, guest_browser = browsers
    link = _link(server)
    with open_page(kiosk_browser, timezone_id="UTC") as kiosk, open_page(guest_browser, timezone_id="UTC") as guest:
        kiosk.tmp = tmp_path
        kiosk.goto(_kiosk(server))
        kiosk.wait_for_selector("[data-screen=home] .clock")
        guest.goto(link["url"])
        guest.wait_for_selector("#start:not([hidden])")
        assert guest.is_hidden("#hours")  # a link without visiting hours: nothing to say
        guest.click("#call")
        kiosk.wait_for_selector("[data-screen=call_ringing] [data-avatar=photo] img.call-photo", timeout=WAIT)
        kiosk.wait_for_function("() => document.querySelector('img.call-photo').naturalWidth === 96")
        SHOTS.mkdir(parents=True, exist_ok=True)
        kiosk.screenshot(path=str(SHOTS / "call-ringing-photo.png"))
        check(kiosk, "call-ringing-photo")
        kiosk.click("[data-action=call_accept]")
        guest.wait_for_function("() => window.mobikaCall.state === 'connected'", timeout=WAIT)
        guest.wait_for_selector("#map .map-image", timeout=WAIT)
        guest.wait_for_function("() => window.mobikaCall.where && !document.querySelector('.map-robot').hidden",
                                timeout=WAIT)
        places = guest.evaluate("""() => [...document.querySelectorAll('#map [data-place]')].map((b) => {
            const r = b.getBoundingClientRect(), m = document.querySelector('#map .map-image').getBoundingClientRect();
            return [b.dataset.place, (r.x + r.width / 2 - m.x) / m.width, (m.bottom - r.y - r.height / 2) / m.height];
        })""")
        meta = httpx.get(f"{server}/api/v1/map", headers=OPERATOR).json()
        for name, fx, fy in places:
            pose = {"anna_door": (1.5, 5.3), "lounge": (3.0, 3.2)}[name]
            x = meta["origin"]["x"] + fx * meta["width"] * meta["resolution"]
            y = meta["origin"]["y"] + fy * meta["height"] * meta["resolution"]
            assert abs(x - pose[0]) < 0.1 and abs(y - pose[1]) < 0.1, (name, x, y)
        assert sorted(p[0] for p in places) == ["anna_door", "lounge"]
        assert guest.locator("#place-buttons button").count() == 0  # they are on the map
        guest.click("#map [data-place=lounge]")
        guest.wait_for_function("() => window.mobikaCall.where.going_to === 'lounge'", timeout=WAIT)
        guest.wait_for_selector("#map [data-place=lounge][aria-pressed=true]")
        guest.screenshot(path=str(SHOTS / "call-guest-map.png"), full_page=True)
        guest.click("#hangup")
        kiosk.wait_for_selector("#call-layer", state="hidden", timeout=WAIT)

        call = httpx.post(f"{server}/api/v1/calls", headers=OPERATOR, json={"kind": "staff", "name": "Schwester Eva"})
        kiosk.wait_for_selector("[data-screen=call_ringing] [data-avatar=initial]", timeout=WAIT)
        assert kiosk.text_content(".call-initial") == "S"
        assert httpx.post(f"{server}/api/v1/calls/{call.json()['id']}/hangup", headers=OPERATOR).status_code == 200
        kiosk.wait_for_selector("#call-layer", state="hidden", timeout=WAIT)


def test_the_kiosks_call_list_shows_each_contacts_photo_or_their_initial(server, browsers, tmp_path):
    from test_kiosk import check

    kiosk_browser, guest_browser = browsers
    link = _link(server)
    with open_page(kiosk_browser, timezone_id="UTC") as kiosk, open_page(guest_browser, timezone_id="UTC") as guest:
        kiosk.tmp = tmp_path
        guest.goto(link["url"])  # the guest's page is open: the resident can call her
        guest.wait_for_selector("#start:not([hidden])")
        kiosk.goto(_kiosk(server))
        kiosk.wait_for_selector("[data-screen=home] [data-action=call]")
        kiosk.click("[data-action=call]")
        maria = f"[data-screen=call] [data-contact='{link['id']}']"
        kiosk.wait_for_selector(f"{maria} [data-avatar=photo] img.call-photo", timeout=WAIT)
        kiosk.wait_for_function(f"() => document.querySelector(\"{maria} img.call-photo\").naturalWidth === 96")
        assert kiosk.text_content(maria).strip() == "Maria"
        nurse = "[data-screen=call] [data-contact=staff]"
        assert kiosk.get_attribute(f"{nurse} .call-avatar", "data-avatar") == "initial"
        label = kiosk.text_content(f"{nurse} span:not(.call-initial)")  # "The nurse" or "Die Pflegekraft"
        assert kiosk.text_content(f"{nurse} .call-initial") == label[0], label
        SHOTS.mkdir(parents=True, exist_ok=True)
        kiosk.screenshot(path=str(SHOTS / "call-list-photos.png"))
        check(kiosk, "call-list-photos")


def test_outside_the_visiting_hours_the_page_says_when_the_next_visit_opens_and_call_waits(server, browsers):
    _, guest_browser = browsers
    now = datetime.now(UTC)
    later = now + timedelta(hours=3)
    hours = {"start": later.strftime("%Y-%m-%dT%H:%M"), "rrule": "FREQ=DAILY", "duration": 3600.0}
    closed = _link(server, hours=hours, valid_for=7 * 86400.0)
    start = now - timedelta(minutes=10)
    open_now = _link(server, hours={**hours, "start": start.strftime("%Y-%m-%dT%H:%M")}, valid_for=7 * 86400.0)
    with open_page(guest_browser, timezone_id="UTC", locale="en-GB") as guest:
        guest.goto(closed["url"])
        guest.wait_for_selector("#hours:not([hidden])")
        text = guest.text_content("#hours")
        assert text.startswith("Visiting hours: the next visit opens on ") and later.strftime("%H:%M") in text
        assert guest.is_disabled("#call")
        guest.screenshot(path=str(SHOTS / "call-guest-hours.png"), full_page=True)
        r = httpx.post(f"{server}/api/v1/calls", json={}, headers={"Authorization": f"Bearer {closed['token']}"})
        assert r.status_code == 403 and r.json()["error"]["message"].startswith("outside the visiting hours")
        assert r.json()["error"]["reason"]["code"] == "outside_hours"
        guest.goto("about:blank")
        guest.goto(open_now["url"])
        guest.wait_for_selector("#hours:not([hidden])")
        until = (start + timedelta(hours=1)).strftime("%H:%M")
        assert guest.text_content("#hours").startswith("Visiting hours: you can call now, until ")
        assert until in guest.text_content("#hours") and guest.is_enabled("#call")


def test_staff_looking_in_are_seen_on_the_kiosk_and_a_second_call_meanwhile_is_refused_with_the_reason(
        server, browsers):
    import browserharness

    kiosk_browser, staff_browser = browsers
    link = _link(server)
    with open_page(kiosk_browser, timezone_id="UTC") as kiosk, open_page(staff_browser) as dashboard:
        kiosk.goto(_kiosk(server))
        kiosk.wait_for_selector("[data-screen=home] .clock")
        browserharness.login(dashboard, server)
        dashboard.wait_for_selector("#lookin-start:not([disabled])")
        dashboard.click("#lookin-start")
        dashboard.wait_for_function("() => window.mobikaLookIn.state === 'connected'", timeout=WAIT)
        # the staff member's own camera reaches the tablet: the kiosk decodes it and shows it in the call screen
        kiosk.wait_for_function("() => window.mobikaKiosk.stats && window.mobikaKiosk.stats.framesDecoded > 0",
                                timeout=WAIT)
        assert kiosk.evaluate("() => document.querySelector('.call-remote').videoWidth > 0")
        kiosk.screenshot(path=str(SHOTS / "call-lookin-kiosk.png"))
        with open_page(kiosk_browser) as page:  # a guest calls meanwhile: the page says why not
            page.goto(link["url"])
            page.wait_for_selector("#start:not([hidden])")
            page.click("#call")
            page.wait_for_function("() => document.getElementById('status').textContent.startsWith('Not now')")
            said = page.text_content("#status")
        guest = httpx.post(f"{server}/api/v1/calls", json={}, headers={"Authorization": f"Bearer {link['token']}"})
        staff = httpx.post(f"{server}/api/v1/calls", headers=OPERATOR, json={"kind": "staff", "name": "Pfleger Tom"})
        look_in = httpx.get(f"{server}/api/v1/calls", headers=OPERATOR).json()[0]
        assert httpx.post(f"{server}/api/v1/calls/{look_in['id']}/hangup", headers=OPERATOR).status_code == 200
        kiosk.wait_for_selector("#call-layer", state="hidden", timeout=WAIT)
        dashboard.wait_for_function("() => window.mobikaLookIn.state === 'ended'", timeout=WAIT)
    assert said == "Not now: the robot is in another call. Please try again in a few minutes."  # the page's words
    assert guest.status_code == 409
    assert guest.json()["error"]["message"] == "the robot is in another call now: please try again in a few minutes"
    assert staff.status_code == 409
    assert staff.json()["error"]["message"].startswith("the robot is in a call already (look_in with Staff (dashboard), "
                                                       "connected, call ")


def test_a_german_guest_page_words_the_servers_refusals_in_german(server, browsers):
    _, guest_browser = browsers
    pin = _link(server, pin="4711")
    with open_page(guest_browser, timezone_id="Europe/Berlin", locale="de-DE") as guest:
        guest.goto(pin["url"])
        guest.wait_for_selector("#start:not([hidden])")
        guest.fill("#pin", "1234")
        guest.click("#call")
        guest.wait_for_function("() => document.getElementById('status').textContent.length > 0")
        assert guest.text_content("#status") == "Die PIN ist falsch. Bitte versuchen Sie es noch einmal."
        guest.fill("#pin", "")
        guest.click("#call")
        guest.wait_for_function("() => document.getElementById('status').textContent.startsWith('Bitte geben')")
        assert guest.text_content("#status") == "Bitte geben Sie die PIN ein."
        SHOTS.mkdir(parents=True, exist_ok=True)
        guest.screenshot(path=str(SHOTS / "call-guest-de-refused.png"), full_page=True)
        assert httpx.delete(f"{server}/api/v1/guests/{pin['id']}", headers=OPERATOR).status_code == 200
        guest.goto("about:blank")
        guest.goto(pin["url"])
        guest.wait_for_function("() => document.getElementById('status').textContent.length > 0")
        said = guest.text_content("#status")
        assert said == "Dieser Link funktioniert nicht: Er ist unbekannt oder wurde zurückgezogen.", said
        assert guest.is_hidden("#start")
