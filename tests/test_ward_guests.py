"""The ward view's Guest links card (the dashboard's component) in headless Chromium against the real daemon: a
nurse on the ward makes a link for a resident's contact, sees it with its QR code, revokes it (its token then gets
401); in German and English, no horizontal overflow at 1366×768 and 390×844 with the form open, axe clean."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from browserharness import OPERATOR, browser, open_page  # noqa: F401 - fixtures
from conftest import TOKENS, write_sim_config
from daemon import Daemon
from test_ward import _axe_clean, _no_overflow

SCREENS = Path(__file__).resolve().parent.parent / "var" / "screenshots"


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    daemon = Daemon(write_sim_config(tmp_path_factory.mktemp("ward-guests")))
    try:
        yield daemon.base
    finally:
        daemon.stop()


def _setup(server: str) -> None:
    r = httpx.put(f"{server}/api/v1/locations/Lounge", headers=OPERATOR,
                  json={"x": 3.0, "y": 3.2, "theta": 0.0, "labels": {"de": "Aufenthaltsraum", "en": "Lounge"}})
    assert r.status_code == 200, r.text
    r = httpx.post(f"{server}/api/v1/residents", headers=OPERATOR, timeout=5.0, json={
        "id": "anna", "name": "Anna Schmidt", "room": "Lounge", "timezone": "Europe/Berlin",
        "contacts": [{"name": "Maria Schmidt", "relation": "daughter"}]})
    assert r.status_code in (201, 409), r.text


def test_a_nurse_on_the_ward_makes_shows_and_revokes_a_guest_link_for_a_contact(
    browser, server: str  # noqa: F811
) -> None:
    _setup(server)
    SCREENS.mkdir(parents=True, exist_ok=True)
    with open_page(browser, timezone_id="Europe/Berlin") as page:
        page.set_viewport_size({"width": 1366, "height": 768})
        page.goto(f"{server}/ward/?lang=en#token={TOKENS['operator']}")
        page.locator("#guests-card:not([hidden]) #guest-add:not([disabled])").wait_for()
        assert page.text_content("#guests-title") == "Guest links (video calls)"
        page.click("#guest-add")
        page.select_option("#gf-contact", "Maria Schmidt")
        assert page.input_value("#gf-name") == "Maria Schmidt"
        page.locator("#gf-places label", has_text="Lounge").locator("input").check()
        _no_overflow(page)
        _axe_clean(page, "ward with the guest-link form open")
        page.locator("#guests-card").screenshot(path=str(SCREENS / "ward-guests-form-1366.png"))
        page.click("#guest-form button[type=submit]")
        page.locator("#guest-made:not([hidden])").wait_for()
        url = page.input_value("#guest-url")
        assert "/call/#token=" in url and page.get_attribute("#guest-qr", "src").startswith("data:image/svg+xml")
        assert page.evaluate("document.getElementById('guest-qr').naturalWidth") > 100
        _no_overflow(page)
        _axe_clean(page, "ward with a new guest link")
        page.locator("#guests-card").screenshot(path=str(SCREENS / "ward-guests-made-1366.png"))

        link = httpx.get(f"{server}/api/v1/guests?resident_id=anna", headers=OPERATOR, timeout=5.0).json()[0]
        assert link["contact"] == "Maria Schmidt" and link["permissions"]["locations"] == ["Lounge"]
        token = url.split("#token=")[1]
        assert httpx.get(f"{server}/api/v1/guest", headers={"Authorization": f"Bearer {token}"}).status_code == 200
        page.set_viewport_size({"width": 390, "height": 844})
        page.wait_for_timeout(100)
        _no_overflow(page)
        page.screenshot(path=str(SCREENS / "ward-guests-390.png"), full_page=True)
        revoke = page.locator(f"#guest-rows li[data-id='{link['id']}'] button").nth(1)
        assert revoke.text_content() == "Revoke"
        revoke.click()
        assert revoke.text_content() == "Really remove?"
        revoke.click()
        page.locator("#guests-state", has_text="Revoked the link").wait_for()
        assert httpx.get(f"{server}/api/v1/guest", headers={"Authorization": f"Bearer {token}"}).status_code == 401
        page.locator(f"#guest-rows li[data-id='{link['id']}'] .row-meta", has_text="revoked").wait_for()


def test_the_ward_guest_card_speaks_german_and_is_for_nurses_only(browser, server: str) -> None:  # noqa: F811
    _setup(server)
    with open_page(browser, timezone_id="Europe/Berlin", locale="de-DE") as page:
        page.set_viewport_size({"width": 1366, "height": 768})
        page.goto(f"{server}/ward/#token={TOKENS['operator']}")  # German from the browser's language
        page.locator("#guests-card:not([hidden]) #guest-add:not([disabled])").wait_for()
        assert page.get_attribute("html", "lang") == "de"
        assert page.text_content("#guest-add") == "Gast-Link erstellen"
        page.click("#guest-add")
        assert page.locator("#gf-places label", has_text="Aufenthaltsraum").count() == 1  # the place's German name
        assert page.text_content("#guest-form button[type=submit]") == "Link erstellen"
        assert page.get_attribute("#gf-places", "aria-label") == "Orte, zu denen der Gast den Roboter schicken darf"
        _axe_clean(page, "German ward with the guest-link form open")
        page.locator("#guests-card").screenshot(path=str(SCREENS / "ward-guests-de.png"))
    with open_page(browser) as page:
        page.goto(f"{server}/ward/#token={TOKENS['tablet']}")
        page.locator("#attention-card").wait_for()
        page.wait_for_function("() => document.getElementById('who').dataset.role === 'tablet'")
        assert page.locator("#guests-card").is_hidden()
