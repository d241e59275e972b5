"""kill -9 at random points of a latch / release / task sequence against the real daemon: no restart releases the
e-stop, no accepted task is lost or resumed, nothing moves after the restart."""

import math
import random
import threading
import time
from pathlib import Path

import httpx
from conftest import auth, write_sim_config
from daemon import Daemon

FAR_GOALS = ({"x": 10.5, "y": 5.3, "theta": 0.0}, {"x": 3.5, "y": 5.3, "theta": 3.14})
OPS = ("latch", "release", "task", "task")


def _request(d: Daemon, op: str, step: int) -> httpx.Response:
    if op == "latch":
        return httpx.post(d.base + "/api/v1/stop", json={"reason": f"step {step}"}, headers=auth("operator"))
    if op == "release":
        return httpx.post(d.base + "/api/v1/stop/release", headers=auth("operator"))
    body = {"type": "navigate", "goal": FAR_GOALS[step % 2]}
    return httpx.post(d.base + "/api/v1/tasks", json=body, headers=auth("tablet"))


def _status(d: Daemon) -> dict:
    return httpx.get(d.base + "/api/v1/status", headers=auth("operator")).json()


def _truth(d: Daemon) -> dict:
    return httpx.get(d.base + "/api/v1/sim/truth", headers=auth("operator")).json()["robot"]


def _sequence(d: Daemon, rng: random.Random) -> dict:
    """Run a random sequence, kill -9 at a random point (between requests or during one); what the client knew."""
    known = {"latched": _status(d)["estop"], "open_tasks": set(), "in_flight": None}
    for step in range(rng.randint(1, 6)):
        op = rng.choice(OPS)
        r = _request(d, op, step)
        if op == "latch":
            known["latched"], known["open_tasks"] = True, set()  # the latch cancels every task
        elif op == "release":
            known["latched"] = False
        elif r.status_code == 201:
            assert not known["latched"], r.text
            known["open_tasks"].add(r.json()["id"])
        else:
            assert r.status_code == 409 and known["latched"], r.text
        time.sleep(rng.uniform(0.0, 0.3))
    if rng.random() < 0.5:  # killed while a request is on its way
        known["in_flight"] = op = rng.choice(OPS)
        sender = threading.Thread(target=lambda: _swallow(d, op))
        sender.start()
        time.sleep(rng.uniform(0.0, 0.03))
        d.kill()
        sender.join()
    else:
        d.kill()
    return known


def _swallow(d: Daemon, op: str) -> None:
    try:
        _request(d, op, 99)
    except httpx.HTTPError:
        pass


def _check_restart(d: Daemon, known: dict, latched_after_kill: bool | None) -> None:
    """The restarted daemon: latched as expected, accepted tasks recorded as interrupted, no motion."""
    status, start = _status(d), _truth(d)
    tasks = {t["id"]: t for t in httpx.get(d.base + "/api/v1/tasks", headers=auth("operator")).json()["tasks"]}
    time.sleep(1.0)
    end, later = _truth(d), _status(d)
    in_flight = known["in_flight"]
    if latched_after_kill is not None:  # start_latched = 'unclean': every kill latches
        assert status["estop"] is latched_after_kill, status
    elif in_flight not in ("latch", "release"):
        assert status["estop"] is known["latched"], (known, status)  # the stored latch, exactly
    elif in_flight == "latch":
        assert status["estop"] or not known["latched"], (known, status)
    if in_flight != "latch":
        for task_id in known["open_tasks"]:  # accepted and still open when killed: recorded, not resumed
            assert tasks[task_id]["state"] == "canceled" and tasks[task_id]["reason"] == "interrupted by restart"
    assert all(t["state"] not in ("running", "queued") for t in tasks.values()), tasks
    assert status["task"] is None and later["task"] is None
    assert math.hypot(end["x"] - start["x"], end["y"] - start["y"]) < 0.01, (start, end)


def _rounds(config: Path, seed: int, rounds: int, latched_after_kill: bool | None) -> None:
    rng, known = random.Random(seed), None
    for _ in range(rounds + 1):
        d = Daemon(config)
        try:
            if known is not None:
                _check_restart(d, known, latched_after_kill)
        except BaseException:
            d.stop()
            raise
        if _ == rounds:
            d.stop()
            return
        known = _sequence(d, rng)


def test_kill_9_at_random_points_never_releases_the_latch_nor_loses_or_resumes_a_task(tmp_path: Path) -> None:
    _rounds(write_sim_config(tmp_path, extra="[safety]\nstart_latched = 'never'", rates="day"), 22, 5, None)


def test_with_the_default_every_kill_9_comes_back_latched(tmp_path: Path) -> None:
    _rounds(write_sim_config(tmp_path, rates="day"), 23, 2, True)
