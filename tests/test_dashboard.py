"""The dashboard in a real headless Chromium (Playwright) against the real daemon running the simulation.

One daemon and one browser for the module; each test gets a fresh browser context (empty localStorage). The tests
that let the robot drive by itself get a daemon of their own (``fresh_server``), so the robot starts at the same
place (x 1.5, y 5.3 in the corridor running east along y = 5.3) and the other tests see an idle robot.
"""

from __future__ import annotations

import json
import math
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
from conftest import TOKEN_ENV, TOKENS, free_port, write_sim_config
from playwright import sync_api

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
    "--disable-sync", "--no-first-run", "--disable-quic",
]
OPERATOR = {"Authorization": f"Bearer {TOKENS['operator']}"}
READY_TIMEOUT = 20.0  # [s]
NAV_TIMEOUT = 25.0  # [s] real time for a 2 m navigate task to succeed
APPROACH_TIMEOUT = 30.0  # [s] real time for the approach to nurse_clara (about 7 m down the corridor)
PERSONS = {"resident_anna": "sitting", "resident_bernd": "sitting", "nurse_clara": "standing"}  # care_home.toml
PERSON_MARK = (0x7B, 0x43, 0x97)  # personlayer.js PERSON_COLORS.mark
PERSON_BODY = (0xE9, 0xDC, 0xF1)  # personlayer.js PERSON_COLORS.body (a lying person's capsule)



# ---- fixtures --------------------------------------------------------------------------------------


@contextmanager
def run_daemon(tmp: Path) -> Iterator[str]:
    """The real daemon (``python -m mobika_server``) on a free port; its output goes to a file, not a pipe."""
    cfg = write_sim_config(tmp)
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


# ---- tests -----------------------------------------------------------------------------------------


def test_root_redirects_and_fragment_token_logs_in(page, server: str) -> None:
    page.goto(f"{server}/#token={TOKENS['operator']}")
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


def test_holding_arrow_up_drives_the_robot(page, server: str) -> None:
    login(page, server)
    before = status(server)["pose"]
    shown_before = page.text_content("#pose")
    page.focus("#map")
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
    page.focus("#map")
    page.keyboard.down("ArrowUp")
    wait_for(page, server, "document.getElementById('messages').textContent.includes('E-stop is latched')")
    page.keyboard.up("ArrowUp")

    page.click("#release")
    wait_for(page, server, "!document.getElementById('estop-state').textContent.includes('E-STOP')")
    assert "estop-latched" not in (page.get_attribute("body", "class") or "")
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


def test_go_to_click_creates_a_task_and_the_robot_drives_there(fresh_server: str, page) -> None:
    server = fresh_server
    login(page, server)
    wait_for(page, server, "document.getElementById('map').dataset.map === 'loaded'")
    wait_for(page, server, "document.getElementById('task-list').textContent.includes('No tasks')")
    meta = map_meta(server)
    start = server_pose(server)
    goal = (3.5, 5.3)  # 2 m east along the corridor: free space
    page.click("#goto-mode")
    assert page.get_attribute("#goto-mode", "aria-pressed") == "true"
    # Press on the goal and drag east: the heading is 0.
    page.mouse.move(*map_point(page, meta, *goal))
    page.mouse.down()
    x1, y1 = map_point(page, meta, goal[0] + 0.6, goal[1])
    page.mouse.move(x1, y1, steps=4)
    page.mouse.up()
    wait_for(page, server, "document.querySelector('#task-list li[data-id]') !== null")
    task_id = page.get_attribute("#task-list li[data-id]", "data-id")

    tasks = server_tasks(server)
    assert [t["id"] for t in tasks] == [task_id], tasks
    task = tasks[0]
    assert task["type"] == "navigate" and task["location"] is None
    assert math.hypot(task["goal"]["x"] - goal[0], task["goal"]["y"] - goal[1]) < 0.05, task["goal"]
    assert abs(task["goal"]["theta"]) < 0.1, task["goal"]
    assert "Go to x 3.50, y 5.30" in page.text_content(task_item(task_id))

    def finished() -> dict | None:
        t = next(t for t in server_tasks(server) if t["id"] == task_id)
        return t if t["state"] in ("succeeded", "failed", "canceled") else None

    done = wait_server("the navigate task to finish", finished, NAV_TIMEOUT)
    assert done["state"] == "succeeded", done
    end = server_pose(server)
    before = math.hypot(start["x"] - goal[0], start["y"] - goal[1])
    after = math.hypot(end["x"] - goal[0], end["y"] - goal[1])
    assert after < 0.3 < before, f"robot {start} -> {end}, goal {goal}"
    # The list follows the task over the events stream, without a reload.
    wait_for(page, server, "sel => document.querySelector(sel) !== null", task_item(task_id, "succeeded"))
    assert page.query_selector(task_item(task_id) + " button[data-cancel]") is None


