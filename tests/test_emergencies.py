"""Emergencies through the API in lockstep: validation and roles, merging, the response beside a fallen person,
the dialogue and the alerts, staff on site, the robot's return; a false alarm ends as "nobody found"."""

import math

from apiharness import Harness, run_app
from conftest import write_sim_config

from mobika_server.config import load_config
from mobika_server.sim.world import SimPerson

PLACES = {
    "home": {"x": 1.0, "y": 5.3, "theta": 0.0},
    "room_1": {"x": 2.5, "y": 7.3, "theta": 1.57},
    "room_2": {"x": 7.5, "y": 7.3, "theta": 1.57},
    "room_3": {"x": 12.5, "y": 7.3, "theta": 1.57},
}
FAST = "[emergencies]\nanswer_timeout = 5.0\nconfirm_timeout = 5.0\nsearch_adjacent = 1\nlook_around_speed = 1.2\n"
# the rates a long scenario runs at (as eval care): lidar 2 Hz, depth 1 Hz, control 10 Hz (navigation still sound)
RATES = ("[lidar]\nrate = 2.0\n[camera]\nrate = 1.0\n[approach_task]\nrate = 10.0\n",
         'physics_rate = 20.0\n[sim.detector]\nrate = 2.0\n', "control_rate = 10.0\n")
OTTO = SimPerson("fallen_otto", 6.75, 8.3, math.pi / 2, "lying")  # beside bed_2, head towards the bedside box


async def add_places(h: Harness) -> None:
    for name, pose in PLACES.items():
        assert (await h.put(f"/api/v1/locations/{name}", pose)).status_code == 200


async def wait_state(h: Harness, eid: str, states: set, seconds: float) -> dict:
    for _ in range(int(seconds * 2)):
        e = (await h.get(f"/api/v1/emergencies/{eid}")).json()
        if e["state"] in states:
            return e
        await h.sleep(0.5)
    return e


