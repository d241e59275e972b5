"""The dashboard's forms in headless Chromium against the real daemon: a nurse places a room on the map, admits a
resident and schedules a daily dose entirely in the page (the test reads the API only to check); a bad field shows
the API's 422 next to it; edit, remove and the .ics import work; the German strings."""

from __future__ import annotations

import math
from datetime import date
from pathlib import Path

import httpx
from axe_playwright_python.sync_playwright import Axe
from browserharness import (  # noqa: F401 - browser, page and server are fixtures
    OPERATOR,
    browser,
    login,
    map_meta,
    map_point,
    open_page,
    page,
    server,
    wait_for,
)
from conftest import TOKENS

SCREENS = Path(__file__).resolve().parent.parent / "var" / "screenshots"
AXE = Axe()
AXE_OPTIONS = {
    "resultTypes": ["violations"],
    "runOnly": {"type": "tag", "values": ["wcag2a", "wcag2aa", "wcag21a", "wcag21aa", "best-practice"]},
}
FORM_CARDS = {"include": [["#residents-card"], ["#reminders-card"], ["#places-card"]]}
ROOM = (2.5, 7.3)  # free floor in room 1 of care_home.toml
ICS = b"""BEGIN:VCALENDAR\r
VERSION:2.0\r
PRODID:-//test//forms//EN\r
BEGIN:VEVENT\r
UID:physio-1@test\r
DTSTAMP:20261201T080000Z\r
DTSTART:20270115T100000Z\r
SUMMARY:Physiotherapy\r
END:VEVENT\r
END:VCALENDAR\r
"""


def api(server: str, path: str) -> httpx.Response:
    return httpx.get(f"{server}/api/v1{path}", headers=OPERATOR, timeout=2.0)


def error_next_to(page, field: str) -> str:
    """The text of the error the form shows right after the element of ``field`` (or the label around it)."""
    sel = f".field-error[data-error-for='{field}']"
    page.wait_for_selector(sel)
    adjacent = page.evaluate("""(field) => {
        const before = document.querySelector(`.field-error[data-error-for="${field}"]`).previousElementSibling;
        return before.matches(`[data-field="${field}"]`) || before.querySelector(`[data-field="${field}"]`) !== null;
    }""", field)
    assert adjacent, f"the error of {field} is not next to its field"
    return page.text_content(sel)


def axe_clean(page, what: str) -> None:
    """No serious or critical axe-core finding in the form cards as they are shown now."""
    results = AXE.run(page, context=FORM_CARDS, options=AXE_OPTIONS)
    bad = [v for v in results.response["violations"] if v["impact"] in ("serious", "critical")]
    assert not bad, f"{what}:\n" + results.generate_report()


def place_room(page, server: str, name: str, at: tuple[float, float]) -> None:
    """Name a place, press on the map at ``at`` and drag 0.6 m north (heading +90°)."""
    meta = map_meta(server)
    wait_for(page, server, "document.getElementById('map').dataset.map === 'loaded'")
    page.fill("#place-name", name)
    page.click("#place-pick")
    assert page.get_attribute("#place-pick", "aria-pressed") == "true"
    page.mouse.move(*map_point(page, meta, *at))
    page.mouse.down()
    page.mouse.move(*map_point(page, meta, at[0], at[1] + 0.6), steps=4)
    page.mouse.up()
    wait_for(page, server, f"document.getElementById('place-hint').textContent.includes('{name}')")


