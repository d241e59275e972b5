"""The ward view (/ward/) in headless Chromium against the real daemon: what needs attention first with the
resident's name, the room large, the place by name and the time in the resident's zone; one-click acknowledge;
today's reminders; no horizontal overflow at 1366×768 and 390×844 with the E-STOP in view; German; axe clean."""

from __future__ import annotations

from datetime import datetime
from pathlib import Path
from zoneinfo import ZoneInfo

import httpx
from axe_playwright_python.sync_playwright import Axe
from browserharness import OPERATOR, browser, fresh_server, open_page, server  # noqa: F401 - fixtures
from conftest import TOKENS

from mobika_server.staff import UserStore

SCREENS = Path(__file__).resolve().parent.parent / "var" / "screenshots"
AXE = Axe()
AXE_OPTIONS = {
    "resultTypes": ["violations"],
    "runOnly": {"type": "tag", "values": ["wcag2a", "wcag2aa", "wcag21a", "wcag21aa", "best-practice"]},
}
SENSOR = {"Authorization": f"Bearer {TOKENS['sensor']}"}
ZONE = "America/New_York"


def _post(server: str, path: str, body: dict, headers: dict = OPERATOR) -> dict:
    r = httpx.post(f"{server}/api/v1{path}", headers=headers, json=body, timeout=5.0)
    assert r.status_code in (200, 201), r.text
    return r.json()


def _setup(server: str) -> dict:
    for name, x, y in (("Room_2", 6.5, 7.3), ("Lounge", 3.0, 3.2)):
        r = httpx.put(f"{server}/api/v1/locations/{name}", headers=OPERATOR, json={"x": x, "y": y, "theta": 0.0})
        assert r.status_code == 200, r.text
    _post(server, "/residents", {"id": "bernd", "name": "Bernd Weber", "room": "Room_2", "timezone": ZONE})
    today = datetime.now(ZoneInfo(ZONE)).date().isoformat()
    _post(server, "/reminders", {"resident_id": "bernd", "kind": "medication", "title": "Heart pill",
                                 "schedule": {"start": f"{today}T23:59"}})
    _post(server, "/stop", {"reason": "ward test"})  # latched: the report alerts staff at once, the robot stays
    _post(server, "/emergencies", {"kind": "fall", "source": "fall_mat", "resident_id": "bernd",
                                    "place": {"x": 6.3, "y": 7.0}}, SENSOR)
    alerts = httpx.get(f"{server}/api/v1/alerts?state=open", headers=OPERATOR, timeout=5.0).json()
    assert alerts, "no alert raised"
    return alerts[0]


def _no_overflow(page) -> None:
    wide = page.evaluate("""() => [...document.querySelectorAll('body *:not(.skip-link)')].filter((e) => {
        const r = e.getBoundingClientRect(); return r.width > 0 && (r.right > innerWidth + 0.5 || r.left < -0.5);
    }).map((e) => e.id || e.className)""")
    assert not wide, f"elements outside the viewport: {wide}"
    assert page.evaluate("document.documentElement.scrollWidth <= innerWidth")
    page.evaluate("window.scrollTo(0, document.body.scrollHeight)")
    box = page.eval_on_selector("#estop", "b => { const r = b.getBoundingClientRect(); "
                                          "return [r.top, r.bottom, r.right]; }")
    size = page.viewport_size
    assert 0 <= box[0] and box[1] <= size["height"] and box[2] <= size["width"], f"E-STOP not in view: {box}"


def _axe_clean(page, what: str) -> None:
    results = AXE.run(page, options=AXE_OPTIONS)
    bad = [v for v in results.response["violations"] if v["impact"] in ("serious", "critical")]
    assert not bad, f"{what}:\n" + results.generate_report()


