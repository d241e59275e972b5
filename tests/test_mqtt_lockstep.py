"""The MQTT bridge with the robot in lockstep (the app in virtual time) and a real mosquitto: a command moves the
simulated robot, bad and unallowed ones are answered with the reason; an unreachable broker leaves the robot driving
with the state queue at its bound; a wrong password and a broker signed by another CA are refused; an emergency
raised while the broker is down reaches a subscriber after it restarts; a fall mat sends the robot to its room."""

from __future__ import annotations

import math
import time

from apiharness import Harness, run_app
from conftest import free_port, write_sim_config
from mqttbroker import Listener, auth_broker, broker, certificates, persistent_broker, tls_broker  # noqa: F401

from mobika_server.config import load_config

BASE = "mobika/mobika"
EAST = {"x": 3.5, "y": 5.3, "theta": 0.0}  # 2 m down the corridor the robot starts in, facing it


async def until(h: Harness, pred, real: float = 20.0, virtual: float = 120.0):
    """Advance the robot's time in small steps until ``pred()`` holds, the broker (real time) had ``real`` seconds
    and the robot ``virtual`` seconds."""
    t0, v = time.monotonic(), 0.0
    while time.monotonic() - t0 < real or v < virtual:
        got = pred()
        if got:
            return got
        await h.sleep(0.1)
        v += 0.1
    return pred()


def _mqtt(h: Harness) -> dict:
    return h.robot.components["mqtt"].diagnostics()


def test_a_command_moves_the_robot_and_bad_or_unallowed_ones_are_refused_with_a_reason(tmp_path, broker):
    cfg = load_config(write_sim_config(tmp_path, extra=broker.section(role="tablet")))
    replies = Listener(broker, f"{BASE}/reply")

    def reply(cid):
        return next((h.json() for h in replies.on(f"{BASE}/reply") if h.json()["id"] == cid), None)

    async def scenario(h: Harness) -> dict:
        assert (await h.put("/api/v1/locations/east", EAST)).status_code == 200
        assert await until(h, lambda: _mqtt(h)["announced"] == 1)
        out = {"start": (await h.status())["pose"]}
        bad = {
            "payload": "not json", "command": {"command": "fly", "id": "b1"},
            "location": {"command": "go_to", "location": "attic", "id": "b2"},
            "speed": {"command": "go_to", "location": "east", "speed": 2, "id": "b3"},
            "release": {"command": "release", "id": "r1"},
        }
        for body in bad.values():
            replies.publish(f"{BASE}/command", body)
        out["bad"] = await until(h, lambda: len(replies.on(f"{BASE}/reply")) >= 5 and replies.on(f"{BASE}/reply"))
        out["tasks_after_bad"] = (await h.get("/api/v1/tasks")).json()["tasks"]
        replies.publish(f"{BASE}/command", {"command": "go_to", "location": "east", "id": "g1"})
        out["go"] = await until(h, lambda: reply("g1"))
        tid = out["go"]["result"]["id"]
        out["task"] = await until(h, lambda: h.robot.tasks.get(tid).state.final and h.robot.tasks.get(tid).as_dict())
        out["end"] = (await h.status())["pose"]
        replies.publish(f"{BASE}/command", {"command": "stop", "id": "s1", "reason": "test"})
        out["stop"] = await until(h, lambda: reply("s1"))
        out["status"] = await h.status()
        replies.publish(f"{BASE}/command", {"command": "go_to", "location": "east", "id": "g2"})
        out["latched"] = await until(h, lambda: reply("g2"))
        return out

    try:
        out = run_app(cfg, scenario)
    finally:
        replies.close()
    by_id = {m.json()["id"]: m.json() for m in out["bad"]}
    assert by_id[None]["error"]["code"] == "invalid_request" and by_id[None]["error"]["message"].startswith("payload")
    assert by_id["b1"]["error"]["message"].startswith("command")
    assert by_id["b2"]["ok"] is False and by_id["b2"]["error"] == {
        "code": "invalid_request", "message": "location: unknown location 'attic'"}
    assert by_id["b3"]["error"]["message"].startswith("speed")
    assert by_id["r1"]["error"]["code"] == "forbidden" and "allow_release" in by_id["r1"]["error"]["message"]
    assert out["tasks_after_bad"] == []
    go = out["go"]
    assert go["ok"] is True and go["result"]["type"] == "navigate" and go["result"]["location"] == "east"
    assert out["task"]["state"] == "succeeded", out["task"]
    start, end = out["start"], out["end"]
    assert start["x"] < 2.0 and abs(end["x"] - EAST["x"]) < 0.3 and abs(end["y"] - EAST["y"]) < 0.3, (start, end)
    assert out["stop"]["ok"] is True and out["stop"]["result"] == {"estop": True, "stored": True}
    assert out["status"]["estop"] is True and out["status"]["estop_by"] == "mqtt (tablet)"
    assert out["latched"]["ok"] is False and out["latched"]["error"]["code"] == "conflict", out["latched"]
    after = Listener(broker, f"{BASE}/availability")  # a clean stop said offline itself (retained)
    try:
        assert after.wait(lambda: after.on(f"{BASE}/availability"))
        assert after.on(f"{BASE}/availability")[0].payload == b"offline"
    finally:
        after.close()