def test_a_nurse_places_a_room_admits_a_resident_and_schedules_a_daily_dose_in_the_page(browser, server: str) -> None:
    with open_page(browser, timezone_id="UTC") as page:
        page.set_viewport_size({"width": 1366, "height": 768})
        login(page, server)
        # A room placed on the map by click and drag, no driving.
        page.fill("#place-label-de", "Zimmer zwölf")  # the names the ward, the kiosk and alerts show
        page.fill("#place-label-en", "Room twelve")
        place_room(page, server, "Room 12", ROOM)
        loc = api(server, "/locations/Room%2012").json()
        assert loc["labels"] == {"de": "Zimmer zwölf", "en": "Room twelve"}, loc
        assert page.input_value("#place-label-de") == "" and page.input_value("#place-label-en") == ""
        page.fill("#place-name", "Room 12")  # a known name: its display names come back, placing again keeps them
        page.dispatch_event("#place-name", "change")
        assert page.input_value("#place-label-de") == "Zimmer zwölf"
        page.fill("#place-name", "")
        page.fill("#place-label-de", "")
        page.fill("#place-label-en", "")
        assert math.hypot(loc["x"] - ROOM[0], loc["y"] - ROOM[1]) < 0.05, loc
        assert abs(loc["theta"] - math.pi / 2) < 0.1, loc
        assert page.get_attribute("#place-pick", "aria-pressed") == "false"
        wait_for(page, server, "document.getElementById('map').dataset.locations === '1'")
        page.wait_for_timeout(100)  # one animation frame: the marker is drawn
        page.locator(".map-card").screenshot(path=str(_screens() / "forms-place-on-map-1366.png"))
        # One picking mode at a time: Go to ends the placing, and keeps its own crosshair.
        page.fill("#place-name", "Lounge 2")
        page.click("#place-pick")
        page.click("#goto-mode")
        assert page.get_attribute("#place-pick", "aria-pressed") == "false"
        assert page.get_attribute("#goto-mode", "aria-pressed") == "true"
        assert "picking" in page.get_attribute("#map", "class")
        page.click("#goto-mode")
        page.fill("#place-name", "")

        # No resident yet: nothing to schedule, so no reminder button or import (no dead controls).
        assert page.text_content("#reminders-state") == "Admit a resident first."
        assert page.is_hidden("#reminder-add") and page.is_hidden("#ics-form") and page.is_hidden("#reminder-for")
        # Admit: the room is offered; a bad zone and a bad e-mail are refused by the API, shown next to the fields.
        page.click("#resident-add")
        page.fill("#rf-name", "Anna Schmidt")
        page.fill("#rf-id", "anna")
        wait_for(page, server, "[...document.getElementById('rf-room').options].some((o) => o.value === 'Room 12')")
        page.select_option("#rf-room", "Room 12")
        page.fill("#rf-timezone", "Europe/Berlinn")
        page.fill("#rf-distance", "0.8")
        page.select_option("#rf-mode", "front")
        page.select_option("#rf-preset", "sitting")
        page.fill("#rf-notes", "Hard of hearing on the left.\nLikes tea.")
        page.click("#rf-contact-add")
        page.fill("[data-field='contacts.0.name']", "Petra Schmidt")
        page.fill("[data-field='contacts.0.relation']", "daughter")
        page.fill("[data-field='contacts.0.email']", "petra-at-home")
        page.click("#resident-form button[type=submit]")
        assert "unknown IANA time zone 'Europe/Berlinn'" in error_next_to(page, "timezone")
        assert api(server, "/residents").json() == []
        page.fill("#rf-timezone", "UTC")
        page.click("#resident-form button[type=submit]")
        assert "contacts.0.email" in error_next_to(page, "contacts.0.email")
        assert page.locator(".field-error").count() == 1  # the zone's error is gone
        page.screenshot(path=str(_screens() / "forms-resident-error-1366.png"), full_page=False)
        axe_clean(page, "the resident form with an error")
        page.fill("[data-field='contacts.0.email']", "petra@example.org")
        page.click("#resident-form button[type=submit]")
        # the list may show her (pushed over the stream) a moment before the form closes on the POST's answer
        wait_for(page, server, "document.querySelector('#resident-rows li[data-id=\"anna\"]') !== null"
                 " && document.getElementById('resident-form').hidden")
        anna = api(server, "/residents/anna").json()
        assert anna["name"] == "Anna Schmidt" and anna["room"] == "Room 12" and anna["timezone"] == "UTC"
        assert anna["preferred_distance"] == 0.8 and anna["mode"] == "front" and anna["tablet_preset"] == "sitting"
        assert anna["notes"] == "Hard of hearing on the left.\nLikes tea."
        assert anna["contacts"] == [{"name": "Petra Schmidt", "relation": "daughter", "phone": "",
                                     "email": "petra@example.org", "photo": None}]  # no photo given

        # A daily dose at 08:00 for her.
        wait_for(page, server, "document.getElementById('reminder-resident').value === 'anna'")
        page.click("#reminder-add")
        page.select_option("#mf-kind", "medication")
        page.fill("#mf-title", "Ramipril")
        page.fill("#mf-text", "One tablet with water.")
        page.fill("#mf-times input", "08:00")
        page.select_option("#mf-repeat", "daily")
        assert page.text_content("#mf-summary").startswith("every day at 08:00, from ")
        page.fill("#mf-late", "20")
        page.click("#reminder-form button[type=submit]")
        wait_for(page, server, "document.querySelectorAll('#reminder-rows li[data-id]').length === 1")
        page.locator("#reminders-card").scroll_into_view_if_needed()
        page.screenshot(path=str(_screens() / "forms-reminders-1366.png"))
        [dose] = api(server, "/reminders?resident=anna").json()
        today = date.today().isoformat()
        assert dose["kind"] == "medication" and dose["title"] == "Ramipril" and dose["text"] == "One tablet with water."
        assert dose["schedule"] == {"start": f"{today}T08:00", "timezone": "UTC", "rrule": "FREQ=DAILY"}
        assert dose["late_window"] == 1200 and dose["reask_interval"] == 120 and dose["reask_count"] == 2
        assert dose["next_due"].endswith("T08:00:00Z"), dose
        assert "every day at 08:00" in page.text_content(f"#reminder-rows li[data-id='{dose['id']}']")


