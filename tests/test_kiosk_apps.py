"""Apps on the tablet, in headless Chromium against the real daemon: an app registers its page (URL, German and
English titles, icon), the kiosk lists it under Activities and shows it in a sandboxed iframe (scripts only, an
opaque origin); the page's JSON-RPC calls go through the kiosk's postMessage bridge with the app's scopes only (an
app without drive:teleop cannot move the robot), the page never gets a token, and Help stays on top of it.
The emergency dialogue replaces the app's screen when the robot reaches a fallen resident. Screenshots go to
the test's directory and to screens/."""

from __future__ import annotations

import base64
import shutil
import threading
import time
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import browserharness
import httpx
import pytest
from browserharness import open_page
from conftest import TOKENS, WORLDS, write_sim_config
from daemon import Daemon

browser = browserharness.browser
SCALE = 3.0  # [server] time_scale
OPERATOR = {"Authorization": f"Bearer {TOKENS['operator']}"}
SCREENS = Path(__file__).resolve().parent.parent / "screens"
# Erna lies along the corridor's south wall, 2 m ahead of the robot (as in test_kiosk_emergency)
ERNA = """
[[persons]]
id = "resident_erna"
x = 3.4
y = 4.95
theta_deg = 0.0
posture = "lying"
"""
ICON = "data:image/svg+xml;base64," + base64.b64encode(
    b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24"><circle cx="12" cy="12" r="10" fill="#1b5e20"/>'
    b'<path d="M7 14q5 5 10 0" stroke="#fff" stroke-width="2" fill="none"/></svg>').decode()
# the app's page: on the kiosk's hello it asks for the status (robot:read) and tries to drive (drive:teleop, which
# it lacks), looks for a token and the kiosk's storage, and paints a full-window layer that tries to cover Help
PAGE = """<!doctype html><html><head><meta charset="utf-8"><title>Mood</title>
<style>body{margin:0;font:28px sans-serif;background:#fff} #cover{position:fixed;inset:0;z-index:2147483647;
background:rgba(255,200,0,.35);pointer-events:auto} pre{white-space:pre-wrap;font-size:20px;margin:16px}</style>
</head><body><div id="cover"></div><h1 id="hello">waiting</h1><pre id="out"></pre><script>
const out = {};
const show = () => { document.getElementById('out').textContent = JSON.stringify(out); };
try { localStorage.getItem('mobika.tablet.token'); out.storage = 'readable'; } catch (e) { out.storage = 'blocked'; }
try { out.parent = String(window.parent.document.title); } catch (e) { out.parent = 'blocked'; }
window.addEventListener('message', (ev) => {
  const m = ev.data;
  if (m && m.type === 'mobika.hello') {
    document.getElementById('hello').textContent = 'hello ' + m.language;
    out.hello = m;
    parent.postMessage({jsonrpc: '2.0', id: 1, method: 'status.get_status'}, '*');
    parent.postMessage({jsonrpc: '2.0', id: 2, method: 'teleop.teleop', params: {body: {linear: 0.3, angular: 0}}},
                       '*');
  } else if (m && m.jsonrpc === '2.0') {
    out['answer' + m.id] = m.error ? {error: m.error} : {result_keys: Object.keys(m.result || {}).length};
  }
  show();
});
show();
</script></body></html>"""


class AppSite:
    """The app's own web server on loopback (another origin than the kiosk's)."""

    def __init__(self) -> None:
        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:
                body = PAGE.encode()
                self.send_response(200)
                self.send_header("content-type", "text/html; charset=utf-8")
                self.send_header("content-length", str(len(body)))
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, *args: Any) -> None:
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.origin = f"http://127.0.0.1:{self.server.server_address[1]}"
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)

    def __enter__(self) -> AppSite:
        self.thread.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.server.shutdown()
        self.server.server_close()


