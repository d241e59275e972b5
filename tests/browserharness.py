"""Headless Chromium (Playwright, Debian's chromium) and the real daemon for the browser tests: fixtures, page and
server helpers. Fixtures are imported by the test modules that use them."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import pytest
from conftest import BUILDING_CAMERAS, TOKEN_ENV, TOKENS, free_port, write_sim_config
from playwright import sync_api

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
    "--disable-sync", "--no-first-run", "--disable-quic",
]
OPERATOR = {"Authorization": f"Bearer {TOKENS['operator']}"}
READY_TIMEOUT = 60.0  # [s] real time: on the loaded shared machine the daemon may take 20+ s to start
NAV_TIMEOUT = 60.0  # [s] real time for a 2 m navigate task to succeed (about 10 s quiet; at load 6-10 over 25 s)
FAST_SCALE = 3.0  # [server] time_scale of fast_server
# [s] real time the approach to nurse_clara (about 7 m down the corridor; 5-15 s at the fast clock) may take at most:
# a bound for a machine that is broken, not a slow one (the test waits only until the task ends)
APPROACH_TIMEOUT = 120.0
PERSONS = {"resident_anna": "sitting", "resident_bernd": "sitting", "nurse_clara": "standing"}  # care_home.toml
PERSON_MARK = (0x7B, 0x43, 0x97)  # personlayer.js PERSON_COLORS.mark
PERSON_BODY = (0xE9, 0xDC, 0xF1)  # personlayer.js PERSON_COLORS.body (a lying person's capsule)



# ---- fixtures --------------------------------------------------------------------------------------


@contextmanager
def run_daemon(tmp: Path, server_extra: str = "", rates: str = "full") -> Iterator[str]:
    """The real daemon (``python -m mobika_server``) on a free port; its output goes to a file, not a pipe."""
    # the bundled persons are seen by the building's cameras (camera model), so the pages list and draw them
    cfg = write_sim_config(tmp, extra=BUILDING_CAMERAS, server_extra=server_extra, rates=rates)
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    log_path = tmp / "daemon.log"
    with log_path.open("w") as log:
        proc = subprocess.Popen(
            [sys.executable, "-m", "mobika_server", "--config", str(cfg), "--host", "127.0.0.1",
             "--port", str(port), "--log-level", "warning"],
            env={**os.environ, **TOKEN_ENV},
            stdout=log,
            stderr=subprocess.STDOUT,
        )
        try:
            _wait_ready(proc, base, log_path)
            yield base
        finally:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10)


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    with run_daemon(tmp_path_factory.mktemp("dashboard")) as base:
        yield base


@pytest.fixture
def fresh_server(tmp_path: Path) -> Iterator[str]:
    """A daemon for one test: the robot at its start pose, no tasks, no locations."""
    with run_daemon(tmp_path) as base:
        yield base


@pytest.fixture
def fast_server(tmp_path: Path) -> Iterator[str]:
    """fresh_server for a test that waits for the robot (to drive somewhere, a dose to fall due): the robot's clock
    FAST_SCALE times as fast as the host's, at the day rates (conftest.DAY_SECTIONS: the CPU a scaled simulation
    needs stays within a loaded machine's). The pages and the test's waits keep wall time."""
    with run_daemon(tmp_path, server_extra=f"time_scale = {FAST_SCALE}", rates="day") as base:
        yield base


def _wait_ready(proc: subprocess.Popen, base: str, log_path: Path) -> None:
    deadline = time.monotonic() + READY_TIMEOUT
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"daemon exited with {proc.returncode}:\n{log_path.read_text()}")
        try:
            if httpx.get(base + "/api/v1/status", headers=OPERATOR, timeout=1.0).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.05)
    pytest.fail(f"daemon did not answer GET /api/v1/status within {READY_TIMEOUT} s:\n{log_path.read_text()}")


@pytest.fixture(scope="module")
def browser() -> Iterator[object]:
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


@contextmanager
def open_page(browser, **context_options) -> Iterator[object]:
    """A page in a fresh context; fails the test on JavaScript errors or content-security-policy violations."""
    context = browser.new_context(viewport={"width": 1280, "height": 900}, **context_options)
    pg = context.new_page()
    pg.set_default_timeout(10_000)
    js_errors: list[str] = []
    csp_violations: list[str] = []
    pg.on("pageerror", lambda err: js_errors.append(str(err)))
    pg.on("console", lambda m: csp_violations.append(m.text) if "Content Security Policy" in m.text else None)
    yield pg
    context.close()
    assert not js_errors, f"JavaScript errors on the page: {js_errors}"
    assert not csp_violations, f"the page broke its content security policy: {csp_violations}"


@pytest.fixture
def page(browser) -> Iterator[object]:
    with open_page(browser) as pg:
        yield pg


@pytest.fixture
def hidpi_page(browser) -> Iterator[object]:
    """devicePixelRatio 2: the canvas has twice as many pixels as CSS pixels, which clicks must account for."""
    with open_page(browser, device_scale_factor=2) as pg:
        yield pg


def status(server: str) -> dict:
    r = httpx.get(server + "/api/v1/status", headers=OPERATOR, timeout=2.0)
    assert r.status_code == 200, r.text
    return r.json()


def wait_for(page, server: str, expression: str, arg: object = None) -> None:
    """page.wait_for_function, failing with what the page and the server show when it times out.

    A bare expression is sent as a function: Playwright would ``eval`` it in the page, which the dashboard's
    content security policy (no 'unsafe-eval') rightly refuses.
    """
    if not expression.lstrip().startswith(("(", "function", "async")):
        expression = f"() => ({expression})"
    try:
        page.wait_for_function(expression, arg=arg)
    except sync_api.TimeoutError:
        shown = page.evaluate(
            """(() => ({conn: document.getElementById('conn').textContent,
                       messages: document.getElementById('messages').textContent,
                       login: document.getElementById('login-error').textContent,
                       map: {...document.getElementById('map').dataset}}))()"""
        )
        diag = httpx.get(server + "/api/v1/diagnostics", headers=OPERATOR, timeout=2.0).json()
        pytest.fail(f"timed out waiting for {expression!r}\npage: {shown}\nserver topics: {diag.get('topics')}"
                    f"\nserver devices: {diag.get('devices')}")


def login(page, server: str) -> None:
    page.goto(f"{server}/dashboard/#token={TOKENS['operator']}")
    wait_for(page, server, "document.getElementById('role').textContent === 'operator'")
    wait_for(page, server, "document.getElementById('pose').textContent.startsWith('x ')")


def map_meta(server: str) -> dict:
    r = httpx.get(server + "/api/v1/map", headers=OPERATOR, timeout=2.0)
    assert r.status_code == 200, r.text
    return r.json()


def map_point(page, meta: dict, x: float, y: float) -> tuple[float, float]:
    """The page position (CSS px) of map point (x, y): px = (x - x_min) / res * scale, py = (y_max - y) / res * scale
    with scale = CSS px per cell, from the canvas's box as laid out now (scrolled into view first: a click on a
    button further down the page may have scrolled the map away)."""
    page.locator("#map").scroll_into_view_if_needed()
    left, top, width = page.eval_on_selector(
        "#map", "c => { const r = c.getBoundingClientRect(); return [r.left + c.clientLeft, r.top + c.clientTop, c.clientWidth]; }"
    )
    scale = width / meta["width"]
    ext, res = meta["extent"], meta["resolution"]
    return left + (x - ext["x_min"]) / res * scale, top + (ext["y_max"] - y) / res * scale


def server_pose(server: str) -> dict:
    """The robot's pose as the server's localization has it."""
    r = httpx.get(server + "/api/v1/localization", headers=OPERATOR, timeout=2.0)
    assert r.status_code == 200, r.text
    return r.json()["pose"]


def server_tasks(server: str) -> list[dict]:
    r = httpx.get(server + "/api/v1/tasks", headers=OPERATOR, timeout=2.0)
    assert r.status_code == 200, r.text
    return r.json()["tasks"]


def wait_server(what: str, check, timeout: float) -> object:
    """Poll ``check()`` until it returns something truthy; fail with ``what`` and the last value after ``timeout``."""
    deadline = time.monotonic() + timeout
    while True:
        value = check()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.1)


# The canvas pixels (RGBA, flat) of the map rectangle [x0, x1] × [y0, y1] (metres), through the map -> canvas
# transform with the canvas's own scale (device px per cell).
REGION_JS = """([meta, x0, y0, x1, y1]) => {
    const c = document.getElementById('map');
    const s = c.width / meta.width, e = meta.extent, r = meta.resolution;
    const px = (x) => Math.round((x - e.x_min) / r * s), py = (y) => Math.round((e.y_max - y) / r * s);
    const w = Math.max(1, px(x1) - px(x0)), h = Math.max(1, py(y0) - py(y1));
    return Array.from(c.getContext('2d').getImageData(px(x0), py(y1), w, h).data);
}"""

# How many pixels of a map rectangle have exactly the colour [r, g, b] now (for wait_for_function).
COLOUR_COUNT_JS = """([meta, x0, y0, x1, y1, rgb]) => {
    const d = (%s)([meta, x0, y0, x1, y1]);
    let n = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i] === rgb[0] && d[i + 1] === rgb[1] && d[i + 2] === rgb[2]) n += 1;
    return n;
}""" % REGION_JS


def region(page, meta: dict, x0: float, y0: float, x1: float, y1: float) -> list[int]:
    return page.evaluate(REGION_JS, [meta, x0, y0, x1, y1])


def changed_pixels(a: list[int], b: list[int]) -> int:
    assert len(a) == len(b), "the canvas was resized between the two snapshots"
    return sum(1 for i in range(0, len(a), 4) if abs(a[i] - b[i]) + abs(a[i + 1] - b[i + 1]) + abs(a[i + 2] - b[i + 2]) > 40)


def post_person(server: str, pid: str, x: float, y: float, theta: float, posture: str) -> None:
    batch = {"stamp": time.time(), "frame": "map",
             "persons": [{"id": pid, "x": x, "y": y, "theta": theta, "posture": posture, "confidence": 1.0}]}
    r = httpx.post(server + "/api/v1/persons", headers=OPERATOR, json=batch, timeout=2.0)
    assert r.status_code == 200, r.text


def person_item(pid: str) -> str:
    return f"#person-list li[data-id='{pid}']"


def task_item(task_id: str, state: str | None = None) -> str:
    sel = f"#task-list li[data-id='{task_id}']"
    return sel + (f"[data-state='{state}']" if state else "")