def test_the_ward_shows_the_alert_by_name_room_place_and_local_time_and_acknowledges_in_one_click(
    browser, server: str  # noqa: F811
) -> None:
    alert = _setup(server)
    SCREENS.mkdir(parents=True, exist_ok=True)
    assert httpx.get(server + "/", timeout=5.0).headers["location"] == "/ward/"
    with open_page(browser, timezone_id="UTC") as page:
        page.set_viewport_size({"width": 1366, "height": 768})
        page.goto(f"{server}/ward/#token={TOKENS['operator']}")
        item = page.locator(f"#attention-list li[data-alert-id='{alert['id']}']")
        item.wait_for()
        assert page.locator("#attention-list li").count() == 1  # the emergency and its alert are one item
        assert item.get_attribute("data-emergency-id")
        assert item.locator(".resident-name").text_content() == "Bernd Weber"
        assert item.locator(".room-number").text_content() == "Room 2"
        where = item.locator(".item-where").text_content()
        assert "Place: Room 2" in where and " m" not in where, where
        local = datetime.fromtimestamp(alert["created"], ZoneInfo(ZONE)).strftime("%H:%M")
        assert item.locator(".item-time").text_content() == f"at {local}"  # the resident's zone, not the browser's
        day = page.locator("#reminders-list article[data-resident='bernd']")
        assert "Heart pill" in day.text_content() and "23:59" in day.text_content()
        assert page.text_content("#robot-state").startswith("E-stop latched")
        _no_overflow(page)
        _axe_clean(page, "ward with an open alert")
        page.screenshot(path=str(SCREENS / "ward-open-alert-1366.png"), full_page=True)

        item.locator("button[data-action='ack']").click()
        page.locator(f"#acked-list li[data-alert-id='{alert['id']}'] .item-acked").wait_for()
        got = httpx.get(f"{server}/api/v1/alerts/{alert['id']}", headers=OPERATOR, timeout=5.0).json()
        assert got["state"] == "acknowledged", got
        assert page.locator("#acked-list li.item-acknowledged .item-acked").first.text_content().startswith(
            "Acknowledged by staff (device token)")  # a role token: no person to name
        _axe_clean(page, "ward with an acknowledged alert")

        page.set_viewport_size({"width": 390, "height": 844})
        page.wait_for_timeout(100)
        _no_overflow(page)
        page.screenshot(path=str(SCREENS / "ward-390.png"), full_page=True)
        assert page.get_attribute("#engineering", "href").startswith("/dashboard/")

    with open_page(browser, timezone_id="UTC") as page:
        page.goto(f"{server}/ward/?lang=de#token={TOKENS['operator']}")
        page.locator("#acked-list li").first.wait_for()
        assert page.text_content("#attention-title").startswith("Braucht Aufmerksamkeit")
        assert page.locator("#acked-list .room-label").first.text_content() == "Zimmer"
        assert page.get_attribute("html", "lang") == "de"
        _axe_clean(page, "ward in German")
        page.screenshot(path=str(SCREENS / "ward-de-1366.png"), full_page=True)
    _post(server, "/stop/release", {})


def test_a_nurse_signs_in_by_name_and_her_acknowledgement_names_her(
    browser, fresh_server: str, tmp_path  # noqa: F811
) -> None:
    UserStore(tmp_path / "data" / "users.json").add("maria", "Schwester Maria", "operator", "geheim-123")
    alert = _setup(fresh_server)
    with open_page(browser, timezone_id="UTC") as page:
        page.set_viewport_size({"width": 1366, "height": 768})
        page.goto(f"{fresh_server}/ward/")
        page.fill("#login-user", "maria")
        page.fill("#login-password", "wrong-password")
        page.click("#login-form button[type=submit]")
        page.wait_for_function("() => document.getElementById('login-error').textContent.includes('wrong user name')")
        page.screenshot(path=str(SCREENS / "ward-login-refused.png"))
        page.fill("#login-password", "geheim-123")
        page.click("#login-form button[type=submit]")
        item = page.locator(f"#attention-list li[data-alert-id='{alert['id']}']")
        item.wait_for()
        assert page.text_content("#who") == "Signed in: Schwester Maria"
        item.locator("button[data-action='ack']").click()
        page.locator(".item-acked").first.wait_for()
        assert page.text_content(".item-acked").startswith("Acknowledged by Schwester Maria at ")
        got = httpx.get(f"{fresh_server}/api/v1/alerts/{alert['id']}", headers=OPERATOR, timeout=5.0).json()
        assert got["acknowledged_by"] == "Schwester Maria"
        page.screenshot(path=str(SCREENS / "ward-acknowledged-by-name.png"), full_page=True)
        page.click("#logout")
        assert page.is_visible("#login") and page.evaluate("localStorage.getItem('mobika.token')") is None


def _login(server: str, username: str, password: str) -> dict:
    r = httpx.post(f"{server}/api/v1/auth/login", json={"username": username, "password": password}, timeout=5.0)
    assert r.status_code == 200, r.text
    return {"Authorization": f"Bearer {r.json()['token']}"}