def test_reminder_edit_weekly_with_two_times_a_bad_rule_next_to_its_field_and_remove(browser, server: str) -> None:
    _resident(server, "bernd", "Bernd Weber")
    r = httpx.post(f"{server}/api/v1/reminders", headers=OPERATOR, json={
        "resident_id": "bernd", "kind": "drink", "title": "Water", "schedule": {"start": "2027-01-04T10:00"}})
    assert r.status_code == 201, r.text
    rid = r.json()["id"]
    with open_page(browser, timezone_id="UTC") as page:
        login(page, server)
        page.select_option("#reminder-resident", "bernd")
        row = f"#reminder-rows li[data-id='{rid}']"
        page.wait_for_selector(row)
        page.click(f"{row} button:text('Edit')")
        assert page.input_value("#mf-repeat") == "once" and page.input_value("#mf-times input") == "10:00"
        # A rule the API refuses: its message next to the repeat field; nothing changed.
        page.select_option("#mf-repeat", "rule")
        page.fill("#mf-rule", "FREQ=MINUTELY")
        page.click("#reminder-form button[type=submit]")
        assert "FREQ=MINUTELY is not allowed" in error_next_to(page, "schedule.rrule")
        assert api(server, f"/reminders/{rid}").json()["schedule"]["rrule"] is None
        # Weekly on Monday and Wednesday at 10:00 and 16:00.
        page.select_option("#mf-repeat", "weekly")
        page.check("#mf-days input[value=MO]")
        page.check("#mf-days input[value=WE]")
        page.click("#mf-time-add")
        page.fill("#mf-times li:nth-child(2) input", "16:00")
        assert page.text_content("#mf-summary") == "every Mo, We at 10:00 and 16:00, from 2027-01-04"
        axe_clean(page, "the reminder form, weekly")
        for width, height in ((1366, 768), (390, 844)):
            page.set_viewport_size({"width": width, "height": height})
            page.locator("#reminder-form").scroll_into_view_if_needed()
            assert page.evaluate("document.documentElement.scrollWidth") <= width
            page.screenshot(path=str(_screens() / f"forms-reminder-weekly-{width}.png"))
        page.click("#reminder-form button[type=submit]")
        wait_for(page, server, "document.getElementById('reminder-form').hidden")
        schedule = api(server, f"/reminders/{rid}").json()["schedule"]
        assert schedule["rrule"] == "FREQ=WEEKLY;BYDAY=MO,WE;BYHOUR=10,16;BYMINUTE=0", schedule
        # Opened again, the picker shows what it built.
        page.click(f"{row} button:text('Edit')")
        assert page.input_value("#mf-repeat") == "weekly"
        assert page.locator("#mf-times input").evaluate_all("(l) => l.map((i) => i.value)") == ["10:00", "16:00"]
        page.click("#reminder-cancel")
        # Remove asks once, then removes.
        page.click(f"{row} button:text('Remove')")
        assert page.text_content(f"{row} button.quiet") == "Really remove?"
        assert api(server, f"/reminders/{rid}").status_code == 200
        page.click(f"{row} button.quiet")
        wait_for(page, server, f"document.querySelector(\"{row}\") === null")
        assert api(server, f"/reminders/{rid}").status_code == 404


