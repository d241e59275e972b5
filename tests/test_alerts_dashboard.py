"""The dashboard's alerts card in a real headless Chromium against the real daemon: open alerts listed live, a
WebAudio beep when one escalates, acknowledge and resolve buttons for operators, read-only for the tablet."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import browserharness
import httpx
import pytest
from browserharness import open_page, wait_for
from conftest import TOKENS, write_sim_config
from daemon import Daemon

browser = browserharness.browser  # the module-scoped headless Chromium fixture
SCREENSHOT = Path(__file__).resolve().parent.parent / "var" / "screenshots" / "alerts.png"
SOUND_SCREENSHOT = SCREENSHOT.with_name("alerts-sound-blocked.png")
# the simulated battery starts at 30 %: with "critical" below 50 % the robot raises its own alert at start,
# and the ladder's second dashboard step (5 s) and its repeats (every 10 s) sound on the open page
ALERTS = """
[alerts]
battery_critical = 0.5
battery_clear = 0.6
repeat_interval = 10.0
ladder = [{after = 0, targets = ["dashboard"]}, {after = 5, targets = ["dashboard"]}]
"""


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    daemon = Daemon(write_sim_config(tmp_path_factory.mktemp("alerts-dashboard"), extra=ALERTS, sim_extra="battery_start = 0.3"))
    try:
        yield daemon.base
    finally:
        daemon.stop()


def _open_alerts(server: str) -> list[dict]:
    r = httpx.get(server + "/api/v1/alerts?state=open", headers={"Authorization": f"Bearer {TOKENS['operator']}"})
    assert r.status_code == 200, r.text
    return r.json()


# Headless Chromium plays audio without a gesture; desktop browsers do not. This gives the page the desktop policy:
# a real AudioContext held suspended until a trusted click or key on the page (Chrome's "user activation").
DESKTOP_AUDIO_POLICY = """
let gesture = false;  // a trusted click or key on this page, as the browser's user activation counts it
for (const type of ['pointerdown', 'keydown']) {
  window.addEventListener(type, (e) => { if (e.isTrusted) gesture = true; }, { capture: true });
}
const RealAudioContext = window.AudioContext;
window.AudioContext = class extends RealAudioContext {
  constructor(...args) {
    super(...args);
    const hold = () => { if (this.state === 'running' && !gesture) super.suspend(); };
    this.addEventListener('statechange', hold);
    super.suspend();
  }
  resume() {
    if (!gesture) return Promise.reject(new DOMException('no user gesture', 'NotAllowedError'));
    return super.resume();
  }
};
"""


def test_after_a_link_login_blocked_sound_shows_a_banner_and_blinks_the_title_until_a_click_enables_it(
    browser, server: str,
) -> None:
    with open_page(browser) as page:
        page.add_init_script(DESKTOP_AUDIO_POLICY)
        page.goto(f"{server}/dashboard/#token={TOKENS['operator']}")
        wait_for(page, server, "document.getElementById('role').textContent === 'operator'")
        wait_for(page, server, "document.querySelector('#alert-list li.alert-open') !== null")
        page.wait_for_selector("#sound-banner", state="visible")
        assert "click here to enable it" in page.text_content("#sound-banner")
        page.wait_for_function("() => document.title.includes('ALERT')", timeout=5_000)
        assert page.get_attribute("#alerts-card", "data-beeps") == "0"
        SOUND_SCREENSHOT.parent.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(SOUND_SCREENSHOT))
        page.click("#sound-banner")
        page.wait_for_selector("#sound-banner", state="hidden")
        page.wait_for_function("() => Number(document.getElementById('alerts-card').dataset.beeps) >= 1")
        page.wait_for_function("() => !document.title.includes('ALERT')", timeout=5_000)


def test_a_german_dashboard_shows_the_alert_in_german_with_the_technical_line_on_expand(browser, server: str) -> None:
    with open_page(browser) as page:
        page.goto(f"{server}/dashboard/?lang=de#token={TOKENS['operator']}")
        wait_for(page, server, "document.getElementById('role').textContent === 'operator'")
        wait_for(page, server, "document.querySelector('#alert-list li.alert-open') !== null")
        item = page.locator("#alert-list li.alert-open").first
        assert item.locator("strong").text_content() == "Akku kritisch"
        assert "Akku bei 30 % und lädt nicht" in item.locator(".alert-message").text_content()
        assert item.locator("button[data-action=ack]").text_content() == "Quittieren"
        item.locator(".alert-tech summary").click()
        assert item.locator(".alert-tech summary").text_content() == "Technische Angabe"
        assert "battery critical: 30 %" in item.locator(".alert-tech-text").text_content()
        SCREENSHOT.parent.mkdir(parents=True, exist_ok=True)
        page.locator("#alerts-card").screenshot(path=str(SCREENSHOT.with_name("alerts-de.png")))


def test_the_tablet_sees_alerts_without_buttons(browser, server: str) -> None:
    with open_page(browser) as page:
        page.goto(f"{server}/dashboard/#token={TOKENS['tablet']}")
        wait_for(page, server, "document.getElementById('role').textContent === 'tablet'")
        wait_for(page, server, "document.querySelector('#alert-list li.alert-open') !== null")
        assert page.locator("#alert-list button").count() == 0


def test_open_alert_is_shown_beeps_and_is_acknowledged_then_resolved(browser, server: str) -> None:
    with open_page(browser) as page:
        sockets: list[str] = []
        page.on("websocket", lambda ws: sockets.append(ws.url))
        page.goto(f"{server}/dashboard/#token={TOKENS['operator']}")
        wait_for(page, server, "document.getElementById('role').textContent === 'operator'")
        page.click("#alerts-title")  # a user gesture: browsers start WebAudio only after one
        wait_for(page, server, "document.querySelector('#alert-list li.alert-critical.alert-open') !== null")
        item = page.locator("#alert-list li.alert-open").first
        assert item.locator("strong").text_content() == "Battery critical"
        # the words staff read (the alert's texts), the engineers' message folded under "Technical detail"
        assert "Battery at 30 %, not charging" in item.locator(".alert-message").text_content()
        assert "battery critical: 30 %" in item.locator(".alert-tech-text").text_content()
        assert not item.locator(".alert-tech-text").is_visible()
        assert page.text_content("#alerts-count") == "1"
        page.wait_for_function("() => Number(document.getElementById('alerts-card').dataset.beeps) >= 1", timeout=25_000)
        assert page.evaluate("document.querySelector('#alert-list li') && true")
        SCREENSHOT.parent.mkdir(parents=True, exist_ok=True)
        page.locator("#alerts-card").screenshot(path=str(SCREENSHOT))
        alert_id = int(item.get_attribute("data-id"))
        item.locator("button[data-action=ack]").click()
        wait_for(page, server, f"document.querySelector('#alert-list li[data-id=\"{alert_id}\"].alert-acknowledged') !== null")
        assert page.text_content("#alerts-count") == "0"
        assert "Acknowledged by operator" in page.text_content(f"#alert-list li[data-id='{alert_id}'] .alert-meta")
        assert _open_alerts(server) == []
        page.locator(f"#alert-list li[data-id='{alert_id}'] button[data-action=resolve]").click()
        wait_for(page, server, f"document.querySelector('#alert-list li[data-id=\"{alert_id}\"]') === null")
        assert page.is_visible("#alerts-empty")
        assert len(sockets) == 1, sockets  # the alerts card follows its topic over the page's one WebSocket