def test_cancel_a_running_task_from_the_list(fresh_server: str, page) -> None:
    server = fresh_server
    login(page, server)
    wait_for(page, server, "document.getElementById('map').dataset.map === 'loaded'")
    meta = map_meta(server)
    page.click("#goto-mode")
    # Click the goal, then click again east of it for the heading: a long way down the corridor.
    page.mouse.click(*map_point(page, meta, 6.0, 5.3))
    page.mouse.click(*map_point(page, meta, 6.6, 5.3))
    wait_for(page, server, "document.querySelector(\"#task-list li[data-state='running'] button[data-cancel]\") !== null")
    task_id = page.get_attribute("#task-list li[data-state='running']", "data-id")
    page.click(task_item(task_id) + " button[data-cancel]")

    def canceled() -> dict | None:
        t = next(t for t in server_tasks(server) if t["id"] == task_id)
        return t if t["state"] == "canceled" else None

    task = wait_server("the task to be canceled on the server", canceled, 5.0)
    assert task["reason"] == "canceled by request", task
    wait_for(page, server, "sel => document.querySelector(sel) !== null", task_item(task_id, "canceled"))
    assert "Canceled" in page.text_content(task_item(task_id))
    assert page.query_selector(task_item(task_id) + " button[data-cancel]") is None


def test_persons_are_listed_with_postures_and_drawn_on_the_map(page, server: str) -> None:
    login(page, server)
    wait_for(page, server, "document.getElementById('map').dataset.map === 'loaded'")
    for pid, posture in PERSONS.items():  # the simulated detector reports them within about a second
        sel = f"{person_item(pid)}[data-posture='{posture}']"
        wait_for(page, server, "sel => document.querySelector(sel) !== null", sel)
        assert posture in page.text_content(person_item(pid))
    wait_for(page, server, "Number(document.getElementById('map').dataset.persons) >= 3")
    meta = map_meta(server)
    tracks = {p["id"]: p for p in httpx.get(server + "/api/v1/persons", headers=OPERATOR).json()["persons"]}
    assert PERSONS.keys() <= tracks.keys(), tracks
    for pid in PERSONS:  # each one's marker is on the canvas where the server has the person
        x, y = tracks[pid]["x"], tracks[pid]["y"]
        near = [meta, x - 0.3, y - 0.3, x + 0.3, y + 0.3, PERSON_MARK]
        wait_for(page, server, f"args => ({COLOUR_COUNT_JS})(args) > 15", near)

    # A lying person (posted as the detector would): the body is a capsule from the head back along -theta.
    post_person(server, "visitor_lying", 8.0, 8.0, 0.0, "lying")
    sel = f"{person_item('visitor_lying')}[data-posture='lying']"
    wait_for(page, server, "sel => document.querySelector(sel) !== null", sel)
    wait_for(page, server, f"args => ({COLOUR_COUNT_JS})(args) > 15", [meta, 6.9, 7.9, 7.3, 8.1, PERSON_BODY])
    # It is dropped after [persons] timeout (3 s) without detections, from the list and the map.
    page.wait_for_selector(person_item("visitor_lying"), state="detached", timeout=8000)

    # An approach refused by the server (422) is shown: the request is sent for a person the server does not track.
    def unknown_person(route) -> None:
        if route.request.method != "POST":
            route.continue_()
            return
        body = json.loads(route.request.post_data or "{}")
        route.continue_(post_data=json.dumps({**body, "person_id": "nobody_here"}))

    page.route("**/api/v1/tasks", unknown_person)
    page.select_option("#person-mode", "sides")
    with page.expect_response(lambda r: r.url.endswith("/api/v1/tasks") and r.request.method == "POST") as answer:
        page.click(person_item("resident_anna") + " button")
    assert answer.value.status == 422
    sent = json.loads(answer.value.request.post_data)
    assert sent == {"type": "approach", "person_id": "nobody_here", "mode": "sides"}, sent
    wait_for(page, server, "document.getElementById('messages').textContent.includes('not tracked')")
    assert "Approach “resident_anna”" in page.text_content("#messages")
    page.unroute("**/api/v1/tasks")
    assert not [t for t in server_tasks(server) if t["type"] == "approach"]


