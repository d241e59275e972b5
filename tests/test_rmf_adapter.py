"""The Open-RMF fleet adapter's logic (integrations/rmf) against the real app in lockstep: a fake of RMF's side
records the calls; RMF's frame is the robot's turned by 90° and shifted (the similarity from reference points).
Navigate moves the simulated robot and finishes once; stop cancels; the charger dock docks; an e-stop fails the
command and puts RMF's status to error; a refused command and an unknown action report; a preempting task of the
robot's own is waited for and the command resubmitted; a transport and a reminder action finish once done; status
carries map, pose and battery. The adapter uses an app token with the scopes the README registers."""

from __future__ import annotations

import math
from typing import Any

import httpx
from apiharness import Harness, run_app
from conftest import write_sim_config
from test_residents import ANNA, add_places

from integrations.rmf.client import RobotClient
from integrations.rmf.config import parse_fleet_config
from integrations.rmf.fleet import build_robots, step_fleet
from integrations.rmf.interface import Destination, RobotState
from integrations.rmf.robot import MobikaRobot
from integrations.rmf.transform import Similarity
from mobika_server.autonomy.dock_shape import docked_pose
from mobika_server.config import load_config

TF = Similarity(math.pi / 2, 1.0, (10.0, -2.0))  # RMF -> robot, as the building map's frame differs
CORNERS = [(0.0, 0.0), (20.0, 0.0), (20.0, 10.0), (0.0, 10.0)]  # robot map [m]
EAST = (3.5, 5.3, 0.0)  # 2 m down the corridor the robot starts in, facing along it
ADAPTER_SCOPES = ["robot:read", "tasks:write", "reminders:read", "reminders:write"]  # as the README registers it


class Activity:
    def is_same(self, other: Any) -> bool:
        return other is self


class Execution:
    """RMF's CommandExecution: counts finished() and keeps the schedule overrides."""

    def __init__(self) -> None:
        self.identifier = Activity()
        self.finished_calls = 0
        self.stopped = False  # RMF dropped the command on its side
        self.schedules: list[tuple[str, list[list[float]], float]] = []

    def finished(self) -> None:
        self.finished_calls += 1

    def okay(self) -> bool:
        return self.finished_calls == 0 and not self.stopped

    def override_schedule(self, map: str, path: list[list[float]], hold: float = 0.0) -> None:
        self.schedules.append((map, [list(p) for p in path], hold))


class FakeRmf:
    """The fleet's add_robot and the robot's update handle, recording every call (the fake of ROS, not of the robot)."""

    def __init__(self) -> None:
        self.added: list[tuple[str, RobotState]] = []
        self.updates: list[tuple[RobotState, Any]] = []
        self.statuses: list[str | None] = []
        self.errors: list[str] = []
        self.infos: list[str] = []
        self.replans = 0

    def add_robot(self, name: str, state: RobotState) -> FakeRmf:
        self.added.append((name, state))
        return self

    def update(self, state: RobotState, activity: Any) -> None:
        self.updates.append((state, activity))

    def override_status(self, status: str | None) -> None:
        self.statuses.append(status)

    def log_info(self, text: str) -> None:
        self.infos.append(text)

    def log_error(self, text: str) -> None:
        self.errors.append(text)

    def replan(self) -> None:
        self.replans += 1


def fleet_config(token: str) -> Any:
    rmf = [list(TF.to_rmf(x, y)[:2]) for x, y in CORNERS]
    return parse_fleet_config({"mobika": {
        "update_period": 0.5,
        "robots": {"mobika_1": {"base_url": "http://localhost", "token": token,
                                "charger_dock": "charger_1"}},
        "maps": {"L1": {"robot_map": "care_home",
                        "reference_coordinates": {"rmf": rmf, "robot": [list(p) for p in CORNERS]}}},
    }})


def rmf_destination(x: float, y: float, theta: float, dock: str | None = None) -> Destination:
    rx, ry, ryaw = TF.to_rmf(x, y, theta)
    return Destination("L1", rx, ry, ryaw, dock)


async def start(h: Harness, rmf: FakeRmf) -> MobikaRobot:
    """The adapter's robot over the app itself (ASGI) with an app token of the README's scopes, added to the fake
    fleet by its first update."""
    r = await h.post("/api/v1/apps", {"name": "Open-RMF fleet adapter", "scopes": ADAPTER_SCOPES})
    assert r.status_code == 201, r.text
    token = r.json()["token"]
    client = RobotClient("http://localhost", token, transport=httpx.ASGITransport(app=h.app))
    robot = build_robots(fleet_config(token), {"mobika_1": client})["mobika_1"]
    await h.sleep(1.0)
    await step_fleet([robot], rmf.add_robot)
    assert robot.handle is rmf
    return robot


