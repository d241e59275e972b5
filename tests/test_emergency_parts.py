"""The pure parts of emergencies: the fall detector, the dialogue, merging reports, a simulated resident's fall."""

import math

import pytest

from mobika_server.care.emergencies.dialogue import FINE, HELP, Dialogue, DialogueError
from mobika_server.care.emergencies.falls import FallDetector
from mobika_server.care.emergencies.model import Emergency, State, same_event
from mobika_server.evaluation.care import PLACES, ROUTINES, hm
from mobika_server.sim.residents import SimResidents
from mobika_server.sim.world import World, wall_grid

BED = (5.3, 7.85, 6.3, 9.85)


def track(pid, x, y, posture):
    return {"id": pid, "x": x, "y": y, "posture": posture}


def test_lying_outside_a_bed_for_the_lying_time_is_one_suspected_fall():
    d = FallDetector(10.0, [BED], margin=0.3)
    assert d.update([track("a", 7.0, 8.0, "lying"), track("b", 5.8, 9.0, "lying")], 0.0) == []
    assert d.update([track("a", 7.0, 8.0, "lying"), track("b", 6.5, 9.5, "lying")], 9.9) == []  # b: head on the edge
    falls = d.update([track("a", 7.0, 8.0, "lying")], 10.0)
    assert [(f.person_id, f.since) for f in falls] == [("a", 0.0)]
    assert d.update([track("a", 7.0, 8.0, "lying")], 30.0) == []  # once
    d.update([track("a", 7.0, 8.0, "standing")], 31.0)  # got up: re-armed
    d.update([track("a", 7.0, 8.0, "lying")], 40.0)
    assert d.update([track("a", 7.0, 8.0, "lying")], 49.0) == []
    assert [f.since for f in d.update([track("a", 7.0, 8.0, "lying")], 50.0)] == [40.0]
    d.update([], 51.0)  # the track is forgotten: re-armed too
    assert d.update([track("a", 7.0, 8.0, "lying")], 52.0) == []


def test_the_dialogue_yes_no_confirm_and_timeouts():
    d = Dialogue.start(100.0, 30.0, 20.0)
    assert (d.state, d.question, d.deadline) == ("asking", "need_help", 130.0)
    assert d.give("yes", 105.0) == HELP and d.state == "answered" and d.answer == "yes"
    with pytest.raises(DialogueError):
        d.give("no", 106.0)
    d = Dialogue.start(100.0, 30.0, 20.0)
    assert d.give("no", 110.0) is None
    assert (d.state, d.question, d.deadline, d.answer) == ("confirming", "confirm_no", 130.0, None)
    assert d.give("yes", 115.0) == FINE
    d = Dialogue.start(100.0, 30.0, 20.0)
    d.give("no", 110.0)
    assert d.give("no", 111.0) == HELP  # "not fine after all"
    d = Dialogue.start(100.0, 30.0, 20.0)
    assert d.step(129.9) is None and d.step(130.0) == HELP and d.state == "timed_out"
    d = Dialogue.start(100.0, 30.0, 20.0)
    d.give("no", 110.0)
    assert d.step(130.0) == HELP and d.view()["question"] == "confirm_no"


def test_reports_of_one_event_merge_by_resident_or_by_place_within_the_window():
    e = Emergency("e1", "sensor", "mat", None, {"location": "room_2"}, 1000.0, xy=(7.5, 7.3))
    assert same_event(e, 1030.0, (7.0, 8.5), None, 120.0, 3.0)
    assert not same_event(e, 1130.0, (7.0, 8.5), None, 120.0, 3.0)  # too late
    assert not same_event(e, 1030.0, (12.5, 7.3), None, 120.0, 3.0)  # too far
    e.resident_id = "anna"
    assert same_event(e, 1030.0, (12.5, 7.3), "anna", 120.0, 3.0)
    assert not same_event(e, 1030.0, (7.5, 7.3), "bernd", 120.0, 3.0)  # someone else
    e.state = State.RESOLVED
    assert not same_event(e, 1030.0, (7.5, 7.3), "anna", 120.0, 3.0)


