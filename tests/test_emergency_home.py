"""eval emergency in the turtlebot3 arena: after the east fall (Bernd lying along the east wall, staff resolve it)
the robot drives home and delivers the reminder the emergency preempted (issue 24: it was lost beside him, its
camera turned away as it set off, and the drive home and the reminder's drive failed with 'localization lost')."""

from conftest import WORLDS

from mobika_server.evaluation import emergency
from mobika_server.evaluation.home import load_home


def test_after_the_east_fall_the_robot_gets_home_and_delivers_the_preempted_reminder() -> None:
    sc = emergency.Scenario(falls=2, false_alarms=0, ladder=(0.0, 10.0), staff_after=15.0,
                            home=load_home(WORLDS / "turtlebot3_world.toml"))
    r = emergency.run(sc)
    east = r["falls"][1]
    assert east["room"] == "east" and east["condition"] == "reminder" and east["success"], east
    assert east["returned_home"] and east["reminder_delivered_after"], east
    s = r["summary"]
    assert s["returned_home"] == 2 and s["reminders_delivered_after"] == 1 and s["collisions"] == 0, s
