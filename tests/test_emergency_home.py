"""eval emergency in the turtlebot3 arena: after the east fall (Bernd lying along the east wall, staff resolve it)
the robot drives home and delivers the reminder the emergency preempted (issue 24: it was lost beside him, its
camera turned away as it set off, and the drive home and the reminder's drive failed with 'localization lost');
the false alarm reported as staff help him up ends "nobody found", not at Bernd back in his chair; the approach
goes straight to a pose beside his chest and stays (it went round a pillar to his other side and back)."""

from typing import Any

import pytest
from conftest import WORLDS

from mobika_server.evaluation import emergency
from mobika_server.evaluation.home import load_home


@pytest.fixture(scope="module")
def arena() -> dict[str, Any]:
    # as `eval emergency --world config/worlds/turtlebot3_world.toml --falls 2 --false-alarms 1` runs it
    sc = emergency.Scenario(falls=2, false_alarms=1, home=load_home(WORLDS / "turtlebot3_world.toml"))
    return emergency.run(sc)


def test_after_the_east_fall_the_robot_gets_home_and_delivers_the_preempted_reminder(arena: dict[str, Any]) -> None:
    east = arena["falls"][1]
    assert east["room"] == "east" and east["condition"] == "reminder" and east["success"], east
    assert east["returned_home"] and east["reminder_delivered_after"], east
    s = arena["summary"]
    assert s["returned_home"] == 2 and s["reminders_delivered_after"] == 1 and s["collisions"] == 0, s


def test_a_false_alarm_as_staff_help_bernd_up_ends_nobody_found_not_at_him(arena: dict[str, Any]) -> None:
    # the door report comes in the instant staff resolve the east fall: his track still says lying (0.1 s old)
    (false,) = arena["false_alarms"]
    assert false["state"] == "nobody_found" and false["reported_nobody"], false
    s = arena["summary"]
    assert s["successes"] == 2 and s["one_emergency_per_fall"] == 2, s


def test_the_east_fall_is_approached_directly_not_round_the_pillar_to_his_other_side(arena: dict[str, Any]) -> None:
    # Bernd lies along the east wall, head north, a pillar west of his chest: the usable cells beside him lie at the
    # lying sector's edges, south-west (on the way) and north-west (round the pillar). One noisy detection moved the
    # search area enough to drop the south-west ones for a moment: the goal jumped round the pillar and back, 57 s
    # from the report (a path 2.4 times the shortest); the mean of his recent detections holds it.
    east = arena["falls"][1]
    seen = {k: east.get(k) for k in ("success", "beside", "path_ratio", "driven_m", "report_to_beside_s",
                                     "distance_to_chest_m")}
    assert east["success"] and east["beside"] and east["path_ratio"] <= 1.3, seen