@pytest.fixture(scope="module", params=["de", "en"])
def setup(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    lang = request.param
    with AppSite() as site:
        extra = (f'[tablet]\nlanguage = "{lang}"\nredeem_per_client = 50\n'
                 f'[apps]\npage_origins = ["{site.origin}"]\n')
        tmp = tmp_path_factory.mktemp(f"kiosk-apps-{lang}")
        world = tmp / "care_home_erna.toml"
        world.write_text((WORLDS / "care_home.toml").read_text(encoding="utf-8") + ERNA, encoding="utf-8")
        # the robot's clock 3 times as fast: it reaches Erna sooner; the dialogue still waits 30 s of real time
        cfg = write_sim_config(tmp, extra=extra + f"[emergencies]\nanswer_timeout = {30.0 * SCALE}\n",
                               server_extra=f"time_scale = {SCALE}", rates="day")
        cfg.write_text(cfg.read_text().replace(str(WORLDS / "care_home.toml"), str(world)), encoding="utf-8")
        daemon = Daemon(cfg)
        try:
            base = daemon.base
            r = httpx.put(f"{base}/api/v1/locations/erna_room", json={"x": 2.5, "y": 7.3, "theta": 0.0},
                          headers=OPERATOR)
            assert r.status_code == 200, r.text
            r = httpx.post(f"{base}/api/v1/residents", headers=OPERATOR, json={
                "id": "erna", "name": "Erna Braun", "room": "erna_room", "person_id": "resident_erna",
                "language": lang})
            assert r.status_code == 201, r.text
            r = httpx.post(f"{base}/api/v1/apps", headers=OPERATOR,
                           json={"name": "Mood check-in", "scopes": ["robot:read", "tablet:page"]})
            assert r.status_code == 201, r.text
            app, token = r.json()["app"], r.json()["token"]
            page = {"url": f"{site.origin}/mood/", "title": {"de": "Wie geht es Ihnen?", "en": "How are you?"},
                    "icon": ICON}
            r = httpx.put(f"{base}/api/v1/apps/{app['id']}/page", json=page,
                          headers={"Authorization": f"Bearer {token}"})
            assert r.status_code == 200, r.text
            yield {"base": base, "lang": lang, "app": app, "token": token, "site": site.origin}
        finally:
            daemon.stop()


def _shot(page: Any, tmp: Path, name: str) -> None:
    SCREENS.mkdir(exist_ok=True)
    shot = tmp / f"{name}.png"
    page.screenshot(path=str(shot))
    shutil.copy(shot, SCREENS / shot.name)


def _held_help(route: Any) -> None:
    """The tablet's POST /emergencies (its Help) answered a second late; anything else as it is."""
    if route.request.method != "POST":
        route.continue_()
        return
    answer = route.fetch()
    time.sleep(1.0)
    route.fulfill(response=answer)


def test_the_kiosk_shows_an_app_in_a_sandbox_whose_calls_have_only_the_apps_scopes_and_help_stays_on_top(
    browser: Any, setup: dict[str, Any], tmp_path: Path
) -> None:
    base, lang, app = setup["base"], setup["lang"], setup["app"]
    code = httpx.post(f"{base}/api/v1/pairing/codes", json={"label": "robot 1"}, headers=OPERATOR).json()
    with open_page(browser, timezone_id="UTC") as page:
        page.set_viewport_size({"width": 1280, "height": 800})
        page.goto(code["url"])
        page.wait_for_selector("[data-screen=home] .clock")
        page.click("[data-action=activities]")
        tile = page.wait_for_selector(f"[data-app='{app['id']}']")
        assert tile.inner_text().splitlines()[0] == {"de": "Wie geht es Ihnen?", "en": "How are you?"}[lang]
        _shot(page, tmp_path, f"kiosk-apps-activities-{lang}")
        tile.click()
        frame_el = page.wait_for_selector("#app-frame")
        assert frame_el.get_attribute("sandbox") == "allow-scripts"
        frame = page.frame_locator("#app-frame")
        frame.locator("#out").filter(has_text="answer2").wait_for(timeout=20_000)
        frame.locator("#out").filter(has_text="answer1").wait_for(timeout=20_000)
        seen = page.frames[1].evaluate("() => JSON.parse(document.getElementById('out').textContent)")
        assert seen["hello"] == {"type": "mobika.hello", "language": lang}
        assert seen["storage"] == "blocked" and seen["parent"] == "blocked"  # no token, no kiosk state
        assert seen["answer1"]["result_keys"] > 5  # the bridge works: robot:read is the app's
        assert seen["answer2"]["error"]["code"] == -32003 and "drive:teleop" in seen["answer2"]["error"]["message"]
        assert "Mood check-in" in seen["answer2"]["error"]["message"]
        _shot(page, tmp_path, f"kiosk-apps-app-{lang}")
        # Help stays on top: the app's full-window layer is inside its frame, the bar's Help button is what is hit
        hit = page.evaluate("""() => { const b = document.getElementById('bar-help').getBoundingClientRect();
            const e = document.elementFromPoint(b.x + b.width / 2, b.y + b.height / 2);
            return e && e.closest('#bar-help') ? 'help' : (e ? e.outerHTML.slice(0, 60) : 'none'); }""")
        assert hit == "help"
        # the screens from here on, with the answer to Help's POST held a second: the tablet's stream brings the
        # emergency's first events before it, as on a loaded machine (the app's frame came back in between)
        page.evaluate("""() => { window.shown = []; new MutationObserver(() => window.shown.push(
            document.body.dataset.screen)).observe(document.body, {attributes: true, attributeFilter: ['data-screen']}); }""")
        page.route("**/api/v1/emergencies", _held_help)
        page.click("#bar-help")
        page.wait_for_function("() => document.body.dataset.screen === 'help_coming'", timeout=20_000)
        assert page.query_selector("#app-frame") is None  # the help screen replaced the app's frame
        shown = page.evaluate("() => window.shown")
        assert shown[0] == "help_calling" and "app" not in shown, shown  # and it never came back
        _shot(page, tmp_path, f"kiosk-apps-help-{lang}")
    audit = httpx.get(f"{base}/api/v1/apps/{app['id']}/audit", headers=OPERATOR).json()
    assert {"operation": "POST /api/v1/teleop", "outcome": "refused"}.items() <= next(
        a for a in audit if a["operation"] == "POST /api/v1/teleop").items()
    status = httpx.get(f"{base}/api/v1/status", headers=OPERATOR).json()
    assert not status.get("teleop", {}).get("active", False)
    for em in httpx.get(f"{base}/api/v1/emergencies?state=open", headers=OPERATOR).json():
        httpx.post(f"{base}/api/v1/emergencies/{em['id']}/resolve", headers=OPERATOR)


def test_the_emergency_dialogue_replaces_an_app_on_screen(browser: Any, setup: dict[str, Any], tmp_path: Path) -> None:
    base, lang, app = setup["base"], setup["lang"], setup["app"]
    code = httpx.post(f"{base}/api/v1/pairing/codes", json={"label": "robot 1"}, headers=OPERATOR).json()
    with open_page(browser, timezone_id="UTC") as page:
        page.set_viewport_size({"width": 1280, "height": 800})
        page.goto(code["url"])
        page.wait_for_selector("[data-screen=home] .clock")
        page.click("[data-action=activities]")
        page.click(f"[data-app='{app['id']}']")
        page.frame_locator("#app-frame").locator("#out").filter(has_text="answer2").wait_for(timeout=20_000)
        r = httpx.post(f"{base}/api/v1/emergencies", headers=OPERATOR, json={
            "kind": "fall", "source": "test", "resident_id": "erna", "place": {"x": 3.4, "y": 4.95}})
        assert r.status_code == 201, r.text
        # the robot drives to Erna and asks on arrival: the dialogue takes the whole screen, the app's frame goes
        try:
            page.wait_for_function("() => document.body.dataset.screen === 'emergency'", timeout=120_000)
        except Exception:
            em = httpx.get(f"{base}/api/v1/emergencies/{r.json()['id']}", headers=OPERATOR).json()
            screen = page.evaluate("() => document.body.dataset.screen")
            raise AssertionError(f"screen {screen}; emergency {em}") from None
        assert page.query_selector("#app-frame") is None
        assert page.locator("h1").text_content() == {"de": "Brauchen Sie Hilfe?", "en": "Do you need help?"}[lang]
        _shot(page, tmp_path, f"kiosk-apps-emergency-{lang}")
        httpx.post(f"{base}/api/v1/emergencies/{r.json()['id']}/resolve", headers=OPERATOR)
