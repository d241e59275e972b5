"""The evidence of telepresence: two headless Chromium instances (the kiosk and a guest's /call/ page) with fake
camera and microphone connect over WebRTC (connectionState connected), decode video both ways, the guest's drive
commands (data channel → kiosk → daemon) move the simulated robot, the deadman stops it when the page stops
sending, the call's end releases the lease; a declined and a missed call arrive as such; a revoked link gets 401."""

from __future__ import annotations

import contextlib
import json
import math
import time
from collections.abc import Iterator

import browserharness
import httpx
import pytest
from browserharness import CHROMIUM, CHROMIUM_ARGS, open_page
from conftest import TOKENS, write_sim_config
from daemon import Daemon
from playwright import sync_api
from websockets.sync.client import connect

OPERATOR = {"Authorization": f"Bearer {TOKENS['operator']}"}
MEDIA_ARGS = ["--use-fake-device-for-media-stream", "--use-fake-ui-for-media-stream",
              "--allow-loopback-in-peer-connection"]
CONFIG = "[calls]\nring_timeout = 15.0\n[tablet]\nredeem_per_client = 50\n"
WAIT = 40_000  # [ms]


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    daemon = Daemon(write_sim_config(tmp_path_factory.mktemp("calls_browser"), extra=CONFIG))
    try:
        base = daemon.base
        r = httpx.put(f"{base}/api/v1/locations/anna_door", json={"x": 1.5, "y": 5.3, "theta": 0.0}, headers=OPERATOR)
        assert r.status_code == 200, r.text
        r = httpx.post(f"{base}/api/v1/residents", headers=OPERATOR,
                       json={"id": "anna", "name": "Anna Schmidt", "room": "anna_door", "language": "en"})
        assert r.status_code == 201, r.text
        yield base
    finally:
        daemon.stop()


@pytest.fixture(scope="module")
def browsers() -> Iterator[tuple[object, object]]:
    """Two Chromium processes: the robot's tablet and the guest's computer."""
    with sync_api.sync_playwright() as p:
        a = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS + MEDIA_ARGS)
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS + MEDIA_ARGS)
        try:
            yield a, b
        finally:
            a.close()
            b.close()


@pytest.fixture(autouse=True)
def no_call_left(server: str) -> Iterator[None]:
    """A test that failed with its call on hangs it up, so that the next one's call is not refused as a second."""
    yield
    for call in httpx.get(f"{server}/api/v1/calls", headers=OPERATOR).json():
        if call["state"] in ("ringing", "accepted", "connected", "reconnecting"):
            httpx.post(f"{server}/api/v1/calls/{call['id']}/hangup", headers=OPERATOR)


def _truth(base: str) -> dict:
    return httpx.get(f"{base}/api/v1/sim/truth", headers=OPERATOR, timeout=5).json()["robot"]


def _link(base: str) -> dict:
    r = httpx.post(f"{base}/api/v1/guests", headers=OPERATOR, json={
        "resident_id": "anna", "name": "Maria (daughter)", "valid_for": 3600.0, "single_use": False,
        "permissions": {"drive": True, "locations": ["anna_door"]},
    })
    assert r.status_code == 201, r.text
    return r.json()


def _kiosk_page(browser, base: str):
    code = httpx.post(f"{base}/api/v1/pairing/codes", json={"label": "robot"}, headers=OPERATOR).json()
    return code["url"]


def _console(*pages) -> None:
    """Keep each page's console lines (the pages' own warnings on signalling) for a failure's message."""
    for page in pages:
        page.console_lines = []
        page.on("console", lambda m, lines=page.console_lines: lines.append(f"{m.type}: {m.text}"))


@contextlib.contextmanager
def _call_pages(server: str, browsers: tuple[object, object]) -> Iterator[tuple[object, object, dict]]:
    """The kiosk on its home screen and a new guest link's page ready to call, their console lines kept."""
    kiosk_browser, guest_browser = browsers
    link = _link(server)
    with open_page(kiosk_browser, timezone_id="UTC") as kiosk, open_page(guest_browser) as guest:
        _console(kiosk, guest)
        kiosk.goto(_kiosk_page(kiosk_browser, server))
        kiosk.wait_for_selector("[data-screen=home] .clock")
        guest.goto(link["url"])
        guest.wait_for_selector("#start:not([hidden])")
        yield kiosk, guest, link


