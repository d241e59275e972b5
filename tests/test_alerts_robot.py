"""The robot raises alerts itself: robot stuck and localization lost from the events topic, battery critical and
device faults from its status (debounced, resolved by the robot when the condition clears)."""

from __future__ import annotations

import asyncio

from alerts_receivers import EPOCH, light_config
from apiharness import run_app
from conftest import TOKEN_ENV
from test_hil import hil_config, wait_for

from mobika_server.care.alerts.conditions import HealthWatch, from_event
from mobika_server.config import load_config
from mobika_server.runtime import Robot


def _status(pct: float | None, charging: bool = False, fault: str | None = None) -> dict:
    battery = None if pct is None else {"percentage": pct, "voltage": 24.0, "charging": charging}
    return {"battery": battery, "axis": {"fault": fault}}


def test_health_watch_raises_after_its_delay_and_resolves_with_hysteresis():
    w = HealthWatch(fault_after=5.0, clear_after=10.0, critical=0.10, clear=0.15)
    ok = {"drive": {"status": "ok", "error": None}}
    bad = {"drive": {"status": "error", "error": "DeviceError: port lost"}}
    assert w.update(_status(0.5), ok, 0.0) == ([], [])
    raised, _ = w.update(_status(0.09), bad, 1.0)
    assert [s.dedupe_key for s in raised] == ["battery_critical"] and raised[0].severity == "critical"
    assert w.update(_status(0.12), bad, 5.9) == ([], [])  # still critical below 15 %; the fault not 5 s old yet
    raised, _ = w.update(_status(0.12), bad, 6.0)
    assert [(s.dedupe_key, s.message) for s in raised] == [("device_fault:drive", "device fault: drive: DeviceError: port lost")]
    assert w.update(_status(0.2), ok, 7.0) == ([], [])
    assert w.update(_status(0.2), bad, 8.0) == ([], [])  # back in error: the clear timer restarts
    assert w.update(_status(0.2), ok, 9.0) == ([], [])
    assert w.update(_status(0.2), ok, 17.0) == ([], ["battery_critical"])  # 10 s above 15 %
    assert w.update(_status(0.2), ok, 18.9) == ([], [])
    assert w.update(_status(0.2), ok, 19.0) == ([], ["device_fault:drive"])  # 10 s without error
    raised, _ = w.update(_status(0.05, charging=True, fault="GRBL is in alarm: home again"), ok, 20.0)
    assert raised == []  # charging: not critical; the axis fault waits for fault_after
    raised, _ = w.update(_status(0.05, charging=True, fault="GRBL is in alarm: home again"), ok, 25.0)
    assert [s.dedupe_key for s in raised] == ["device_fault:axis"]


def test_a_condition_open_from_before_a_restart_resolves_once_it_is_gone():
    w = HealthWatch(fault_after=5.0, clear_after=10.0, critical=0.10, clear=0.15)
    assert w.watches("battery_critical") and w.watches("device_fault:lidar") and not w.watches("reminder:7")
    w.seed("device_fault:lidar")
    w.seed("battery_critical")
    ok = {"lidar": {"status": "ok", "error": None}}
    assert w.update(_status(0.12), ok, 0.0) == ([], [])  # battery still below 15 %: not raised again
    assert w.update(_status(0.12), ok, 10.0) == ([], ["device_fault:lidar"])
    assert w.update(_status(0.5), ok, 11.0) == ([], [])
    assert w.update(_status(0.5), ok, 21.0) == ([], ["battery_critical"])


def test_events_that_raise_alerts():
    stuck = from_event({"kind": "robot_stuck", "detail": "recoveries exhausted", "pose": {"x": 1.5, "y": -2.0}, "task": {"id": "t1"}})
    assert (stuck.kind, stuck.place, stuck.dedupe_key) == ("robot_stuck", {"x": 1.5, "y": -2.0}, "robot_stuck")
    assert stuck.message == "robot stuck: recoveries exhausted (task t1)"
    lost = from_event({"kind": "task", "task": {"id": "t2", "type": "navigate", "state": "failed", "reason": "localization lost"}})
    assert (lost.kind, lost.dedupe_key, lost.message) == ("localization_lost", "localization_lost:t2", "localization lost during navigate task t2")
    for other in ({"kind": "task", "task": {"state": "failed", "reason": "blocked"}}, {"kind": "x"}, "text", None):
        assert from_event(other) is None


