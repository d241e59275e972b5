"""The dashboard's emergencies card in a real headless Chromium against the real daemon: a sensor's report listed
with its state and timeline, "Staff on site" and "Resolve" for operators, read-only for the tablet."""

from __future__ import annotations

from collections.abc import Iterator

import browserharness
import httpx
import pytest
from browserharness import open_page, wait_for
from conftest import TOKENS, write_sim_config
from daemon import Daemon

browser = browserharness.browser  # the module-scoped headless Chromium fixture


def _auth(role: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {TOKENS[role]}"}


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    daemon = Daemon(write_sim_config(tmp_path_factory.mktemp("emergencies-dashboard")))
    try:
        for name, pose in (("home", {"x": 1.0, "y": 5.3, "theta": 0.0}), ("room_2", {"x": 7.5, "y": 7.3, "theta": 1.57})):
            r = httpx.put(f"{daemon.base}/api/v1/locations/{name}", json=pose, headers=_auth("operator"))
            assert r.status_code == 200, r.text
        yield daemon.base
    finally:
        daemon.stop()


def test_an_emergency_is_listed_with_its_timeline_and_staff_mark_on_site_then_resolve(browser, server, tmp_path):
    body = {"kind": "sensor", "source": "fall_mat_2", "place": {"location": "room_2"}}
    r = httpx.post(f"{server}/api/v1/emergencies", json=body, headers=_auth("sensor"))
    assert r.status_code == 201, r.text
    eid = r.json()["id"]
    item = f"#emergency-list li[data-id='{eid}']"
    with open_page(browser) as page:
        page.goto(f"{server}/dashboard/#token={TOKENS['tablet']}")
        wait_for(page, server, f"document.querySelector(\"{item}\") !== null")
        assert page.locator(f"{item} button").count() == 0
    with open_page(browser) as page:
        page.goto(f"{server}/dashboard/#token={TOKENS['operator']}")
        wait_for(page, server, "document.getElementById('role').textContent === 'operator'")
        wait_for(page, server, f"document.querySelector(\"{item} .emergency-event-dispatched\") !== null")
        assert page.text_content("#emergencies-count") == "1"
        assert page.text_content(f"{item} strong") == "Sensor alarm"
        assert "room_2" in page.text_content(f"{item} .emergency-where")
        assert "fall_mat_2" in page.text_content(f"{item} .emergency-event-reported")
        wait_for(page, server, f"document.querySelector(\"{item} .emergency-event-alert\") !== null")
        alert = page.locator(f"{item} .emergency-event-alert .emergency-d")
        assert alert.text_content().startswith("Fall: A sensor reported a fall (place: room 2)"), alert.text_content()
        assert alert.get_attribute("title")  # the engineers' line
        shot = tmp_path / "emergencies.png"
        page.locator("#emergencies-card").screenshot(path=str(shot))
        assert shot.stat().st_size > 1000
        page.click(f"{item} button[data-action=on_site]")
        wait_for(page, server, f"document.querySelector(\"{item}.emergency-staff_on_site\") !== null")
        assert page.locator(f"{item} button[data-action=on_site]").count() == 0
        assert "operator" in page.text_content(f"{item} .emergency-event-staff_on_site")
        page.click(f"{item} button[data-action=resolve]")
        wait_for(page, server, f"document.querySelector(\"{item}.emergency-closed.emergency-resolved\") !== null")
        assert page.text_content("#emergencies-count") == "0"
        assert page.locator(f"{item} button").count() == 0
        page.locator("#emergencies-card").screenshot(path=str(tmp_path / "emergencies-resolved.png"))
    with open_page(browser) as page:
        page.goto(f"{server}/dashboard/?lang=de#token={TOKENS['operator']}")
        wait_for(page, server, f"document.querySelector(\"{item} .emergency-event-alert\") !== null")
        alert = page.text_content(f"{item} .emergency-event-alert .emergency-d")
        assert alert.startswith("Sturz: Ein Sensor hat einen Sturz gemeldet (Ort: room 2)"), alert
        page.locator("#emergencies-card").screenshot(path=str(tmp_path / "emergencies-de.png"))
    e = httpx.get(f"{server}/api/v1/emergencies/{eid}", headers=_auth("operator")).json()
    assert e["state"] == "resolved" and [x["event"] for x in e["timeline"]][:2] == ["reported", "dispatched"]
    print(f"screenshots: {shot}, {tmp_path / 'emergencies-resolved.png'}, {tmp_path / 'emergencies-de.png'}")