def test_an_emergency_raised_while_the_broker_is_down_reaches_staff_after_it_restarts(tmp_path, persistent_broker):
    broker = persistent_broker
    cfg = load_config(write_sim_config(tmp_path, extra=broker.section()))
    staff = Listener(broker, f"{BASE}/emergencies", session="staff-pager")  # QoS 1, a session the broker keeps

    async def scenario(h: Harness) -> dict:
        assert await until(h, lambda: _mqtt(h)["announced"] == 1)
        broker.stop()
        assert await until(h, lambda: not _mqtt(h)["connected"])
        body = {"kind": "help", "source": "call_button_3", "place": {"x": 12.5, "y": 7.3}}
        r = await h.post("/api/v1/emergencies", body, role="sensor")
        assert r.status_code == 201, r.text
        queued = _mqtt(h)["events_queued"]
        broker.start()
        eid = r.json()["id"]
        heard = await until(h, lambda: [m for m in staff.on(f"{BASE}/emergencies") if m.json()["id"] == eid])
        return {"queued": queued, "heard": heard, "mqtt": _mqtt(h)}

    try:
        out = run_app(cfg, scenario)
    finally:
        staff.close()
    assert out["queued"] >= 1 and out["heard"], out
    assert out["heard"][0].json()["source"] == "call_button_3" and out["mqtt"]["announced"] == 2


def test_the_robot_keeps_driving_while_the_broker_is_unreachable_and_a_wrong_password_is_reported(tmp_path,
                                                                                                 auth_broker):
    nobody = f'\n[mqtt]\nhost = "127.0.0.1"\nport = {free_port()}\nstate_interval = 0.2\nstate_queue = 4\n'
    cfg = load_config(write_sim_config(tmp_path, extra=nobody))  # nothing listens there: connections are refused

    async def unreachable(h: Harness) -> dict:
        assert (await h.put("/api/v1/locations/east", EAST)).status_code == 200
        r = await h.post("/api/v1/tasks", {"type": "navigate", "location": "east"})
        assert r.status_code == 201, r.text
        task = await until(h, lambda: (t := h.robot.tasks.get(r.json()["id"])).state.final and t.as_dict(), 0.0, 60.0)
        stop = (await h.post("/api/v1/stop")).json()
        return {"task": task, "mqtt": _mqtt(h), "stop": stop}

    out = run_app(cfg, unreachable)
    assert out["task"]["state"] == "succeeded", out["task"]
    m = out["mqtt"]
    assert m["connected"] is False and m["connects"] == 0 and "refused" in m["last_error"].lower()
    assert m["state_queued"] == 4 and m["state_dropped"] > 0  # bounded: the oldest state went
    assert out["stop"]["stored"] is True

    wrong = auth_broker.section().replace("broker-secret-0123", "wrong-password-000")
    cfg = load_config(write_sim_config(tmp_path, extra=wrong))

    async def refused(h: Harness) -> dict:
        await until(h, lambda: _mqtt(h)["last_error"], 20.0, 0.0)
        return _mqtt(h)

    m = run_app(cfg, refused)
    assert m["connects"] == 0 and "authori" in m["last_error"].lower(), m


