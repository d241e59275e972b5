"""The kiosk when the link goes (headless Chromium, the real daemon): offline for 15 s it shows its stale state and
a Help that explains the nurse call, a reminder due meanwhile is never 'shown' but escalated as 'tablet offline',
'tablet offline' is raised and resolved; reloaded while the daemon is down it comes up from its service worker's
app shell and reconnects by itself when the daemon is back. Screenshots go to var/screenshots/."""

from __future__ import annotations

import shutil
import time
from collections.abc import Iterator
from datetime import UTC, datetime, timedelta
from pathlib import Path

import browserharness
import httpx
import pytest
from browserharness import open_page
from conftest import TOKENS, write_sim_config
from daemon import Daemon
from test_kiosk import check

browser = browserharness.browser
OPERATOR = {"Authorization": f"Bearer {TOKENS['operator']}"}
SHOTS = Path(__file__).resolve().parent.parent / "var" / "screenshots"
CONFIG = """
[websocket]
stale_after = 4.0
ping_interval = 1.5
[tablet]
offline_alert_after = 5
redeem_per_client = 50
"""
# [s] the kiosk's network is down at least this long: the alert (the server's heartbeat, [websocket] stale_after 4 s,
# then offline_alert_after), a reminder due 5 s later escalated, the kiosk's banner (its own heartbeat, 9 s) and Help,
# all while offline
OFFLINE = 15.0


def api(base: str, method: str, path: str, **kw) -> httpx.Response:
    return httpx.request(method, f"{base}/api/v1{path}", headers=OPERATOR, timeout=5.0, **kw)


def until(fn, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = fn()
        if value:
            return value
        time.sleep(0.25)
    pytest.fail(f"{what} did not happen within {timeout} s")


def setup(base: str) -> None:
    """Anna's room where the robot starts: a reminder for her is delivered where it stands."""
    r = api(base, "PUT", "/locations/anna_door", json={"x": 1.5, "y": 5.3, "theta": 0.0})
    assert r.status_code == 200, r.text
    r = api(base, "POST", "/residents", json={
        "id": "anna", "name": "Anna Schmidt", "room": "anna_door", "language": "en", "timezone": "UTC",
    })
    assert r.status_code == 201, r.text


def pair(page, base: str, label: str) -> None:
    page.set_viewport_size({"width": 1280, "height": 800})
    code = api(base, "POST", "/pairing/codes", json={"label": label}).json()
    page.goto(code["url"])
    page.wait_for_selector("[data-screen=home] .clock")


def shot(page, tmp: Path, name: str) -> None:
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(tmp / f"{name}.png"))
    shutil.copy(tmp / f"{name}.png", SHOTS / f"{name}.png")


def offline_alert(base: str) -> dict | None:
    alerts = api(base, "GET", "/alerts?kind=device_fault").json()
    return next((a for a in alerts if a["dedupe_key"] == "tablet_offline"), None)


def banner(page) -> dict:
    return page.evaluate("""() => ({shown: !document.getElementById('offline').hidden,
      text: document.getElementById('offline').textContent, stale: document.body.classList.contains('stale'),
      status: document.getElementById('home-status') && document.getElementById('home-status').textContent})""")


@pytest.fixture
def daemon(tmp_path: Path) -> Iterator[Daemon]:
    d = Daemon(write_sim_config(tmp_path, extra=CONFIG))
    try:
        setup(d.base)
        yield d
    finally:
        d.stop()