def test_a_resident_seen_lying_again_and_again_stays_one_emergency_however_long_staff_take():
    # the turtlebot3 arena's eval: staff on site 84 s after the round's report; the robot, home again, saw her still
    # lying 150 s after it and raised a second emergency for the same fall (reports kept coming all along)
    e = Emergency("e1", "fall", "round at north", "anna", None, 1000.0, xy=(0.2, 1.85))
    e.timeline.append({"t": 1090.0, "event": "merged", "detail": {"stamp": 1090.0}})
    assert same_event(e, 1150.0, (0.25, 1.9), "anna", 120.0, 5.0)  # within the window of the latest report
    assert not same_event(e, 1211.0, (0.25, 1.9), "anna", 120.0, 5.0)  # no report for longer than the window


def test_a_fall_seen_by_the_detector_while_the_robot_still_searches_for_it_joins_the_sensors_emergency():
    # the turtlebot3 arena's eval: a fall mat in the east room reported at 486 s, the robot searched east and north
    # for 155 s before the detector saw Bernd lying 0.86 m from the room's point and raised a second emergency
    e = Emergency("e1", "sensor", "fall_mat_east", None, {"location": "east"}, 486.0, xy=(1.65, 0.55))
    for state in (State.DISPATCHED, State.SEARCHING):
        e.state = state
        assert same_event(e, 641.5, (2.0, 1.34), "bernd", 120.0, 5.0), state
        assert not same_event(e, 641.5, (7.0, 1.34), "bernd", 120.0, 5.0), state  # another room
    e.state = State.REPORTED  # nobody on the way (the robot could not respond): the window holds
    assert not same_event(e, 641.5, (2.0, 1.34), "bernd", 120.0, 5.0)
    e.state = State.ASKING  # the robot found him at 600 s: seen lying there again within the window of that
    e.timeline.append({"t": 600.0, "event": "arrived", "detail": {"person_id": "resident_bernd"}})
    assert same_event(e, 641.5, (2.0, 1.34), "bernd", 120.0, 5.0)
    assert not same_event(e, 721.0, (2.0, 1.34), "bernd", 120.0, 5.0)


def test_a_simulated_resident_falls_mid_walk_lies_until_helped_up_seeded():
    w = World(wall_grid((-0.5, -0.5, 15.5, 10.5), [([(0.0, 0.0), (15.0, 0.0)], 0.1)]))
    life = SimResidents(ROUTINES, PLACES, seed=3)
    life.attach(w, hm(7, 44))
    life.fall_at("resident_anna", hm(7, 45) + 20.0)
    t = hm(7, 44)
    for _ in range(200):
        life.step(w, t, 1.0)
        t += 1.0
    anna = w.person("resident_anna")
    assert anna.posture == "lying" and life.fallen["resident_anna"] == hm(7, 45) + 20.0
    assert (anna.x, anna.y) != (PLACES["chair_sw"].x, PLACES["chair_sw"].y)  # on the way to breakfast
    again = SimResidents(ROUTINES, PLACES, seed=3)
    w2 = World(wall_grid((-0.5, -0.5, 15.5, 10.5), [([(0.0, 0.0), (15.0, 0.0)], 0.1)]))
    again.attach(w2, hm(7, 44))
    again.fall_at("resident_anna", hm(7, 45) + 20.0)
    for i in range(200):
        again.step(w2, hm(7, 44) + i, 1.0)
    assert math.isclose(w2.person("resident_anna").theta, anna.theta)  # the heading is seeded
    life.help_up("resident_anna", t)
    life.step(w, t, 1.0)
    assert w.person("resident_anna").posture == "sitting" and "resident_anna" not in life.fallen