def test_a_zigbee2mqtt_fall_mat_message_raises_one_emergency_and_the_robot_goes_there(tmp_path, broker):
    mat = ('\n[[mqtt.sensors]]\nname = "fall_mat_2"\ntopic = "zigbee2mqtt/fall_mat_2"\nmatch = {occupancy = true}\n'
           'kind = "fall"\nlocation = "room_2"\n')
    cfg = load_config(write_sim_config(tmp_path, extra=broker.section() + mat, rates="day"))
    z2m = Listener(broker)
    room_2 = {"x": 7.5, "y": 7.3, "theta": 1.57}

    async def scenario(h: Harness) -> dict:
        assert (await h.put("/api/v1/locations/room_2", room_2)).status_code == 200
        assert await until(h, lambda: _mqtt(h)["announced"] == 1)
        for occupied in (False, True, True):  # as a mat reports: every change, and again with each update
            z2m.publish("zigbee2mqtt/fall_mat_2", {"occupancy": occupied, "battery": 97, "linkquality": 120})
        assert await until(h, lambda: _mqtt(h)["sensor_reports"] == 2)
        emergencies = (await h.get("/api/v1/emergencies")).json()
        near = await until(h, lambda: math.dist((h.robot.pose().x, h.robot.pose().y), (7.5, 7.3)) < 1.0, 0.0, 120.0)
        return {"emergencies": emergencies, "near": near,
                "timeline": (await h.get(f"/api/v1/emergencies/{emergencies[0]['id']}")).json()["timeline"]}

    try:
        out = run_app(cfg, scenario)
    finally:
        z2m.close()
    assert len(out["emergencies"]) == 1, out["emergencies"]
    e = out["emergencies"][0]
    assert (e["kind"], e["source"], e["place"]) == ("fall", "mqtt:fall_mat_2", {"location": "room_2"})
    events = [t["event"] for t in out["timeline"]]
    assert events[:2] == ["reported", "dispatched"] and events.count("merged") == 1, events
    searched = [t["detail"]["place"] for t in out["timeline"] if t["event"] == "searching"]
    assert out["near"] and searched[0] == "room_2", (out["near"], searched)


def test_over_tls_the_broker_is_checked_against_the_ca_and_state_arrives(tmp_path, tls_broker):
    listener = Listener(tls_broker, f"{BASE}/availability", f"{BASE}/battery")
    cfg = load_config(write_sim_config(tmp_path, extra=tls_broker.section(state_interval=0.5)))

    async def scenario(h: Harness) -> dict:
        await until(h, lambda: listener.on(f"{BASE}/battery"))
        return _mqtt(h)

    try:
        m = run_app(cfg, scenario)
    finally:
        listener.close()
    assert m["connects"] == 1 and m["tls"] is True and listener.on(f"{BASE}/battery")
    assert listener.on(f"{BASE}/availability")[0].payload == b"online"
    other_ca = tmp_path / "other"
    other_ca.mkdir()
    wrong = tls_broker.section().replace(str(tls_broker.ca_file), str(certificates(other_ca)))
    cfg = load_config(write_sim_config(tmp_path, extra=wrong))  # a broker this CA did not sign: refused

    async def refused(h: Harness) -> dict:
        await until(h, lambda: _mqtt(h)["last_error"], 20.0, 0.0)
        return _mqtt(h)

    m = run_app(cfg, refused)
    assert m["connects"] == 0 and "certificate verify failed" in m["last_error"], m