def _until_connected(server: str, guest, kiosk) -> None:
    """Wait for the guest's call to be connected; on a timeout fail with what both pages and the call log said."""
    try:
        guest.wait_for_function("() => window.mobikaCall.state === 'connected'", timeout=WAIT)
    except sync_api.TimeoutError as err:
        call = httpx.get(f"{server}/api/v1/calls", headers=OPERATOR).json()[0]
        raise AssertionError(f"not connected: transitions {call['transitions']}, guest console {guest.console_lines}, "
                             f"kiosk console {kiosk.console_lines}") from err


def _drive_until_moved(server: str, guest) -> tuple[float, dict]:
    """Hold the forward drive (every 100 ms, as the held button) until the robot moved 0.15 m or 25 s passed; the
    distance [m] and the status meanwhile."""
    start = _truth(server)
    guest.evaluate("() => { window.held = setInterval(() => window.mobikaCall.drive(0.25, 0), 100); }")
    moved, deadline = 0.0, time.monotonic() + 25
    while moved < 0.15 and time.monotonic() < deadline:
        time.sleep(0.25)
        now = _truth(server)
        moved = math.hypot(now["x"] - start["x"], now["y"] - start["y"])
    return moved, httpx.get(f"{server}/api/v1/status", headers=OPERATOR).json()


def test_kiosk_and_guest_connect_see_each_other_and_the_guest_drives_until_the_deadman(server, browsers):
    with _call_pages(server, browsers) as (kiosk, guest, link):
        assert guest.text_content("#who").startswith("You are Maria (daughter).")

        t0 = time.monotonic()
        guest.click("#call")
        kiosk.wait_for_selector("[data-screen=call_ringing]", timeout=WAIT)
        assert kiosk.text_content("#call-title") == "Maria (daughter) ruft Sie an"  # [tablet] language = de
        kiosk.click("[data-action=call_accept]")
        _until_connected(server, guest, kiosk)
        connected_after = time.monotonic() - t0
        for page, name in ((guest, "mobikaCall"), (kiosk, "mobikaKiosk")):
            page.wait_for_function(f"() => window.{name}.stats && window.{name}.stats.framesDecoded > 0",
                                   timeout=WAIT)
        states = kiosk.evaluate("() => [window.mobikaKiosk.state, document.body.dataset.call]")
        assert states == ["connected", "connected"]
        assert guest.is_visible("#drive") and guest.is_visible("[data-drive=forward]")

        moved, _ = _drive_until_moved(server, guest)
        via = guest.evaluate("() => window.mobikaCall.via")
        diag = httpx.get(f"{server}/api/v1/diagnostics", headers=OPERATOR).json()["components"]["calls"]
        guest.evaluate("() => clearInterval(window.held)")  # the page stops sending (frozen, closed, lost)
        time.sleep(1.5)
        rest = _truth(server)
        time.sleep(1.0)
        still = _truth(server)
        status = httpx.get(f"{server}/api/v1/status", headers=OPERATOR).json()

        guest.click("#hangup")
        kiosk.wait_for_selector("#call-layer", state="hidden", timeout=WAIT)
        after = httpx.get(f"{server}/api/v1/diagnostics", headers=OPERATOR).json()["components"]["calls"]
    print(f"time to connected: {connected_after:.2f} s")
    assert via == "datachannel" and diag["lease"]["holder"] == "guest" and diag["drive"] > 0, (via, diag)
    assert moved >= 0.15, status["mode"]
    assert math.hypot(still["x"] - rest["x"], still["y"] - rest["y"]) < 0.01
    assert status["command"] == {"linear": 0.0, "angular": 0.0}
    assert after["lease"] is None