def test_reports_are_validated_by_field_and_role_and_two_reports_of_one_fall_merge(tmp_path):
    cfg = load_config(write_sim_config(tmp_path, extra=FAST))

    async def scenario(h: Harness) -> dict:
        await add_places(h)
        good = {"kind": "sensor", "source": "fall_mat_2", "place": {"location": "room_2"}}
        bad = {
            "kind": {**good, "kind": "flood"},
            "place.location": {**good, "place": {"location": "attic"}},
            "place": {**good, "place": {"x": 1.0}},
            "resident_id": {**good, "resident_id": "nobody"},
            "stamp": {**good, "stamp": 4e9},
            "colour": {**good, "colour": "red"},
            "source": {**good, "source": ""},
        }
        out = {k: await h.post("/api/v1/emergencies", body, role="sensor") for k, body in bad.items()}
        out["nothing"] = await h.post("/api/v1/emergencies", {"kind": "fall", "source": "x"}, role="sensor")
        out["listed_before"] = (await h.get("/api/v1/emergencies")).json()
        out["first"] = await h.post("/api/v1/emergencies", good, role="sensor")
        eid = out["first"].json()["id"]
        near = {"kind": "fall", "source": "detector", "place": {"x": 7.2, "y": 8.0}}
        out["second"] = await h.post("/api/v1/emergencies", near, role="detector")
        far = {"kind": "help", "source": "op", "place": {"location": "room_3"}}
        out["app_post"] = await h.post("/api/v1/emergencies", far, role="app")
        out["sensor_get"] = await h.get("/api/v1/emergencies", role="sensor")
        out["sensor_status"] = await h.get("/api/v1/status", role="sensor")
        out["sensor_answer"] = await h.post(f"/api/v1/emergencies/{eid}/answer", {"answer": "yes"}, role="sensor")
        out["app_get"] = await h.get(f"/api/v1/emergencies/{eid}", role="app")
        out["no_question"] = await h.post(f"/api/v1/emergencies/{eid}/answer", {"answer": "yes"}, role="tablet")
        out["bad_answer"] = await h.post(f"/api/v1/emergencies/{eid}/answer", {"answer": "maybe"}, role="tablet")
        out["tablet_on_site"] = await h.post(f"/api/v1/emergencies/{eid}/on_site", role="tablet")
        out["missing"] = await h.get("/api/v1/emergencies/nope")
        out["open"] = (await h.get("/api/v1/emergencies?state=open")).json()
        out["closed"] = (await h.get("/api/v1/emergencies?state=closed")).json()
        out["bad_state"] = await h.get("/api/v1/emergencies?state=maybe")
        await h.sleep(1.0)
        out["tasks"] = (await h.get("/api/v1/tasks")).json()["tasks"]
        await h.drive(0.0, 0.3, 0.4)  # staff take over with teleop: it wins, and staff are alerted at once
        await h.sleep(1.0)
        out["teleop"] = (await h.get(f"/api/v1/emergencies/{eid}")).json()
        out["estop"] = await h.post("/api/v1/stop")
        out["help"] = await h.post("/api/v1/emergencies", {"kind": "help", "source": "tablet"}, role="tablet")
        await h.sleep(1.0)
        out["help_after"] = (await h.get(f"/api/v1/emergencies/{out['help'].json()['id']}")).json()
        out["alerts"] = (await h.get("/api/v1/alerts")).json()
        return out

    out = run_app(cfg, scenario)
    for field in ("kind", "place.location", "place", "resident_id", "stamp", "colour", "source"):
        r = out[field]
        assert r.status_code == 422, (field, r.text)
        assert field.split(".")[0] in r.json()["error"]["message"], (field, r.text)
    assert out["nothing"].status_code == 422 and "place" in out["nothing"].json()["error"]["message"]
    assert out["listed_before"] == []
    first = out["first"].json()
    assert out["first"].status_code == 201 and first["state"] == "dispatched" and first["dialogue"] is None
    assert first["place"] == {"location": "room_2"} and first["kind"] == "sensor" and first["source"] == "fall_mat_2"
    assert [e["event"] for e in first["timeline"]] == ["reported", "dispatched", "alert"]  # a sensor pages at once
    second = out["second"].json()
    assert out["second"].status_code == 200 and second["id"] == first["id"]
    assert second["timeline"][-1]["event"] == "merged" and second["timeline"][-1]["detail"]["source"] == "detector"
    assert out["app_post"].status_code == 403 and out["sensor_get"].status_code == 403
    assert out["sensor_status"].status_code == 403 and out["sensor_answer"].status_code == 403
    assert out["tablet_on_site"].status_code == 403
    assert out["app_get"].status_code == 200 and out["app_get"].json()["id"] == first["id"]
    assert out["no_question"].status_code == 409
    assert out["bad_answer"].status_code == 422 and "answer" in out["bad_answer"].json()["error"]["message"]
    assert out["missing"].status_code == 404
    assert [e["id"] for e in out["open"]] == [first["id"]] and out["closed"] == []
    assert out["bad_state"].status_code == 422
    task = next(t for t in out["tasks"] if t["type"] == "emergency")
    assert task["priority"] == 200 and task["state"] == "running" and task["emergency_id"] == first["id"]
    teleop = out["teleop"]
    ended = next(e for e in teleop["timeline"] if e["event"] == "task_ended")
    assert ended["detail"]["reason"] == "teleop override" and teleop["state"] == "help_called"
    alerts = {str(a["id"]): a for a in out["alerts"]}
    assert alerts[teleop["alert_id"]]["severity"] == "critical"
    assert "the robot did not get there (teleop override)" in alerts[teleop["alert_id"]]["message"]
    assert out["estop"].status_code == 200
    help_ = out["help"].json()
    assert out["help"].status_code == 201 and set(help_["place"]) == {"x", "y"}  # the tablet: where the robot is
    after = out["help_after"]
    assert [e["event"] for e in after["timeline"]][:2] == ["reported", "not_dispatched"]
    assert "robot_cannot_respond" in [e["event"] for e in after["timeline"]]
    assert alerts[after["alert_id"]]["kind"] == "help" and "e-stop" in alerts[after["alert_id"]]["message"]