def test_the_reminder_form_previews_the_coming_doses_across_the_dst_change(browser, server: str) -> None:
    r = httpx.put(f"{server}/api/v1/locations/Lounge", headers=OPERATOR, json={"x": 3.0, "y": 3.2, "theta": 0.0})
    assert r.status_code == 200, r.text
    r = httpx.post(f"{server}/api/v1/residents", headers=OPERATOR,
                   json={"id": "greta", "name": "Greta Berg", "room": "Lounge", "timezone": "Europe/Berlin"})
    assert r.status_code == 201, r.text
    with open_page(browser, timezone_id="UTC") as page:
        login(page, server)
        page.select_option("#reminder-resident", "greta")
        page.click("#reminder-add")
        page.fill("#mf-title", "Ramipril")
        page.fill("#mf-date", "2027-03-26")
        page.fill("#mf-times input", "08:00")
        page.select_option("#mf-repeat", "daily")
        page.click("#mf-preview")
        page.wait_for_selector("#mf-preview-list li")
        shown = page.locator("#mf-preview-list li").evaluate_all("(l) => l.map((i) => i.textContent)")
        # 08:00 on Greta's wall clock every day, the offset changing with summer time on Sunday 28 March
        assert shown[:4] == ["Fr 26.03. 08:00 (UTC+01:00)", "Sa 27.03. 08:00 (UTC+01:00)",
                             "Su 28.03. 08:00 (UTC+02:00)", "Mo 29.03. 08:00 (UTC+02:00)"], shown
        assert api(server, "/reminders?resident=greta").json() == []  # a preview saves nothing
        page.locator("#reminder-form").screenshot(path=str(_screens() / "forms-reminder-preview.png"))
        # a rule that can never fire: the API says so next to its field
        page.select_option("#mf-repeat", "rule")
        page.fill("#mf-rule", "FREQ=YEARLY;BYMONTH=2;BYMONTHDAY=30")
        page.click("#mf-preview")
        assert "never fires" in error_next_to(page, "schedule.rrule")
        axe_clean(page, "the reminder form with a preview and an error")
        page.click("#reminder-cancel")