def test_the_call_connects_and_drives_though_the_guests_socket_drops_as_it_is_answered_and_the_kiosks_then(
        server, browsers):
    """The guest's socket drops as the kiosk answers: the page misses 'accepted', its listen on the socket's return
    gets it and it joins. The kiosk's drops once connected: it joins again, else the drive commands it relays from the
    data channel are refused ("join call ... first") and the robot stays put."""
    with _call_pages(server, browsers) as (kiosk, guest, link):
        guest.click("#call")
        kiosk.wait_for_selector("[data-screen=call_ringing]", timeout=WAIT)
        guest.wait_for_function("() => window.mobikaCall.state === 'ringing'")
        guest.evaluate("() => window.mobikaCall.dropSocket()")  # the page opens a new one 2 s later
        kiosk.click("[data-action=call_accept]")
        kiosk.wait_for_function("() => window.mobikaKiosk.state === 'accepted'")
        assert guest.evaluate("() => window.mobikaCall.state") == "ringing"  # 'accepted' went to the closed socket
        _until_connected(server, guest, kiosk)

        before = _drive_count(server)
        kiosk.evaluate("() => window.mobikaKiosk.dropSocket()")
        moved, status = _drive_until_moved(server, guest)
        via = guest.evaluate("() => window.mobikaCall.via")
        guest.evaluate("() => clearInterval(window.held)")
        after = _drive_count(server)
        guest.click("#hangup")
        kiosk.wait_for_selector("#call-layer", state="hidden", timeout=WAIT)
    assert via == "datachannel" and after > before, (via, before, after)
    assert moved >= 0.15, status["mode"]


def _drive_count(server: str) -> int:
    """Drive commands the daemon took from calls."""
    return httpx.get(f"{server}/api/v1/diagnostics", headers=OPERATOR).json()["components"]["calls"]["drive"]


def test_a_declined_and_a_missed_call_reach_the_guest_and_a_revoked_link_is_refused(server, browsers):
    with _call_pages(server, browsers) as (kiosk, guest, link):
        guest.click("#call")
        kiosk.wait_for_selector("[data-screen=call_ringing]", timeout=WAIT)
        kiosk.click("[data-action=call_decline]")
        guest.wait_for_function("() => window.mobikaCall.state === 'declined'", timeout=WAIT)
        assert guest.text_content("#status") == "The call was declined. Please try again later."
        guest.click("#call")
        kiosk.wait_for_selector("[data-screen=call_ringing]", timeout=WAIT)
        guest.wait_for_function("() => window.mobikaCall.state === 'missed'", timeout=WAIT)  # ring_timeout 15 s
        kiosk.wait_for_selector("#call-layer", state="hidden", timeout=WAIT)
        assert guest.text_content("#status") == "Nobody answered. Please try again later."
        calls = httpx.get(f"{server}/api/v1/calls", headers=OPERATOR).json()
        assert [c["state"] for c in calls[:2]] == ["missed", "declined"]
        assert calls[1]["transitions"][-1]["by"].startswith("tablet")
        assert httpx.delete(f"{server}/api/v1/guests/{link['id']}", headers=OPERATOR).status_code == 200
        guest.reload()
        guest.wait_for_function("() => document.getElementById('status').textContent"
                                ".startsWith('This link does not work')")
    r = httpx.get(f"{server}/api/v1/guest", headers={"Authorization": f"Bearer {link['token']}"})
    assert r.status_code == 401  # the revoked token is gone from the token store: unknown, like any other


def test_look_through_the_robot_from_the_dashboard_is_announced_on_the_kiosk_and_shows_its_video(server, browsers):
    kiosk_browser, staff_browser = browsers
    with open_page(kiosk_browser, timezone_id="UTC") as kiosk, open_page(staff_browser) as dashboard:
        kiosk.goto(_kiosk_page(kiosk_browser, server))
        kiosk.wait_for_selector("[data-screen=home] .clock")
        browserharness.login(dashboard, server)
        dashboard.wait_for_selector("#lookin-start:not([disabled])")
        dashboard.click("#lookin-start")
        kiosk.wait_for_selector(".call-banner", timeout=WAIT)
        assert kiosk.text_content(".call-banner") == "Eine Pflegekraft schaut herein"
        dashboard.wait_for_function("() => window.mobikaLookIn.state === 'connected'", timeout=WAIT)
        dashboard.wait_for_function("() => window.mobikaLookIn.stats && window.mobikaLookIn.stats.framesDecoded > 0",
                                    timeout=WAIT)
        call = httpx.get(f"{server}/api/v1/calls", headers=OPERATOR).json()[0]
        dashboard.click("#lookin-hangup")
        kiosk.wait_for_selector("#call-layer", state="hidden", timeout=WAIT)
    assert call["kind"] == "look_in" and [e["by"] for e in call["transitions"][:2]] == ["operator", "auto-accept"]