async def until(h: Harness, robot: MobikaRobot, rmf: FakeRmf, pred, virtual: float = 120.0) -> Any:
    """Run the fleet's update every 0.5 s of robot time until ``pred()`` holds or ``virtual`` seconds passed."""
    t = 0.0
    while t < virtual:
        await step_fleet([robot], rmf.add_robot)
        got = pred()
        if got:
            return got
        await h.sleep(0.5)
        t += 0.5
    return pred()


def _truth(h: Harness) -> dict[str, float]:
    return h.robot.sim_truth()["robot"]


def test_navigate_moves_the_robot_and_finishes_once_and_the_state_carries_map_pose_and_battery(tmp_path) -> None:
    cfg = load_config(write_sim_config(tmp_path, rates="day"))
    rmf, ex = FakeRmf(), Execution()

    async def scenario(h: Harness) -> dict:
        robot = await start(h, rmf)
        out: dict[str, Any] = {"added": rmf.added[0], "truth0": _truth(h)}
        await robot.navigate(rmf_destination(*EAST), ex)
        out["task_id"] = robot.command.task_id
        assert await until(h, robot, rmf, lambda: ex.finished_calls)
        for _ in range(4):  # more updates after the end: finished() is not called again
            await step_fleet([robot], rmf.add_robot)
            await h.sleep(0.5)
        out["task"] = (await h.get(f"/api/v1/tasks/{out['task_id']}")).json()
        out["truth"], out["status"] = _truth(h), await h.status()
        return out

    out = run_app(cfg, scenario)
    name, first = out["added"]
    assert name == "mobika_1" and first.map == "L1"
    t0 = out["truth0"]
    x0, y0, _ = TF.to_rmf(t0["x"], t0["y"], t0["theta"])
    assert math.hypot(first.position[0] - x0, first.position[1] - y0) < 0.1, (first, t0)  # reported in RMF's frame
    assert 0.0 < first.battery_soc <= 1.0
    assert out["task"]["state"] == "succeeded" and out["task"]["type"] == "navigate"
    goal = out["task"]["goal"]
    assert abs(goal["x"] - EAST[0]) < 1e-6 and abs(goal["y"] - EAST[1]) < 1e-6 and abs(goal["theta"]) < 1e-6
    truth = out["truth"]
    assert math.hypot(truth["x"] - EAST[0], truth["y"] - EAST[1]) < 0.3, truth
    assert ex.finished_calls == 1 and rmf.errors == [] and rmf.replans == 0
    running = [a for _, a in rmf.updates if a is not None]
    assert running and all(a is ex.identifier for a in running) and rmf.updates[-1][1] is None
    last = rmf.updates[-1][0]
    lx, ly, lyaw = TF.to_rmf(out["status"]["pose"]["x"], out["status"]["pose"]["y"], out["status"]["pose"]["theta"])
    assert last.map == "L1" and math.hypot(last.position[0] - lx, last.position[1] - ly) < 0.05
    assert abs(last.battery_soc - out["status"]["battery"]["percentage"]) < 0.01
    assert ex.schedules, "the robot's planned path was given to RMF's traffic schedule"
    smap, path, _ = ex.schedules[0]
    ex_, ey_, _ = TF.to_rmf(*EAST)
    assert smap == "L1" and math.hypot(path[-1][0] - ex_, path[-1][1] - ey_) < 0.3, path[-1]