def test_stuck_and_localization_notices_and_the_simulated_battery_raise_alerts(tmp_path):
    extra = "[alerts]\nbattery_critical = 0.2\nbattery_clear = 0.25\n"
    cfg = load_config(light_config(tmp_path, extra, sim_extra="battery_start = 0.2001"))

    async def scenario(h):
        h.robot.hub.publish("events", {"kind": "robot_stuck", "detail": "no progress", "task": {"id": "a"}})
        h.robot.hub.publish("events", {"kind": "robot_stuck", "detail": "no progress again", "task": {"id": "a"}})
        h.robot.hub.publish("events", {"kind": "task", "task": {"id": "b", "type": "navigate", "state": "failed", "reason": "localization lost"}})
        await h.sleep(1.0)
        first = (await h.get("/api/v1/alerts")).json()
        await h.sleep(30.0)  # 12 W idle drain of 360 Wh takes the battery below 20 % after about 11 s
        return first, (await h.get("/api/v1/alerts?kind=battery_critical")).json(), (await h.status())["battery"]

    first, battery, status = run_app(cfg, scenario, epoch=EPOCH)
    assert sorted((a["kind"], a["message"]) for a in first) == [
        ("localization_lost", "localization lost during navigate task b"),
        ("robot_stuck", "robot stuck: no progress (task a)"),
    ]
    stuck = next(a for a in first if a["kind"] == "robot_stuck")
    assert stuck["source"] == "robot" and set(stuck["place"]) == {"x", "y"}  # the robot's pose when it got stuck
    assert status["percentage"] < 0.2
    assert len(battery) == 1 and battery[0]["severity"] == "critical" and battery[0]["state"] == "open"
    assert battery[0]["message"].startswith("battery critical: 20 % (") and battery[0]["message"].endswith("V), not charging")


def test_a_device_in_error_raises_a_device_fault_that_resolves_when_it_recovers(tmp_path):
    hil_config(tmp_path)
    text = (tmp_path / "hil.toml").read_text() + "\n[alerts]\nfault_after = 0.5\nclear_after = 1.0\nwatch_interval = 0.2\n"
    (tmp_path / "hil.toml").write_text(text)
    cfg = load_config(tmp_path / "hil.toml")

    async def main() -> tuple[list, list]:
        robot = Robot(cfg, environ=TOKEN_ENV)
        await robot.start()
        try:
            alerts = robot.components["alerts"]
            assert await wait_for(lambda: robot.backends.drive.status == "ok", 10.0)
            robot.backends.emulators.items["arduino"].vanish()

            async def faults(state: str) -> list:
                return [a for a in await alerts.list([state], ["device_fault"], None)]

            for _ in range(100):
                if any(a["dedupe_key"] == "device_fault:drive" for a in await faults("open")):
                    break
                await asyncio.sleep(0.05)
            raised = await faults("open")
            robot.backends.emulators.items["arduino"].reappear()
            for _ in range(200):
                if not await faults("open"):
                    break
                await asyncio.sleep(0.05)
            return raised, await faults("resolved")
        finally:
            await robot.stop()

    raised, resolved = asyncio.run(main())
    # drive, bumper and battery share the base board: one alert each, no duplicates
    keys = sorted(a["dedupe_key"] for a in raised)
    assert "device_fault:drive" in keys and len(keys) == len(set(keys)) and set(keys) <= {
        "device_fault:drive", "device_fault:bumper", "device_fault:battery"
    }
    assert all("cannot open" in a["message"] or "not connected" in a["message"] for a in raised)
    assert sorted(a["id"] for a in resolved) == sorted(a["id"] for a in raised)
    assert {a["resolved_by"] for a in resolved} == {"robot: condition cleared"}