def test_the_kiosks_call_screens_keep_the_rules_for_old_eyes_and_hands(server, browsers, tmp_path):
    from test_kiosk import check  # axe 0 serious, text >= 24 px, targets >= 64 px, no scrolling, both orientations

    kiosk_browser, _ = browsers
    with open_page(kiosk_browser, timezone_id="UTC") as kiosk:
        kiosk.tmp = tmp_path
        kiosk.goto(_kiosk_page(kiosk_browser, server))
        kiosk.wait_for_selector("[data-screen=home] .clock")
        call = httpx.post(f"{server}/api/v1/calls", headers=OPERATOR, json={"kind": "staff", "name": "Schwester Maria"})
        kiosk.wait_for_selector("[data-screen=call_ringing]", timeout=WAIT)
        check(kiosk, "call-ringing")
        kiosk.click("[data-action=call_accept]")
        kiosk.wait_for_selector("[data-screen=call_live]", timeout=WAIT)
        check(kiosk, "call-live")
        assert httpx.post(f"{server}/api/v1/calls/{call.json()['id']}/hangup", headers=OPERATOR).status_code == 200
        kiosk.wait_for_selector("#call-layer", state="hidden", timeout=WAIT)


# the tablet's camera broken: getUserMedia refuses video (as Chrome does with NotReadableError), audio still works
BROKEN_CAMERA = """(() => {
  const md = navigator.mediaDevices, original = md.getUserMedia.bind(md);
  md.getUserMedia = (c) => (c && c.video ? Promise.reject(new DOMException('camera busy', 'NotReadableError'))
                                        : original(c));
})();"""


def _staff_joins(server: str, call_id: str) -> bool:
    """Join the call as its staff party over the daemon's WebSocket; whether the kiosk has joined it too."""
    with connect(server.replace("http", "ws") + "/api/v1/ws", additional_headers=OPERATOR) as ws:
        ws.send(json.dumps({"op": "call", "kind": "join", "call": call_id}))
        while (msg := json.loads(ws.recv(timeout=10.0))).get("event") != "joined":
            pass
        return msg["peer"]


def test_a_kiosk_whose_camera_fails_joins_with_its_microphone_and_says_so_in_the_rules(server, browsers, tmp_path):
    from test_kiosk import check

    kiosk_browser, _ = browsers
    with open_page(kiosk_browser, timezone_id="UTC") as kiosk:
        kiosk.tmp = tmp_path
        kiosk.add_init_script(BROKEN_CAMERA)
        kiosk.goto(_kiosk_page(kiosk_browser, server))
        kiosk.wait_for_selector("[data-screen=home] .clock")
        call = httpx.post(f"{server}/api/v1/calls", headers=OPERATOR, json={"kind": "staff", "name": "Schwester Maria"})
        kiosk.wait_for_selector("[data-screen=call_ringing]", timeout=WAIT)
        kiosk.click("[data-action=call_accept]")
        # the live screen (and its .call-state) comes when the server has the call accepted, after the click's POST:
        # until then there is no element (a predicate that throws fails the wait at once)
        kiosk.wait_for_function("() => document.querySelector('.call-state')?.textContent"
                                ".startsWith('Die Kamera funktioniert nicht')", timeout=WAIT)
        assert kiosk.text_content(".call-state") == "Die Kamera funktioniert nicht: man kann Sie nicht sehen."
        check(kiosk, "call-live-no-camera")
        assert _staff_joins(server, call.json()["id"])  # the kiosk has joined: the call can connect
        assert httpx.post(f"{server}/api/v1/calls/{call.json()['id']}/hangup", headers=OPERATOR).status_code == 200
        kiosk.wait_for_selector("#call-layer", state="hidden", timeout=WAIT)