def test_the_robot_goes_to_a_fallen_person_asks_calls_staff_stays_until_on_site_and_a_false_alarm_finds_nobody(tmp_path):
    cfg = load_config(write_sim_config(tmp_path, extra=FAST + RATES[0], sim_extra=RATES[1], server_extra=RATES[2]))

    async def scenario(h: Harness) -> dict:
        topic = h.robot.hub.subscribe("emergencies", 512)
        await add_places(h)
        h.robot.backends.simulator.world.add_person(OTTO)
        await h.sleep(1.0)
        r = await h.post("/api/v1/emergencies", {"kind": "sensor", "source": "fall_mat_2", "place": {"location": "room_2"}},
                         role="sensor")
        eid = r.json()["id"]
        out = {"asking": await wait_state(h, eid, {"asking"}, 120)}
        await h.sleep(3.0)  # the tablet travels down
        out["truth"] = h.robot.sim_truth()
        out["axis"] = h.robot.axis_state()
        out["no"] = (await h.post(f"/api/v1/emergencies/{eid}/answer", {"answer": "no"}, role="tablet")).json()
        out["called"] = await wait_state(h, eid, {"help_called"}, 20)
        await h.sleep(10.0)
        out["staying"] = h.robot.sim_truth()["robot"]
        out["alerts"] = (await h.get("/api/v1/alerts")).json()
        out["on_site"] = (await h.post(f"/api/v1/emergencies/{eid}/on_site")).json()
        for _ in range(120):
            await h.sleep(0.5)
            task = next(t for t in (await h.get("/api/v1/tasks")).json()["tasks"] if t["type"] == "emergency")
            if task["state"] != "running":
                break
        out["task"], out["home"] = task, h.robot.sim_truth()["robot"]
        out["resolved"] = (await h.post(f"/api/v1/emergencies/{eid}/resolve")).json()
        out["alert_after"] = (await h.get(f"/api/v1/alerts/{out['resolved']['alert_id']}")).json()
        await h.sleep(1.0)
        out["final"] = (await h.get(f"/api/v1/emergencies/{eid}")).json()
        h.robot.backends.simulator.world.remove_person(OTTO.id)
        await h.sleep(3.0)
        r = await h.post("/api/v1/emergencies", {"kind": "sensor", "source": "door_3", "place": {"location": "room_3"}},
                         role="sensor")
        out["false"] = await wait_state(h, r.json()["id"], {"nobody_found"}, 200)
        out["alerts_end"] = (await h.get("/api/v1/alerts")).json()
        out["published"] = topic.queue.qsize()
        return out

    out = run_app(cfg, scenario)
    asking = out["asking"]
    assert asking["state"] == "asking", asking
    assert asking["dialogue"]["state"] == "asking" and asking["dialogue"]["question"] == "need_help"
    assert 0 < asking["dialogue"]["seconds_left"] <= 5.0
    events = [e["event"] for e in asking["timeline"]]
    assert events[:3] == ["reported", "dispatched", "alert"] and events[-3:] == ["arrived", "tablet", "asked"], events
    assert asking["alert_id"] is not None  # a stationary sensor pages staff at the report; the robot still asks
    robot = out["truth"]["robot"]
    head = (OTTO.x, OTTO.y + 0.75)
    assert math.hypot(robot["x"] - head[0], robot["y"] - head[1]) < 1.5, robot
    assert abs(out["axis"].height - cfg.axis.presets.lying) < 0.01
    tablet = next(x["detail"] for x in asking["timeline"] if x["event"] == "tablet")  # what the axis reported
    assert abs(tablet["height"] - cfg.axis.presets.lying) < 0.01 and tablet["moving"] is False, tablet
    assert tablet["target"] == cfg.axis.presets.lying and tablet["waited_s"] > 0.5, tablet  # asked once it got there
    assert out["no"]["dialogue"]["state"] == "confirming" and out["no"]["dialogue"]["question"] == "confirm_no"
    called = out["called"]
    assert called["state"] == "help_called" and called["dialogue"]["state"] == "timed_out"
    assert called["alert_id"] is not None
    alert = next(a for a in out["alerts"] if str(a["id"]) == called["alert_id"])
    assert alert["kind"] == "fall" and alert["severity"] == "critical" and alert["place"] == {"location": "room_2"}
    staying = out["staying"]
    assert math.hypot(staying["x"] - robot["x"], staying["y"] - robot["y"]) < 0.1  # stays beside the person
    assert out["on_site"]["state"] == "staff_on_site"
    assert out["task"]["state"] == "succeeded", out["task"]
    home = out["home"]
    assert math.hypot(home["x"] - 1.0, home["y"] - 5.3) < 0.3, home
    assert out["resolved"]["state"] == "resolved" and out["alert_after"]["state"] == "resolved"
    final = [e["event"] for e in out["final"]["timeline"]]
    for event in ("answered", "timed_out", "alert", "staff_on_site", "returning", "returned", "resolved"):
        assert event in final, (event, final)
    false = out["false"]
    assert false["state"] == "nobody_found", false
    searched = [e["detail"]["place"] for e in false["timeline"] if e["event"] == "searching"]
    assert searched == ["room_3", "room_2"]
    nobody = next(a for a in out["alerts_end"] if str(a["id"]) == false["alert_id"])
    # the page at the report stays critical; "nobody found" is added to it, never a second, milder alert
    assert nobody["kind"] == "fall" and nobody["severity"] == "critical", nobody
    assert nobody["message"].startswith("someone, sensor at room_3: reported by door_3"), nobody
    assert "nobody found at room_3 (searched room_3, room_2): please check in person" in nobody["message"], nobody
    assert not [a for a in out["alerts_end"] if a["kind"] == "emergency"], out["alerts_end"]
    assert out["published"] > 10