def test_the_german_ward_speaks_german_counts_what_it_lists_and_names_the_nurse(
    browser, fresh_server: str, tmp_path  # noqa: F811
) -> None:
    UserStore(tmp_path / "data" / "users.json").add("maria", "Schwester Maria", "operator", "geheim-123")
    server = fresh_server
    for name, x, y, labels in (("Room_2", 6.5, 7.3, {"de": "Zimmer 2", "en": "Room 2"}),
                               ("Lounge", 3.0, 3.2, {"de": "Aufenthaltsraum", "en": "Lounge"})):
        r = httpx.put(f"{server}/api/v1/locations/{name}", headers=OPERATOR,
                      json={"x": x, "y": y, "theta": 0.0, "labels": labels})
        assert r.status_code == 200, r.text
    _post(server, "/residents", {"id": "bernd", "name": "Bernd Weber", "room": "Room_2", "timezone": ZONE})
    maria = _login(server, "maria", "geheim-123")
    today = datetime.now(ZoneInfo(ZONE)).date().isoformat()
    body = {"resident_id": "bernd", "kind": "medication", "title": "Herztablette",
            "schedule": {"start": f"{today}T23:59"}}
    rid = _post(server, "/reminders", body, maria)["id"]
    r = httpx.put(f"{server}/api/v1/reminders/{rid}", headers=maria, json={**body, "title": "Herztablette 5 mg"})
    assert r.status_code == 200 and r.json()["changed_by"] == "Schwester Maria", r.text
    _post(server, "/stop", {"reason": "Visite"}, maria)
    _post(server, "/emergencies", {"kind": "sensor", "source": "fall_mat", "resident_id": "bernd",
                                    "place": {"x": 3.3, "y": 3.0}}, SENSOR)
    with open_page(browser, timezone_id="UTC") as page:
        page.set_viewport_size({"width": 1366, "height": 768})
        page.goto(f"{server}/ward/?lang=de")
        page.fill("#login-user", "maria")
        page.fill("#login-password", "geheim-123")
        page.click("#login-form button[type=submit]")
        item = page.locator("#attention-list li").first
        item.wait_for()
        assert item.locator(".item-title").text_content() == "Sturz"
        said = item.locator(".item-message").text_content()
        assert said.startswith("Ein Sensor hat einen Sturz gemeldet (nächster Ort: Aufenthaltsraum)"), said
        assert "Der Roboter kann nicht hinfahren (der Not-Halt ist aktiv)." in said, said
        shown = page.text_content("main")
        for word in ("fall_mat", "Room_2", "sensor", "on_site", "confirm_no", "bernd"):
            assert word not in shown, (word, shown)
        assert item.locator(".room-number").text_content() == "Zimmer 2"
        assert page.text_content("#attention-count") == "1" and page.is_hidden("#acked-part")
        assert page.text_content("#robot-state").startswith("Not-Halt aktiv: Visite (von Schwester Maria) · Akku")
        day = page.locator("#reminders-list article[data-resident='bernd']")
        day.locator("summary").first.click()
        assert "abgesagt von Schwester Maria" in day.text_content(), day.text_content()
        page.screenshot(path=str(SCREENS / "ward-de-sensor-fall.png"), full_page=True)

        item.locator("button[data-action='ack']").click()
        page.locator("#acked-list li .item-acked").wait_for()
        assert page.text_content("#attention-count") == "0" and page.locator("#attention-list li").count() == 0
        assert page.text_content("#acked-count") == "1" and page.locator("#acked-list li").count() == 1
        assert page.text_content("#acked-title").startswith("Quittiert, noch nicht erledigt")
        assert page.text_content("#acked-list .item-acked").startswith("Quittiert von Schwester Maria um ")
        _no_overflow(page)
        _axe_clean(page, "German ward with an acknowledged, open alert")
        page.screenshot(path=str(SCREENS / "ward-de-acknowledged-open.png"), full_page=True)
    _post(server, "/stop/release", {})


def test_staff_sign_in_by_name_on_the_engineering_dashboard_and_log_out(
    browser, fresh_server: str, tmp_path  # noqa: F811
) -> None:
    UserStore(tmp_path / "data" / "users.json").add("maria", "Schwester Maria", "operator", "geheim-123")
    with open_page(browser) as page:
        page.goto(f"{fresh_server}/dashboard/?lang=de")
        assert page.text_content("#login-title") == "Anmelden"
        assert page.is_hidden("#session")  # signed out: no header with a role and Log out
        page.fill("#staff-user", "maria")
        page.fill("#staff-password", "falsch-falsch")
        page.click("#staff-form button[type=submit]")
        page.wait_for_function("() => document.getElementById('login-error').textContent.includes('wrong user name')")
        assert page.is_visible("#login")
        page.fill("#staff-password", "geheim-123")
        page.click("#staff-form button[type=submit]")
        page.wait_for_selector("#dashboard:not([hidden])")
        assert page.text_content("#who") == "Angemeldet: Schwester Maria" and page.text_content("#role") == "operator"
        assert page.is_visible("#session")
        token = page.evaluate("localStorage.getItem('mobika.token')")
        headers = {"Authorization": f"Bearer {token}"}
        me = httpx.get(f"{fresh_server}/api/v1/auth/whoami", headers=headers, timeout=5.0).json()
        assert me["session"] is True and me["name"] == "Schwester Maria"
        r = httpx.post(f"{fresh_server}/api/v1/stop", headers=headers, json={"reason": "dashboard"}, timeout=5.0)
        assert r.json()["by"] == "Schwester Maria (operator)"
        httpx.post(f"{fresh_server}/api/v1/stop/release", headers=headers, json={}, timeout=5.0)
        page.screenshot(path=str(SCREENS / "dashboard-staff-signed-in.png"))
        page.click("#logout")
        page.wait_for_selector("#login:not([hidden])")
        assert page.evaluate("localStorage.getItem('mobika.token')") is None
        assert page.is_hidden("#session") and page.text_content("#login-error") == "Sie haben sich abgemeldet."
        page.wait_for_function(f"""async () => (await fetch('/api/v1/auth/whoami',
            {{headers: {{Authorization: 'Bearer {token}'}}}})).status === 401""")  # the session is closed
        page.screenshot(path=str(SCREENS / "dashboard-signed-out.png"))
