"""The dashboard's tasks and persons in a real headless Chromium against the real daemon: go-to by click, cancel from
the list, persons drawn with their postures, the approach cost field and the approach button.

The tests that let the robot drive by itself get a daemon of their own (``fresh_server``; ``fast_server``, at time
scale 3, where the test waits for the drive to end), so the robot starts at the same place (x 1.5, y 5.3 in the
corridor running east along y = 5.3) and the other tests see an idle robot.
"""

from __future__ import annotations

import json
import math
import time

import httpx
from browserharness import (  # noqa: F401 - browser, fresh_server, page and server are fixtures
    APPROACH_TIMEOUT,
    COLOUR_COUNT_JS,
    NAV_TIMEOUT,
    OPERATOR,
    PERSON_BODY,
    PERSON_MARK,
    PERSONS,
    browser,
    changed_pixels,
    fast_server,
    fresh_server,
    login,
    map_meta,
    map_point,
    page,
    person_item,
    post_person,
    region,
    server,
    server_pose,
    server_tasks,
    status,
    task_item,
    wait_for,
    wait_server,
)


def test_go_to_click_creates_a_task_and_the_robot_drives_there(fast_server: str, page) -> None:
    server = fast_server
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
        # the item with the posture and its text saying so, read at once: the camera model's posture may flip between
        # detections (bernd read 'standing · 91 %' just after his item had said 'sitting')
        sel = f"{person_item(pid)}[data-posture='{posture}']"
        wait_for(page, server, "([sel, p]) => document.querySelector(sel)?.textContent.includes(p) === true",
                 [sel, posture])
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


def test_approach_button_sends_the_robot_to_the_person(fast_server: str, page) -> None:
    server = fast_server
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
    assert done is not None and done["state"] == "succeeded", (done, start, end)
    clara = next(p for p in httpx.get(server + "/api/v1/persons", headers=OPERATOR).json()["persons"]
                 if p["id"] == "nurse_clara")
    assert moved > 5.0 and math.hypot(end["x"] - clara["x"], end["y"] - clara["y"]) < 1.2, (start, end, clara)
    wait_for(page, server, "sel => document.querySelector(sel) !== null", task_item(task_id, "succeeded"))
