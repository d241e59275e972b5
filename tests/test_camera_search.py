"""With the camera detector (the default) a reminder's resident out of view is searched for, place by place."""

import math

from apiharness import Harness, run_app
from conftest import write_sim_config
from test_reminders import EPOCH, FAST_LOOK, reminder
from test_residents import ANNA, add_places

from mobika_server.config import load_config


def test_the_robot_searches_the_residents_room_then_the_lounge_and_sees_her_only_there(tmp_path):
    # Anna sits on the group room's sofa; the robot starts in the corridor, where its camera does not see her
    cfg = load_config(write_sim_config(tmp_path, extra=FAST_LOOK, rates="day"))

    async def scenario(h: Harness) -> dict:
        await add_places(h)
        await h.post("/api/v1/residents", ANNA)
        await h.post("/api/v1/reminders", reminder())
        log = []
        for _ in range(240):
            await h.sleep(0.5)
            tracks = {t["id"] for t in (await h.get("/api/v1/persons")).json()["persons"]}
            tasks = [t for t in (await h.get("/api/v1/tasks")).json()["tasks"] if t["type"] == "reminder"]
            progress = tasks[-1]["progress"] if tasks else None
            log.append((progress, "resident_anna" in tracks, h.robot.sim_truth()))
            if "resident_anna" in tracks and progress is not None:
                break
        return {"log": log}

    log = run_app(cfg, scenario, epoch=EPOCH)["log"]
    progress, seen, truth = log[-1]
    assert seen and progress is not None, log[-1]
    assert not any(s for _, s, _ in log[:-1])  # never seen before: from the corridor and in her room she is hidden
    looked = [p["place"] for p, _, _ in log if p is not None and p["phase"] == "look"]
    assert looked and set(looked) == {"room_1"}  # looked around in her room first (her home place), not there
    assert progress["searched"] == ["room_1", "lounge"], progress  # then went on to her usual place and saw her
    anna = next(p for p in truth["persons"] if p["id"] == "resident_anna")
    robot = truth["robot"]
    assert math.hypot(robot["x"] - anna["x"], robot["y"] - anna["y"]) <= 6.0  # within the camera's range
    assert robot["y"] < 6.1  # out of her room (north of the corridor wall at y = 6.1), at the lounge