def test_stop_cancels_the_robot_task_without_finishing_and_an_unknown_action_or_refusal_reports(tmp_path) -> None:
    cfg = load_config(write_sim_config(tmp_path, rates="day"))
    rmf, ex, dropped, bad, wall, unknown = FakeRmf(), Execution(), Execution(), Execution(), Execution(), Execution()

    async def scenario(h: Harness) -> dict:
        robot = await start(h, rmf)
        await robot.navigate(rmf_destination(12.0, 5.3, 0.0), ex)
        task_id = robot.command.task_id
        assert await until(h, robot, rmf, lambda: _truth(h)["x"] > 2.5)
        await robot.stop(Activity())  # another activity: ignored
        await robot.stop(ex.identifier)
        await until(h, robot, rmf, lambda: False, virtual=2.0)
        out = {"task": (await h.get(f"/api/v1/tasks/{task_id}")).json(), "status": await h.status()}
        await robot.navigate(rmf_destination(*EAST), dropped)
        dropped_id = robot.command.task_id
        dropped.stopped = True
        await until(h, robot, rmf, lambda: robot.command is None, virtual=2.0)
        out["dropped"] = (await h.get(f"/api/v1/tasks/{dropped_id}")).json()
        await robot.execute_action("transport", {"from": "kitchen", "to": "attic", "item": "tea"}, bad)
        await robot.navigate(Destination("L1", *TF.to_rmf(-5.0, -5.0)), wall)  # off the map
        await robot.execute_action("dance", {}, unknown)
        out["tasks"] = (await h.get("/api/v1/tasks")).json()["tasks"]
        return out

    out = run_app(cfg, scenario)
    assert out["task"]["state"] == "canceled" and out["task"]["reason"] == "canceled by request", out["task"]
    assert ex.finished_calls == 0  # RMF asked for the stop: no finished()
    assert out["dropped"]["state"] == "canceled" and dropped.finished_calls == 0, out["dropped"]
    assert abs(out["status"]["velocity"]["linear"]) < 0.01
    assert bad.finished_calls == wall.finished_calls == unknown.finished_calls == 1
    assert any("transport refused: " in e and "attic" in e for e in rmf.errors), rmf.errors
    assert any("navigate refused" in e and "goal" in e for e in rmf.errors), rmf.errors
    assert any("unknown action 'dance'" in e for e in rmf.errors), rmf.errors
    assert [t["state"] for t in out["tasks"]] == ["canceled", "canceled"]  # nothing else reached the robot


def test_an_estop_fails_the_command_once_and_sets_the_error_status_until_released(tmp_path) -> None:
    cfg = load_config(write_sim_config(tmp_path, rates="day"))
    rmf, ex, latched = FakeRmf(), Execution(), Execution()

    async def scenario(h: Harness) -> dict:
        robot = await start(h, rmf)
        await robot.navigate(rmf_destination(12.0, 5.3, 0.0), ex)
        assert await until(h, robot, rmf, lambda: _truth(h)["x"] > 2.5)
        assert (await h.post("/api/v1/stop", {"reason": "resident in the way"})).status_code == 200
        assert await until(h, robot, rmf, lambda: ex.finished_calls)
        await until(h, robot, rmf, lambda: False, virtual=2.0)
        statuses = list(rmf.statuses)
        await robot.navigate(rmf_destination(*EAST), latched)
        assert (await h.post("/api/v1/stop/release")).status_code == 200
        await until(h, robot, rmf, lambda: False, virtual=1.0)
        return {"statuses": statuses}

    out = run_app(cfg, scenario)
    assert ex.finished_calls == 1
    assert out["statuses"] == ["error"] and rmf.statuses == ["error", None]
    assert any("e-stop latched (resident in the way)" in e for e in rmf.errors), rmf.errors
    assert any("canceled: e-stop" in e for e in rmf.errors), rmf.errors
    assert latched.finished_calls == 1 and any("navigate refused" in e and "e-stop" in e for e in rmf.errors)
    assert rmf.replans == 0  # not while latched: RMF sees the robot in error


def test_the_charger_dock_docks_and_a_preempting_task_is_waited_for_then_resubmitted(tmp_path) -> None:
    cfg = load_config(write_sim_config(tmp_path, rates="day"))
    rmf, dock_ex, nav_ex = FakeRmf(), Execution(), Execution()

    async def scenario(h: Harness) -> dict:
        dock = h.robot.backends.simulator.world.docks[0].pose
        home = docked_pose(dock)
        r = await h.put("/api/v1/locations/charger", {"x": home.x, "y": home.y, "theta": home.theta})
        assert r.status_code == 200, r.text
        robot = await start(h, rmf)
        await robot.navigate(rmf_destination(home.x, home.y, home.theta, dock="charger_1"), dock_ex)
        dock_task = robot.command.task_id
        assert await until(h, robot, rmf, lambda: dock_ex.finished_calls, virtual=240.0)
        out: dict[str, Any] = {"dock": (await h.get(f"/api/v1/tasks/{dock_task}")).json(), "docked": await h.status()}
        await robot.navigate(rmf_destination(*EAST), nav_ex)
        first = robot.command.task_id
        assert await until(h, robot, rmf, lambda: h.robot.tasks.get(first).state.value == "running")
        r = await h.post("/api/v1/tasks", {"type": "navigate", "goal": {"x": 2.5, "y": 5.3, "theta": 0.0},
                                           "priority": 90})  # the robot's own business comes first
        assert r.status_code == 201, r.text
        assert await until(h, robot, rmf, lambda: nav_ex.finished_calls, virtual=240.0)
        out["first"] = (await h.get(f"/api/v1/tasks/{first}")).json()
        out["own"] = (await h.get(f"/api/v1/tasks/{r.json()['id']}")).json()
        out["tasks"] = (await h.get("/api/v1/tasks")).json()["tasks"]
        out["truth"] = _truth(h)
        return out

    out = run_app(cfg, scenario)
    assert out["dock"]["type"] == "dock" and out["dock"]["state"] == "succeeded", out["dock"]
    assert out["docked"]["battery"]["charging"] is True
    assert dock_ex.finished_calls == 1
    assert out["first"]["state"] == "canceled" and out["first"]["reason"] == "preempted"
    assert out["own"]["state"] == "succeeded"
    resubmitted = out["tasks"][0]
    assert resubmitted["type"] == "navigate" and resubmitted["state"] == "succeeded"
    assert resubmitted["id"] not in (out["first"]["id"], out["own"]["id"])
    assert nav_ex.finished_calls == 1 and rmf.errors == [], rmf.errors
    assert math.hypot(out["truth"]["x"] - EAST[0], out["truth"]["y"] - EAST[1]) < 0.3
    assert any("preempted" in i for i in rmf.infos), rmf.infos


