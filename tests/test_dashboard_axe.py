"""The dashboard in headless Chromium against the real daemon, with history on screen (an open and an acknowledged
alert, a resident with a reminder, a finished task): axe-core finds nothing serious or critical; a background tab
gets a system notification for a raised alert, and permission is asked once."""

from __future__ import annotations

from pathlib import Path

import httpx
from axe_playwright_python.sync_playwright import Axe
from browserharness import OPERATOR, browser, login, open_page, server, wait_for  # noqa: F401 - fixtures
from conftest import TOKENS

SCREENS = Path(__file__).resolve().parent.parent / "var" / "screenshots"
AXE = Axe()
AXE_OPTIONS = {
    "resultTypes": ["violations"],
    "runOnly": {"type": "tag", "values": ["wcag2a", "wcag2aa", "wcag21a", "wcag21aa", "best-practice"]},
}
SENSOR = {"Authorization": f"Bearer {TOKENS['sensor']}"}
# counts what the page asks of the Notification API, and lets the test hide the tab
NOTIFICATIONS = """(() => {
  window.__notes = []; window.__asked = 0; window.__hidden = false;
  Object.defineProperty(document, 'hidden', { get: () => window.__hidden });
  class FakeNotification { constructor(title, opts) { window.__notes.push({ title, body: opts.body }); } }
  FakeNotification.permission = 'default';
  FakeNotification.requestPermission = () => { window.__asked += 1; FakeNotification.permission = 'granted';
    return Promise.resolve('granted'); };
  window.Notification = FakeNotification;
})();"""


def _post(server: str, path: str, body: dict, headers: dict = OPERATOR) -> dict:
    r = httpx.post(f"{server}/api/v1{path}", headers=headers, json=body, timeout=5.0)
    assert r.status_code in (200, 201), r.text
    return r.json()


def _history(server: str) -> None:
    """A resident with a reminder, an acknowledged alert (Ida's fall) and an open one (a fall nobody is named for)."""
    r = httpx.put(f"{server}/api/v1/locations/Lounge", headers=OPERATOR, json={"x": 3.0, "y": 3.2, "theta": 0.0})
    assert r.status_code == 200, r.text
    for rid, name in (("ida", "Ida Roth"), ("max", "Max Roth")):
        _post(server, "/residents", {"id": rid, "name": name, "room": "Lounge", "timezone": "Europe/Berlin"})
    _post(server, "/reminders", {"resident_id": "ida", "kind": "drink", "title": "Tea",
                                 "schedule": {"start": "2027-01-04T15:00", "rrule": "FREQ=DAILY"}})
    _post(server, "/stop", {"reason": "axe test"})  # the robot stays: the test is about the page
    _post(server, "/emergencies", {"kind": "fall", "source": "fall_mat_1", "resident_id": "ida",
                                   "place": {"location": "Lounge"}}, SENSOR)
    first = httpx.get(f"{server}/api/v1/alerts?state=open", headers=OPERATOR, timeout=5.0).json()[0]
    _post(server, f"/alerts/{first['id']}/ack", {"by": "Schwester Maria"})
    _post(server, "/emergencies", {"kind": "fall", "source": "fall_mat_2", "place": {"x": 12.5, "y": 7.3}}, SENSOR)


def test_the_dashboard_with_history_has_no_serious_axe_finding_and_a_hidden_tab_is_notified(
    browser, server: str  # noqa: F811
) -> None:
    _history(server)
    SCREENS.mkdir(parents=True, exist_ok=True)
    with open_page(browser, timezone_id="UTC") as page:
        page.add_init_script(NOTIFICATIONS)
        page.set_viewport_size({"width": 1366, "height": 768})
        login(page, server)
        wait_for(page, server, "document.querySelectorAll('#alert-list li.alert-acknowledged').length >= 1")
        wait_for(page, server, "document.querySelectorAll('#alert-list li.alert-open').length >= 1")
        page.wait_for_timeout(500)  # the other cards' first answers
        results = AXE.run(page, options=AXE_OPTIONS)
        bad = [v for v in results.response["violations"] if v["impact"] in ("serious", "critical")]
        page.screenshot(path=str(SCREENS / "dashboard-history-1366.png"), full_page=True)
        assert not bad, results.generate_report()

        page.click("h1")  # the first click asks for permission, once
        page.click("h1")
        assert page.evaluate("window.__asked") == 1
        page.evaluate("window.__hidden = true")
        _post(server, "/emergencies", {"kind": "fall", "source": "bed_sensor_9", "resident_id": "max",
                                       "place": {"location": "Lounge"}}, SENSOR)
        page.wait_for_function("() => window.__notes.length > 0")
        note = page.evaluate("window.__notes[0]")
        # the words staff read (the alert's texts), not the engineers' line with the sensor's id
        assert note == {"title": "Fall", "body": "A sensor reported a fall (place: Lounge); the robot is on its way to "
                                                 "look."}, note
    with open_page(browser, timezone_id="UTC") as page:  # a new visit in the same browser profile is not asked again
        page.add_init_script(NOTIFICATIONS)
        page.add_init_script("localStorage.setItem('mobika.notify.asked', '1')")
        login(page, server)
        page.click("h1")
        assert page.evaluate("window.__asked") == 0
    _post(server, "/stop/release", {})