def test_a_kiosk_offline_for_15_s_shows_it_a_reminder_due_is_not_shown_and_tablet_offline_is_raised(
    browser, daemon: Daemon, tmp_path: Path
) -> None:
    base = daemon.base
    with open_page(browser, timezone_id="UTC") as page:
        pair(page, base, "robot 1")
        mine = until(lambda: [t for t in api(base, "GET", "/pairing/tablets").json() if t["online"]], 10, "online")
        assert mine[0]["label"] == "robot 1" and mine[0]["last_seen"]
        page.context.set_offline(True)
        went = time.monotonic()
        # the server notices first (its heartbeat, 4 s, then offline_alert_after): the reminder is due while the
        # kiosk shows its banner and Help
        alert = until(lambda: offline_alert(base), 25, "the tablet offline alert")
        assert alert["state"] == "open" and alert["message"].startswith("tablet offline"), alert
        assert until(lambda: not api(base, "GET", "/pairing/tablets").json()[0]["online"], 5, "offline in the list")
        start = (datetime.now(UTC) + timedelta(seconds=5)).strftime("%Y-%m-%dT%H:%M:%S")
        r = api(base, "POST", "/reminders", json={
            "resident_id": "anna", "kind": "medication", "title": "Ramipril 5 mg", "schedule": {"start": start},
        })
        assert r.status_code == 201, r.text
        page.wait_for_function("() => !document.getElementById('offline').hidden", timeout=12_000)
        seen = banner(page)
        assert seen["stale"] and "Keine Verbindung zum Roboter seit" in seen["text"], seen  # German: nobody is here
        assert seen["status"].startswith("Nicht aktuell"), seen
        shot(page, tmp_path, "kiosk-offline")
        page.tmp = tmp_path
        check(page, "home-offline")  # axe-core, no scrolling, type and targets, as every kiosk screen
        page.click("[data-action=help]")
        page.wait_for_function("() => document.body.dataset.screen === 'help_offline'")
        assert "Schwesternruf" in page.locator(".prompt-body").text_content()
        shot(page, tmp_path, "kiosk-offline-help")
        check(page, "help-offline")
        page.click("[data-action=home]")
        occs = lambda: api(base, "GET", "/reminders/occurrences?resident=anna").json()  # noqa: E731
        occ = until(lambda: next((o for o in occs() if o["state"] == "escalated"), None), 20, "the reminder escalated")
        time.sleep(max(0.0, OFFLINE - (time.monotonic() - went)))
        assert banner(page)["shown"]  # still offline after 15 s, never shown as live
        page.context.set_offline(False)
        page.wait_for_function("() => document.getElementById('offline').hidden", timeout=20_000)
        back = banner(page)
        assert not back["stale"] and not back["status"].startswith("Nicht aktuell"), back
        resolved = until(lambda: (a := offline_alert(base)) and a["state"] == "resolved" and a, 10, "resolved")
        assert resolved["id"] == alert["id"]
        page.wait_for_function("() => document.body.dataset.screen === 'home'")
        shot(page, tmp_path, "kiosk-recovered")
    final = api(base, "GET", f"/reminders/occurrences/{occ['id']}").json()
    states = [e["state"] for e in final["history"]]
    details = " | ".join(e["detail"] for e in final["history"])
    assert "shown" not in states and "tablet offline" in details and "no answer" not in details, final["history"]
    alert = api(base, "GET", f"/alerts/{final['alert_id']}").json()
    assert "tablet offline" in alert["message"], alert


def test_a_kiosk_reloaded_while_the_daemon_is_down_shows_its_shell_and_reconnects_when_it_is_back(
    browser, tmp_path: Path
) -> None:
    cfg = write_sim_config(tmp_path, extra=CONFIG + 'language = "en"\n')  # the English screens
    first = Daemon(cfg)
    port = first.port
    try:
        setup(first.base)
        with open_page(browser, timezone_id="UTC") as page:
            pair(page, first.base, "robot 2")
            page.wait_for_function("() => navigator.serviceWorker.controller !== null", timeout=10_000)
            first.stop()
            page.reload()
            page.wait_for_selector("[data-screen=home] .clock")  # the app shell, from the service worker's cache
            page.wait_for_function("() => !document.getElementById('offline').hidden", timeout=10_000)
            assert "No connection to the robot" in banner(page)["text"]
            assert page.locator("[data-action=help]").is_visible()
            actions = page.eval_on_selector_all("section[data-screen=home] button", "bs => bs.map((b) => b.dataset.action)")
            assert actions == ["help", "activities"]  # what the robot offers is not known yet: no dead buttons
            shot(page, tmp_path, "kiosk-reloaded-daemon-down")
            page.click("[data-action=help]")
            page.wait_for_function("() => document.body.dataset.screen === 'help_offline'")
            assert "nurse call" in page.locator(".prompt-body").text_content()
            page.click("[data-action=home]")
            second = Daemon(cfg, port=port)
            try:
                page.wait_for_function("() => document.getElementById('offline').hidden", timeout=25_000)
                tablets = until(lambda: [t for t in api(second.base, "GET", "/pairing/tablets").json() if t["online"]],
                                10, "the kiosk online again")
                assert tablets[0]["label"] == "robot 2"
                page.wait_for_function("() => document.getElementById('home-status').textContent.includes('%')")
                shot(page, tmp_path, "kiosk-reconnected")
            finally:
                second.stop()
    finally:
        if first.proc.poll() is None:
            first.stop()
