"""Tasks through the API: create (201), follow to success, list, cancel, bad requests; status stays plain JSON."""

import json

from apiharness import Harness, run_app

from mobika_server.config import Config


def test_navigate_task_runs_to_success_and_status_stays_serialisable(sim_config: Config) -> None:
    async def scenario(h: Harness) -> tuple:
        await h.sleep(1.0)
        created = await h.post("/api/v1/tasks", {"type": "navigate", "goal": {"x": 3.5, "y": 5.3, "theta": 0.0}})
        task_id = created.json()["id"]
        await h.sleep(2.0)
        during = await h.get("/api/v1/status")
        one = await h.get(f"/api/v1/tasks/{task_id}")
        await h.sleep(20.0)
        done = (await h.get(f"/api/v1/tasks/{task_id}")).json()
        listed = (await h.get("/api/v1/tasks", role="app")).json()
        after = await h.get("/api/v1/status")
        return created, during, one.json(), done, listed, after

    created, during, running, done, listed, after = run_app(sim_config, scenario)
    assert created.status_code == 201 and created.headers["location"].endswith(created.json()["id"])
    assert created.json()["state"] == "queued" and created.json()["goal"] == {"x": 3.5, "y": 5.3, "theta": 0.0}
    assert during.status_code == 200 and after.status_code == 200
    json.dumps(during.json())
    assert during.json()["mode"] == "task" and during.json()["task"]["id"] == created.json()["id"]
    assert len(during.json()["task"]["path"]) >= 2
    assert running["state"] == "running" and running["started_at"] is not None
    assert done["state"] == "succeeded" and done["reason"] is None and done["finished_at"] is not None
    assert listed["tasks"][0]["id"] == done["id"]
    assert after.json()["task"] is None
    assert abs(after.json()["pose"]["x"] - 3.5) < 0.15


def test_cancel_preempt_and_teleop_override(sim_config: Config) -> None:
    async def scenario(h: Harness) -> tuple:
        await h.sleep(1.0)
        a = (await h.post("/api/v1/tasks", {"type": "navigate", "goal": {"x": 12.0, "y": 5.3}})).json()
        await h.sleep(1.0)
        b = (await h.post("/api/v1/tasks", {"type": "navigate", "goal": {"x": 3.0, "y": 5.3}, "priority": 80})).json()
        await h.sleep(1.0)
        a_now = (await h.get(f"/api/v1/tasks/{a['id']}")).json()
        cancel = await h.delete(f"/api/v1/tasks/{b['id']}", role="tablet")
        again = await h.delete(f"/api/v1/tasks/{b['id']}")
        c = (await h.post("/api/v1/tasks", {"type": "navigate", "goal": {"x": 6.0, "y": 5.3}})).json()
        await h.sleep(1.0)
        await h.post("/api/v1/teleop", {"linear": 0.0, "angular": 0.2})
        c_now = (await h.get(f"/api/v1/tasks/{c['id']}")).json()
        missing = await h.get("/api/v1/tasks/nope")
        return a_now, cancel, again, c_now, missing

    a_now, cancel, again, c_now, missing = run_app(sim_config, scenario)
    assert a_now["state"] == "canceled" and a_now["reason"] == "preempted"
    assert cancel.status_code == 200 and cancel.json()["state"] == "canceled"
    assert again.status_code == 409
    assert c_now["state"] == "canceled" and c_now["reason"] == "teleop override"
    assert missing.status_code == 404


def test_bad_task_requests(sim_config: Config) -> None:
    async def scenario(h: Harness) -> list:
        return [
            await h.post("/api/v1/tasks", {"type": "navigate", "goal": {"x": 99.0, "y": 5.3}}),
            await h.post("/api/v1/tasks", {"type": "navigate", "location": "moon"}),
            await h.post("/api/v1/tasks", {"type": "navigate"}),
            await h.post("/api/v1/tasks", {"type": "fly", "goal": {"x": 1.0, "y": 1.0}}),
            await h.post("/api/v1/tasks", {"type": "navigate", "goal": {"x": 1.0, "y": "a"}}),
            await h.post("/api/v1/tasks", {"type": "navigate", "goal": {"x": 3.0, "y": 5.3}}, role="detector"),
            await h.post("/api/v1/tasks", {"type": "navigate", "goal": {"x": 3.0, "y": 5.3}, "priority": 500}),
        ]

    off, unknown, neither, fly, typed, detector, prio = run_app(sim_config, scenario)
    assert off.status_code == 422 and "outside the map" in off.json()["error"]["message"]
    assert unknown.status_code == 422 and "unknown location 'moon'" in unknown.json()["error"]["message"]
    assert neither.status_code == 422 and "exactly one of" in neither.json()["error"]["message"]
    assert fly.status_code == 422 and "type" in fly.json()["error"]["message"]
    assert typed.status_code == 422 and "goal.y" in typed.json()["error"]["message"]
    assert detector.status_code == 403
    assert prio.status_code == 422 and "priority" in prio.json()["error"]["message"]


def test_a_goal_in_a_wall_or_too_close_to_it_is_refused_naming_the_cell(sim_config: Config) -> None:
    async def scenario(h: Harness) -> list:
        wall = await h.post("/api/v1/tasks", {"type": "navigate", "goal": {"x": 2.0, "y": 4.5}})
        tight = await h.post("/api/v1/tasks", {"type": "navigate", "goal": {"x": 2.0, "y": 4.7}})
        listed = await h.get("/api/v1/tasks")
        free = await h.post("/api/v1/tasks", {"type": "navigate", "goal": {"x": 2.0, "y": 5.3}})
        return [wall, tight, listed, free]

    wall, tight, listed, free = run_app(sim_config, scenario)
    for answer, what in ((wall, "occupied"), (tight, "too close to an obstacle")):
        assert answer.status_code == 422, answer.text
        message = answer.json()["error"]["message"]
        assert message.startswith("goal.x/y") and "costmap cell (row" in message and what in message, message
    assert listed.json()["tasks"] == []  # nothing was queued
    assert free.status_code == 201