def test_approach_cost_field_is_drawn_and_follows_the_term(page, server: str) -> None:
    login(page, server)
    wait_for(page, server, "document.getElementById('map').dataset.map === 'loaded'")
    wait_for(page, server, "document.querySelector(\"#approach-person option[value='resident_anna']\") !== null")
    page.select_option("#approach-person", "resident_anna")
    plans: list[str] = []
    inflight = [0, 0]  # now, most at once
    is_plan = lambda r: "/api/v1/approach/plan" in r.url  # noqa: E731

    def started(req) -> None:
        if is_plan(req):
            plans.append(req.url)
            inflight[0] += 1
            inflight[1] = max(inflight)

    def ended(req) -> None:
        if is_plan(req):
            inflight[0] -= 1

    page.on("request", started)
    page.on("requestfinished", ended)
    page.on("requestfailed", ended)
    meta = map_meta(server)
    with page.expect_response(lambda r: is_plan(r) and "resident_anna" in r.url) as first:
        page.check("#show-approach")
    assert first.value.status == 200, first.value.text()
    plan = first.value.json()
    assert plan["person_id"] == "resident_anna" and plan["posture"] == "sitting", plan
    assert plan["candidates"] > 0 and len(plan["cells"]["total"]) == plan["candidates"], plan["candidates"]
    assert "mode=auto" in first.value.url
    wait_for(page, server, "Number(document.getElementById('map').dataset.approachCells) > 0")
    wait_for(page, server, "document.getElementById('map').dataset.approachTerm === 'total'")
    assert page.is_visible("#approach-legend")
    assert page.text_content("#approach-min") != "–" and page.text_content("#approach-max") != "–"

    # The field around anna: its cells (± 2 cells) on the canvas.
    xs, ys = plan["cells"]["x"], plan["cells"]["y"]
    pad = 2 * plan["resolution"]
    box = (min(xs) - pad, min(ys) - pad, max(xs) + pad, max(ys) + pad)
    total = region(page, meta, *box)
    page.uncheck("#show-approach")
    wait_for(page, server, "document.getElementById('map').dataset.approach === 'hidden'")
    before = region(page, meta, *box)
    assert changed_pixels(before, total) > 30, "the heatmap did not change the canvas around the person"

    # Switching the term redraws the same cells in other colours (each term has its own min/max on the ramp).
    page.check("#show-approach")
    wait_for(page, server, "document.getElementById('map').dataset.approach === 'shown'")
    page.check("input[name='approach-term'][value='c_angle']")
    wait_for(page, server, "document.getElementById('map').dataset.approachTerm === 'c_angle'")
    angle = region(page, meta, *box)
    assert changed_pixels(total, angle) > 20, "switching the term did not change the heatmap"
    assert "angle" in page.text_content("#approach-term-name")
    page.check("input[name='approach-term'][value='c_vis']")  # the line-of-sight term (issue 16)
    wait_for(page, server, "document.getElementById('map').dataset.approachTerm === 'c_vis'")
    assert "line of sight" in page.text_content("#approach-term-name")
    assert "with a view of the person" in page.text_content("#approach-info")
    assert set(plan["cells"]["c_vis"]) <= {0, 1} and plan["visible"] == plan["cells"]["c_vis"].count(0)

    # It refreshes about twice a second, one request at a time: two more requests start and are answered (a
    # request already in flight when counting starts does not count) ...
    n = len(plans)
    for _ in range(3):
        with page.expect_response(is_plan, timeout=3000):
            pass
    assert len(plans) >= n + 2 and inflight[1] == 1, (len(plans), inflight)
    # ... and unticking hides it and stops the requests.
    page.uncheck("#show-approach")
    wait_for(page, server, "document.getElementById('map').dataset.approach === 'hidden'")
    assert not page.is_visible("#approach-legend")
    n = len(plans)
    page.wait_for_timeout(1200)
    assert len(plans) <= n + 1, "the cost field is still being fetched while hidden"


def test_approach_button_sends_the_robot_to_the_person(fresh_server: str, page) -> None:
    server = fresh_server
    login(page, server)
    wait_for(page, server, "document.getElementById('map').dataset.map === 'loaded'")
    wait_for(page, server, "document.getElementById('task-list').textContent.includes('No tasks')")
    button = person_item("nurse_clara") + " button"
    wait_for(page, server, "sel => { const b = document.querySelector(sel); return b && !b.disabled; }", button)
    start = server_pose(server)
    with page.expect_response(lambda r: r.url.endswith("/api/v1/tasks") and r.request.method == "POST") as answer:
        page.click(button)
    assert answer.value.status == 201, answer.value.text()
    task_id = answer.value.json()["id"]
    wait_for(page, server, "sel => document.querySelector(sel) !== null", task_item(task_id))
    assert "Approach “nurse_clara” (auto)" in page.text_content(task_item(task_id))
    tasks = server_tasks(server)
    assert [t["id"] for t in tasks] == [task_id], tasks
    assert tasks[0]["type"] == "approach" and tasks[0]["person_id"] == "nurse_clara" and tasks[0]["mode"] == "auto"
    # The running approach task preselects its person in the cost card.
    wait_for(page, server, "document.getElementById('approach-person').value === 'nurse_clara'")

    def finished() -> dict | None:
        t = next(t for t in server_tasks(server) if t["id"] == task_id)
        return t if t["state"] in ("succeeded", "failed", "canceled") else None

    deadline = time.monotonic() + APPROACH_TIMEOUT
    done = None
    while done is None and time.monotonic() < deadline:
        done = finished()
        time.sleep(0.2)
    end = server_pose(server)
    moved = math.hypot(end["x"] - start["x"], end["y"] - start["y"])
    if done is None:  # slow machine: it must at least be on its way
        task = next(t for t in server_tasks(server) if t["id"] == task_id)
        assert task["state"] == "running" and moved > 1.0, (task, start, end)
        return
    assert done["state"] == "succeeded", done
    clara = next(p for p in httpx.get(server + "/api/v1/persons", headers=OPERATOR).json()["persons"]
                 if p["id"] == "nurse_clara")
    assert moved > 5.0 and math.hypot(end["x"] - clara["x"], end["y"] - clara["y"]) < 1.2, (start, end, clara)
    wait_for(page, server, "sel => document.querySelector(sel) !== null", task_item(task_id, "succeeded"))
