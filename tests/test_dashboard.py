"""The dashboard in a real headless Chromium (Playwright) against the real daemon running the simulation: login,
the map and lidar, driving by keys, the e-stop, localization and the costmap overlay (tasks and persons:
test_dashboard_tasks.py).

One daemon and one browser for the module; each test gets a fresh browser context (empty localStorage).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import httpx
from browserharness import (  # noqa: F401 - browser, hidpi_page, page and server are fixtures
    OPERATOR,
    browser,
    hidpi_page,
    login,
    map_meta,
    map_point,
    page,
    server,
    server_pose,
    status,
    wait_for,
)
from conftest import TOKENS

SCREENS = Path(__file__).resolve().parent.parent / "var" / "screenshots"


def test_root_redirects_to_the_ward_view_and_the_fragment_token_logs_in(page, server: str) -> None:
    assert httpx.get(server + "/", follow_redirects=False).headers["location"] == "/ward/"  # staff's first screen
    page.goto(f"{server}/dashboard/#token={TOKENS['operator']}")  # the start-up banner's one-click link
    wait_for(page, server, "document.getElementById('role').textContent === 'operator'")
    assert page.url.rstrip("/").endswith("/dashboard")
    assert "token" not in page.url, "the token must be removed from the address bar"
    assert page.evaluate("localStorage.getItem('mobika.token')") == TOKENS["operator"]
    assert page.is_visible("#dashboard") and not page.is_visible("#login")
    wait_for(page, server, "document.getElementById('conn').textContent === 'Live'")
    # The stored token logs in again after a reload, without the fragment.
    page.reload()
    wait_for(page, server, "document.getElementById('role').textContent === 'operator'")
    page.click("#logout")
    page.wait_for_selector("#login", state="visible")
    assert page.evaluate("localStorage.getItem('mobika.token')") is None


def test_map_is_drawn_and_lidar_points_arrive(page, server: str) -> None:
    login(page, server)
    wait_for(page, server, "document.getElementById('map').dataset.map === 'loaded'")
    wait_for(page, server, "Number(document.getElementById('map').dataset.scanPoints) > 20")
    meta = httpx.get(server + "/api/v1/map", headers=OPERATOR).json()
    size = page.evaluate("(() => { const c = document.getElementById('map'); return [c.width, c.height]; })()")
    assert size[0] > 100 and size[1] > 100
    assert abs(size[0] / size[1] - meta["width"] / meta["height"]) < 0.02, "the map keeps its aspect ratio"
    # The canvas shows the map (several shades) plus the lidar colour somewhere.
    colours = page.evaluate(
        """(() => {
            const c = document.getElementById('map');
            const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
            const seen = new Set();
            let scan = 0;
            for (let i = 0; i < d.length; i += 4) {
                seen.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
                if (d[i] === 0xe0 && d[i + 1] === 0x7a && d[i + 2] === 0x2f) scan += 1;
            }
            return [seen.size, scan];
        })()"""
    )
    assert colours[0] > 3 and colours[1] > 0, colours


def test_outside_the_keyboard_drive_mode_the_arrow_keys_scroll_the_page_and_never_move_the_robot(
    page, server: str,
) -> None:
    login(page, server)
    page.set_viewport_size({"width": 1366, "height": 768})
    def truth() -> dict:  # where the simulated robot is: the estimate jitters by its noise while it stands
        return httpx.get(f"{server}/api/v1/sim/truth", headers=OPERATOR, timeout=5).json()["robot"]

    before = truth()
    page.focus("#map")
    page.keyboard.down("ArrowDown")  # a nurse holding the key to scroll
    page.wait_for_timeout(1200)
    page.keyboard.up("ArrowDown")
    page.keyboard.press("KeyW")
    after = status(server)
    assert after["command"] == {"linear": 0.0, "angular": 0.0}
    now = truth()
    moved = math.hypot(now["x"] - before["x"], now["y"] - before["y"])
    assert moved < 0.005, f"the robot moved {moved:.3f} m without the drive mode"
    assert page.evaluate("window.scrollY") > 0  # the key did what it does on any page
    assert page.get_attribute("#drive-keys", "aria-pressed") == "false"


def test_leaving_the_keyboard_drive_mode_with_escape_stops_the_robot(page, server: str) -> None:
    login(page, server)
    page.click("#drive-keys")
    assert page.get_attribute("#drive-keys", "aria-pressed") == "true"
    page.keyboard.down("ArrowUp")
    wait_for(page, server, "() => true")
    deadline = time.monotonic() + 3.0
    while status(server)["command"]["linear"] == 0.0:
        assert time.monotonic() < deadline, "holding a key in the drive mode did not drive the robot"
        time.sleep(0.05)
    page.keyboard.press("Escape")  # the key is still held down
    assert page.get_attribute("#drive-keys", "aria-pressed") == "false"
    deadline = time.monotonic() + 2.0
    while status(server)["command"]["linear"] != 0.0:
        assert time.monotonic() < deadline, "leaving the drive mode did not stop the robot"
        time.sleep(0.05)
    page.keyboard.up("ArrowUp")


def test_holding_arrow_up_drives_the_robot(page, server: str) -> None:
    login(page, server)
    before = status(server)["pose"]
    shown_before = page.text_content("#pose")
    page.click("#drive-keys")
    page.keyboard.down("ArrowUp")
    page.wait_for_timeout(1500)
    page.keyboard.up("ArrowUp")
    # The dashboard's pose text follows the robot ...
    wait_for(page, server, "text => document.getElementById('pose').textContent !== text", shown_before)
    # ... and the server saw the robot move, then stop once the key was released (one zero command).
    after = status(server)
    moved = math.hypot(after["pose"]["x"] - before["x"], after["pose"]["y"] - before["y"])
    assert moved > 0.05, f"robot moved only {moved:.3f} m: {before} -> {after['pose']}"
    deadline = time.monotonic() + 2.0
    while status(server)["command"]["linear"] != 0.0:
        assert time.monotonic() < deadline, "the drive command did not return to zero after the key was released"
        time.sleep(0.05)


def test_estop_latches_visibly_and_release_clears_it(page, server: str) -> None:
    login(page, server)
    assert "E-STOP" not in page.text_content("#estop-state")
    page.click("#estop")
    wait_for(page, server, "document.getElementById('estop-state').textContent.includes('E-STOP')")
    assert "estop-latched" in page.get_attribute("body", "class")
    assert status(server)["estop"] is True
    # Driving while latched is refused, and the page says so in the message area.
    page.click("#drive-keys")
    page.keyboard.down("ArrowUp")
    wait_for(page, server, "document.getElementById('messages').textContent.includes('E-stop is latched')")
    page.keyboard.up("ArrowUp")

    page.click("#release")
    wait_for(page, server, "!document.getElementById('estop-state').textContent.includes('E-STOP')")
    assert "estop-latched" not in (page.get_attribute("body", "class") or "")
    assert status(server)["estop"] is False


def test_at_a_station_pc_and_a_phone_nothing_overflows_and_the_header_estop_stays_on_screen_and_works(
    page, server: str,
) -> None:
    login(page, server)
    for width, height in ((1366, 768), (390, 844)):
        page.set_viewport_size({"width": width, "height": height})
        page.evaluate("window.scrollTo(0, document.documentElement.scrollHeight)")
        page.wait_for_timeout(200)
        layout = page.evaluate("""() => {
            const r = document.getElementById('estop-top').getBoundingClientRect();
            const over = [...document.querySelectorAll('#dashboard .card')]
                .filter((e) => e.getBoundingClientRect().right > window.innerWidth + 0.5).map((e) => e.className);
            return {scroll: document.documentElement.scrollWidth, estop: [r.left, r.top, r.right, r.bottom], over};
        }""")
        assert layout["scroll"] <= width and layout["over"] == [], (width, layout)
        left, top, right, bottom = layout["estop"]
        assert 0 <= left and right <= width and 0 <= top and bottom <= height, (width, layout)
        SCREENS.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(SCREENS / f"dashboard-{width}-scrolled.png"))
    page.click("#estop-top")
    wait_for(page, server, "document.getElementById('estop-state').textContent.includes('E-STOP')")
    assert status(server)["estop"] is True
    page.evaluate("window.scrollTo(0, 0)")
    page.click("#release")
    wait_for(page, server, "!document.getElementById('estop-state').textContent.includes('E-STOP')")
    assert status(server)["estop"] is False


def test_wrong_token_shows_the_login_error(page, server: str) -> None:
    page.goto(f"{server}/dashboard/#token=not-a-valid-token")
    wait_for(page, server, "document.getElementById('login-error').textContent.length > 0")
    assert "not accepted" in page.text_content("#login-error")
    assert page.is_visible("#login") and not page.is_visible("#dashboard")
    assert page.evaluate("localStorage.getItem('mobika.token')") is None
    # The form reports the same, and a good token then works.
    page.fill("#token", "still-wrong")
    page.click("#login-form button[type=submit]")
    wait_for(page, server, "document.getElementById('login-error').textContent.includes('not accepted')")
    page.fill("#token", TOKENS["operator"])
    page.click("#login-form button[type=submit]")
    wait_for(page, server, "document.getElementById('role').textContent === 'operator'")


def test_localization_quality_is_shown_and_set_pose_mode_posts_the_clicked_pose(hidpi_page, server: str) -> None:
    page = hidpi_page
    login(page, server)
    wait_for(page, server, "document.getElementById('loc-state').dataset.quality === 'ok'")
    assert status(server)["localization"]["quality"] == "ok"
    assert "Localization OK" in page.text_content("#loc-state")
    assert page.text_content("#localization").startswith("ok")
    # Set pose by two clicks (point, then a point east of it = heading 0) at where the robot is.
    wait_for(page, server, "document.getElementById('map').dataset.map === 'loaded'")
    here = status(server)["pose"]
    meta = map_meta(server)
    assert page.evaluate("(() => { const c = document.getElementById('map'); return c.width / c.clientWidth; })()") == 2
    page.click("#pose-mode")
    assert page.get_attribute("#pose-mode", "aria-pressed") == "true"
    page.mouse.click(*map_point(page, meta, here["x"], here["y"]))
    page.mouse.click(*map_point(page, meta, here["x"] + 0.6, here["y"]))
    wait_for(page, server, "document.getElementById('messages').textContent.includes('Pose set to')")
    assert page.get_attribute("#pose-mode", "aria-pressed") == "false"
    pose = server_pose(server)
    assert math.hypot(pose["x"] - here["x"], pose["y"] - here["y"]) < 0.06, (pose, here)
    assert abs(math.remainder(pose["theta"], 2 * math.pi)) < 0.1, pose
    wait_for(page, server, "document.getElementById('loc-state').dataset.quality === 'ok'")


def test_costmap_overlay_loads_the_image_and_changes_the_canvas(page, server: str) -> None:
    login(page, server)
    wait_for(page, server, "document.getElementById('map').dataset.map === 'loaded'")
    assert page.get_attribute("#map", "data-costmap") in (None, "hidden")
    page.evaluate(
        """() => { const c = document.getElementById('map');
                   window.__before = c.getContext('2d').getImageData(0, 0, c.width, c.height).data; }"""
    )
    with page.expect_response(lambda r: "/api/v1/costmap.png" in r.url) as first:
        page.check("#show-costmap")
    assert first.value.status == 200
    assert first.value.header_value("content-type") == "image/png"
    wait_for(page, server, "document.getElementById('map').dataset.costmap === 'shown'")
    # The overlay tints the walls' surroundings (inflation): a large share of the canvas changes colour;
    # lidar points and the robot alone change well under 5 %.
    changed = page.evaluate(
        """() => { const c = document.getElementById('map');
                   const now = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
                   const before = window.__before;
                   if (before.length !== now.length) return -1;
                   let n = 0;
                   for (let i = 0; i < now.length; i += 4) {
                     if (Math.abs(now[i] - before[i]) + Math.abs(now[i + 1] - before[i + 1])
                         + Math.abs(now[i + 2] - before[i + 2]) > 40) n += 1;
                   }
                   return n / (now.length / 4); }"""
    )
    assert changed > 0.1, f"only {changed:.1%} of the canvas changed with the costmap shown"
    # It refreshes about once a second while shown ...
    with page.expect_response(lambda r: "/api/v1/costmap.png" in r.url, timeout=4000) as again:
        pass
    assert again.value.status == 200
    # ... and hiding it removes it from the map.
    page.uncheck("#show-costmap")
    wait_for(page, server, "document.getElementById('map').dataset.costmap === 'hidden'")