def test_care_actions_transport_and_a_reminder_finish_once_when_done_and_bad_ones_are_refused(tmp_path) -> None:
    # a resident searched for is looked for turning fast; a transport's item shown for 5 s is handed over
    fast = "[reminders]\nlook_around_speed = 1.5\n[services.transport]\nreask_interval = 5.0\n"
    cfg = load_config(write_sim_config(tmp_path, extra=fast, rates="day"))
    rmf, carry, remind, unknown_field, nobody = FakeRmf(), Execution(), Execution(), Execution(), Execution()

    async def answer_when_asked(h: Harness, robot: MobikaRobot, task_id: str) -> bool:
        r = await h.post(f"/api/v1/services/tasks/{task_id}/answer", {"answer": "loaded"}, role="tablet")
        return r.status_code == 200

    async def scenario(h: Harness) -> dict:
        await add_places(h)
        for name, (x, y) in (("kitchen", EAST[:2]), ("hall", (8.0, 5.3))):
            assert (await h.put(f"/api/v1/locations/{name}", {"x": x, "y": y, "theta": 0.0})).status_code == 200
        assert (await h.post("/api/v1/residents", ANNA)).status_code == 201
        robot = await start(h, rmf)
        await robot.execute_action("transport", {"from": "kitchen", "to": "hall", "item": "tea",
                                                 "needs_confirmation": False}, carry)
        transport = robot.command.task_id
        loaded = False
        for _ in range(240):
            loaded = loaded or await answer_when_asked(h, robot, transport)
            if carry.finished_calls:
                break
            await until(h, robot, rmf, lambda: False, virtual=0.5)
        out: dict[str, Any] = {"loaded": loaded, "transport": (await h.get(f"/api/v1/tasks/{transport}")).json()}
        await robot.execute_action("reminder", {"resident_id": "anna", "title": "Water", "when": "now"}, unknown_field)
        await robot.execute_action("reminder", {"resident_id": "nobody", "title": "Water"}, nobody)
        await robot.execute_action("reminder", {"resident_id": "anna", "title": "Water", "text": "A glass of water"},
                                   remind)
        _, rid = robot.command.reminder

        async def occurrence() -> dict:
            found = (await h.get("/api/v1/reminders/occurrences?resident=anna")).json()
            return next((o for o in found if o["reminder_id"] == rid), {})

        for _ in range(600):
            if (await occurrence()).get("state") not in (None, "scheduled", "delivering"):
                break
            await until(h, robot, rmf, lambda: False, virtual=0.5)
        out["shown"] = await occurrence()
        out["finished_while_shown"] = remind.finished_calls
        r = await h.post(f"/api/v1/reminders/occurrences/{out['shown']['id']}/confirm", role="tablet")
        assert r.status_code == 200, r.text
        await until(h, robot, rmf, lambda: remind.finished_calls, virtual=5.0)
        await until(h, robot, rmf, lambda: False, virtual=2.0)
        out["tasks"] = (await h.get("/api/v1/tasks")).json()["tasks"]
        return out

    out = run_app(cfg, scenario)
    assert out["loaded"] and out["transport"]["state"] == "succeeded", out["transport"]
    assert carry.finished_calls == 1
    assert unknown_field.finished_calls == nobody.finished_calls == 1
    assert any("reminder: unknown field 'when'" in e for e in rmf.errors), rmf.errors
    assert any("reminder refused: resident_id" in e for e in rmf.errors), rmf.errors
    assert out["shown"]["state"] == "shown" and out["finished_while_shown"] == 0, (out["shown"], rmf.errors)
    assert remind.finished_calls == 1
    assert [t["state"] for t in out["tasks"] if t["type"] == "reminder"] == ["succeeded"]
    assert len(rmf.errors) == 2, rmf.errors
