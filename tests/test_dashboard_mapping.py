"""The dashboard's Mapping card in Chromium against the real daemon: record and watch the live map, build, make
the new map active, draw a keep-out zone on it and save it."""

from __future__ import annotations

import shutil
from pathlib import Path

import browserharness
import httpx
from browserharness import (  # noqa: F401 - browser, fresh_server and page are fixtures
    OPERATOR,
    browser,
    fresh_server,
    login,
    map_meta,
    map_point,
    page,
    wait_for,
    wait_server,
)

# the daemon's start-up is slower on a shared, loaded machine than the dashboard tests' default allows
browserharness.READY_TIMEOUT = max(browserharness.READY_TIMEOUT, 60.0)
BUILD_TIMEOUT = 120.0  # [s] real time for the build of a short drive on a loaded machine


def _mapping(server: str) -> dict:
    r = httpx.get(server + "/api/v1/mapping", headers=OPERATOR, timeout=5.0)
    assert r.status_code == 200, r.text
    return r.json()


def test_map_a_drive_make_it_active_and_draw_a_keepout_zone(fresh_server: str, page, tmp_path: Path) -> None:  # noqa: F811
    server = fresh_server
    login(page, server)
    before = map_meta(server)
    page.click("#mapping-start")
    wait_for(page, server, "document.getElementById('mapping-state').textContent.includes('recording')")
    page.focus("#map")
    page.keyboard.down("ArrowUp")
    page.wait_for_timeout(2500)
    page.keyboard.up("ArrowUp")
    page.keyboard.down("ArrowLeft")
    page.wait_for_timeout(1500)
    page.keyboard.up("ArrowLeft")
    wait_for(page, server, "Number(document.getElementById('mapping-live').dataset.version || 0) > 5")
    size = page.evaluate("(() => { const c = document.getElementById('mapping-live'); return [c.width, c.height]; })()")
    assert size[0] > 50 and size[1] > 50
    page.screenshot(path=str(tmp_path / "mapping-live.png"), full_page=True)
    shutil.copy(tmp_path / "mapping-live.png", "/tmp/mapping-live.png")

    page.click("#mapping-stop")
    wait_server("the map built", lambda: _mapping(server)["build"]["stage"] == "done", BUILD_TIMEOUT)
    wait_for(page, server, "document.getElementById('mapping-build').textContent.startsWith('Built')")
    wait_for(page, server, "!document.getElementById('mapping-activate').disabled")
    name = _mapping(server)["build"]["result"]["map"]
    assert page.input_value("#mapping-maps") == name
    page.click("#mapping-activate")
    wait_for(page, server, "document.getElementById('messages').textContent.includes('is active')")
    after = map_meta(server)
    assert (after["width"], after["height"]) != (before["width"], before["height"])
    quality = lambda: httpx.get(server + "/api/v1/localization", headers=OPERATOR).json()["quality"]
    wait_server("localization ok on the new map", lambda: quality() == "ok", 15.0)

    meta = map_meta(server)
    pose = httpx.get(server + "/api/v1/localization", headers=OPERATOR).json()["pose"]
    page.click("#keepout-zone")
    page.eval_on_selector("#map", "c => c.scrollIntoView({block: 'center'})")
    for dx, dy in ((0.6, -0.3), (1.2, -0.3), (1.2, 0.3), (0.6, 0.3)):
        x, y = map_point(page, meta, pose["x"] + dx, pose["y"] + dy)
        page.mouse.click(x, y)
    wait_for(page, server, "document.getElementById('keepout-hint').textContent.includes('(4 so far)')")
    page.click("#keepout-finish")
    page.click("#keepout-save")
    wait_for(page, server, "document.getElementById('messages').textContent.includes('Keep-out saved: 1 zones')")
    zones = httpx.get(server + "/api/v1/mapping/keepout", headers=OPERATOR).json()["zones"]
    assert len(zones) == 1 and len(zones[0]) == 4
    assert abs(zones[0][0][0] - (pose["x"] + 0.6)) < 0.1
    assert page.get_attribute("#map", "data-keepout") == "1"
    page.screenshot(path=str(tmp_path / "mapping-keepout.png"), full_page=True)
    shutil.copy(tmp_path / "mapping-keepout.png", "/tmp/mapping-keepout.png")