def test_resident_edit_and_remove_and_an_ics_import(browser, server: str) -> None:
    _resident(server, "carla", "Carla Braun")
    with open_page(browser, timezone_id="UTC") as page:
        login(page, server)
        row = "#resident-rows li[data-id='carla']"
        page.wait_for_selector(row)
        page.click(f"{row} button:text('Edit')")
        assert page.input_value("#rf-name") == "Carla Braun" and page.is_disabled("#rf-id")
        page.fill("#rf-name", "Carla Braun-Vogel")
        page.click("#rf-contact-add")
        page.set_viewport_size({"width": 390, "height": 844})
        page.locator("#resident-form").scroll_into_view_if_needed()
        assert page.evaluate("document.documentElement.scrollWidth") <= 390
        page.screenshot(path=str(_screens() / "forms-resident-edit-390.png"))
        page.set_viewport_size({"width": 1366, "height": 768})
        page.fill("[data-field='contacts.0.name']", "Ole Braun")
        page.select_option("#rf-language", "en")
        page.click("#resident-form button[type=submit]")
        wait_for(page, server, f"document.querySelector(\"{row} .row-name\").textContent === 'Carla Braun-Vogel'")
        carla = api(server, "/residents/carla").json()
        assert carla["name"] == "Carla Braun-Vogel" and carla["language"] == "en" and carla["room"] == "Lounge"
        assert [c["name"] for c in carla["contacts"]] == ["Ole Braun"]
        # The .ics file goes to the import endpoint for the chosen resident.
        page.select_option("#reminder-resident", "carla")
        page.set_input_files("#ics-file", files=[{"name": "physio.ics", "mimeType": "text/calendar", "buffer": ICS}])
        page.fill("#ics-lead", "30")
        page.click("#ics-form button[type=submit]")
        wait_for(page, server, "document.getElementById('ics-state').textContent.includes('1 new')")
        [imported] = api(server, "/reminders?resident=carla").json()
        assert imported["title"] == "Physiotherapy" and imported["kind"] == "appointment"
        assert imported["schedule"]["start"].startswith("2027-01-15T09:30"), imported["schedule"]
        page.wait_for_selector(f"#reminder-rows li[data-id='{imported['id']}']")
        # A file that is not a calendar: the API's message next to the file field.
        page.set_input_files("#ics-file", files=[{"name": "x.ics", "mimeType": "text/calendar", "buffer": b"hello"}])
        page.click("#ics-form button[type=submit]")
        assert error_next_to(page, "calendar")
        # Remove: two clicks.
        page.click(f"{row} button.quiet")
        page.click(f"{row} button.quiet")
        wait_for(page, server, f"document.querySelector(\"{row}\") === null")
        assert all(r["id"] != "carla" for r in api(server, "/residents").json())


def test_the_forms_speak_german_with_lang_de(browser, server: str) -> None:
    with open_page(browser) as page:
        page.goto(f"{server}/dashboard/?lang=de#token={TOKENS['operator']}")
        wait_for(page, server, "!document.getElementById('residents-card').hidden")
        assert page.text_content("#residents-title") == "Bewohner"
        assert page.text_content("#resident-add") == "Bewohner aufnehmen"
        assert page.text_content("#place-pick") == "Auf der Karte setzen…"
        assert page.get_attribute("#place-name", "placeholder") == "z. B. Zimmer 12"
        assert page.locator("#mf-days label").all_text_contents()[1].strip() == "Di"
        page.set_viewport_size({"width": 1366, "height": 768})
        page.click("#resident-add")
        page.fill("#rf-timezone", "Mars/Olympus")
        page.click("#resident-form button[type=submit]")
        assert "unknown IANA time zone" in error_next_to(page, "timezone")
        page.locator("#resident-form").scroll_into_view_if_needed()
        page.screenshot(path=str(_screens() / "forms-resident-de-1366.png"))
        axe_clean(page, "the German resident form with errors")


def test_the_forms_are_not_shown_to_a_tablet(browser, server: str) -> None:
    _resident(server, "dora", "Dora Klein")
    with open_page(browser) as page:
        page.goto(f"{server}/dashboard/#token={TOKENS['tablet']}")
        wait_for(page, server, "document.getElementById('role').textContent === 'tablet'")
        wait_for(page, server, "document.querySelectorAll('#resident-list tr').length > 0")
        for card in ("#residents-card", "#reminders-card", "#places-card"):
            assert page.locator(card).count() == 1 and page.is_hidden(card), card


def _resident(server: str, rid: str, name: str) -> None:
    r = httpx.put(f"{server}/api/v1/locations/Lounge", headers=OPERATOR, json={"x": 3.0, "y": 3.2, "theta": 0.0})
    assert r.status_code == 200, r.text
    r = httpx.post(f"{server}/api/v1/residents", headers=OPERATOR,
                   json={"id": rid, "name": name, "room": "Lounge", "timezone": "UTC"})
    assert r.status_code == 201, r.text


def _screens() -> Path:
    SCREENS.mkdir(parents=True, exist_ok=True)
    return SCREENS