def test_help_pressed_on_the_tablet_with_nobody_in_view_calls_staff_and_the_robot_stays(tmp_path):
    cfg = load_config(write_sim_config(tmp_path, extra=FAST + RATES[0], sim_extra=RATES[1], server_extra=RATES[2]))

    async def scenario(h: Harness) -> dict:
        await add_places(h)
        await h.sleep(1.0)
        out = {"start": h.robot.sim_truth()["robot"], "persons": h.robot.persons.tracks()}
        r = await h.post("/api/v1/emergencies", {"kind": "help", "source": "tablet"}, role="tablet")
        eid = r.json()["id"]
        out["at_press"] = (await h.get(f"/api/v1/alerts")).json()  # staff are called at the press
        await h.sleep(8.0)
        out["called"] = (await h.get(f"/api/v1/emergencies/{eid}")).json()
        out["staying"] = h.robot.sim_truth()["robot"]
        out["alerts"] = (await h.get("/api/v1/alerts")).json()
        out["on_site"] = (await h.post(f"/api/v1/emergencies/{eid}/on_site")).json()
        for _ in range(60):
            await h.sleep(0.5)
            task = next(t for t in (await h.get("/api/v1/tasks")).json()["tasks"] if t["type"] == "emergency")
            if task["state"] != "running":
                break
        out["task"] = task
        return out

    out = run_app(cfg, scenario)
    start, called = out["start"], out["called"]
    near = [p for p in out["persons"] if math.hypot(p["x"] - start["x"], p["y"] - start["y"]) < 4.0]
    assert near == [], near  # nobody the robot could see beside it
    assert [(a["kind"], a["severity"]) for a in out["at_press"]] == [("help", "critical")], out["at_press"]
    assert out["at_press"][0]["message"].endswith("needs help (Help was pressed on the tablet)")
    assert called["state"] == "help_called", called
    assert called["dialogue"] is None  # never asked "Do you need help?" after Help was pressed
    events = [e["event"] for e in called["timeline"]]
    assert "unseen" in events and "nobody_found" not in events and "searching" not in events, events
    alert = next(a for a in out["alerts"] if str(a["id"]) == called["alert_id"])
    assert alert["kind"] == "help" and alert["severity"] == "critical", alert
    assert "does not see the person" in alert["message"]
    staying = out["staying"]
    assert math.hypot(staying["x"] - start["x"], staying["y"] - start["y"]) < 0.05  # it did not drive off to search
    assert out["on_site"]["state"] == "staff_on_site"
    assert out["task"]["state"] == "succeeded" and out["task"]["detail"] == "stayed at the tablet until staff came"


def test_a_fall_mat_report_pages_staff_at_once_by_name_and_place_and_nobody_found_adds_to_that_page(tmp_path):
    cfg = load_config(write_sim_config(tmp_path, extra=FAST + RATES[0], sim_extra=RATES[1], server_extra=RATES[2]))

    async def scenario(h: Harness) -> dict:
        await add_places(h)
        r = await h.post("/api/v1/residents", {"id": "otto", "name": "Otto Krause", "room": "room_3"})
        assert r.status_code == 201, r.text
        await h.sleep(1.0)
        r = await h.post("/api/v1/emergencies", {"kind": "fall", "source": "fall_mat_3", "resident_id": "otto",
                                                 "place": {"x": 12.2, "y": 7.0}}, role="sensor")
        eid = r.json()["id"]
        await h.sleep(2.0)
        out = {"paged": (await h.get("/api/v1/alerts")).json()}
        out["at_2s"] = (await h.get(f"/api/v1/emergencies/{eid}")).json()
        out["searching"] = await wait_state(h, eid, {"searching"}, 30)
        out["alerts_searching"] = (await h.get("/api/v1/alerts")).json()
        out["end"] = await wait_state(h, eid, {"nobody_found"}, 200)
        out["alerts_end"] = (await h.get("/api/v1/alerts")).json()
        return out

    out = run_app(cfg, scenario)
    assert len(out["paged"]) == 1, out["paged"]
    page = out["paged"][0]
    assert page["kind"] == "fall" and page["severity"] == "critical" and page["state"] == "open", page
    assert page["message"] == "Otto Krause, fall near room_3: reported by fall_mat_3; the robot is going to look"
    assert page["resident_id"] == "otto" and page["place"] == {"x": 12.2, "y": 7.0}
    assert out["at_2s"]["alert_id"] == str(page["id"]) and out["at_2s"]["state"] in ("dispatched", "searching")
    assert out["searching"]["state"] == "searching"
    assert [a["state"] for a in out["alerts_searching"]] == ["open"]  # paged while the robot searches
    assert out["end"]["state"] == "nobody_found", out["end"]
    assert len(out["alerts_end"]) == 1, out["alerts_end"]  # no second, milder alert
    end = out["alerts_end"][0]
    assert end["id"] == page["id"] and end["severity"] == "critical"
    assert "nobody found near room_3 (searched room_3, room_2): please check in person" in end["message"], end
    assert " m" not in end["message"].replace(" my", "")  # never metres
