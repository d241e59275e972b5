"""The approach task in lockstep simulation: it follows a person who moves, and fails clearly when it must."""

import math

from conftest import DAY_SENSORS

from mobika_server.evaluation.harness import EvalRobot
from mobika_server.sim.world import SimPerson

# the approach is under test, submitted for a person its camera may not see from the start: the search for someone
# out of view is the reminders' and emergencies' part (tests/test_camera_search.py)
# (with the sensors at the day rates: the approach's logic is under test, not the sensor rates)
OMNISCIENT = '[sim.detector]\nmodel = "omniscient"\n' + DAY_SENSORS


def run_until_final(ev: EvalRobot, task, timeout: float, on_tick=None) -> None:
    t0 = ev.robot.now()
    while not task.state.final and ev.robot.now() - t0 < timeout:
        ev.run.advance(0.25)
        if on_tick is not None:
            on_tick(ev.robot.now() - t0)


def test_follows_a_person_who_walks_away_during_the_approach() -> None:
    ev = EvalRobot(None, seed=3, overrides=OMNISCIENT)
    try:
        ev.run.advance(1.0)
        task = ev.robot.submit_approach("nurse_clara", "auto", None, 50)
        moved = []

        def walk(t: float) -> None:
            if not moved and t > 4.0:
                ev.sim.world.move_person("nurse_clara", 10.5, 5.3, math.pi)  # 2 m on, turning to face the robot
                moved.append(t)

        run_until_final(ev, task, 90.0, walk)
        robot, clara = ev.sim.truth(), ev.sim.world.person("nurse_clara")
        d = math.hypot(robot.x - clara.x, robot.y - clara.y)
        assert moved and task.state.value == "succeeded", (task.state, task.reason, task.detail)
        assert 0.45 <= d <= 1.0
        bearing = abs(math.degrees(math.remainder(math.atan2(robot.y - clara.y, robot.x - clara.x) - clara.theta, 2 * math.pi)))
        assert bearing <= 52.0
        assert ev.sim.collisions == 0
    finally:
        ev.close()


def test_a_person_unseen_for_longer_than_the_track_timeout_is_still_approached_where_last_seen() -> None:
    # hidden from the detector for 6 s (twice [persons] timeout) on the way, as out of a camera's view round a sofa
    ev = EvalRobot(None, seed=3, overrides=OMNISCIENT)
    try:
        ev.run.advance(1.0)
        task = ev.robot.submit_approach("nurse_clara", "auto", None, 50)
        ev.run.advance(2.0)
        clara = ev.sim.world.person("nurse_clara")
        ev.sim.world.remove_person("nurse_clara")
        ev.run.advance(6.0)
        unseen = dict(task.progress)
        ev.sim.world.add_person(clara)
        run_until_final(ev, task, 90.0)
        robot = ev.sim.truth()
        assert unseen.get("person_seen") is False, unseen  # the track had dropped, the task went on
        assert task.state.value == "succeeded", (task.state, task.reason, task.detail)
        assert 0.45 <= math.hypot(robot.x - clara.x, robot.y - clara.y) <= 1.0
    finally:
        ev.close()


def test_a_person_who_is_no_longer_seen_is_looked_for_where_last_seen_then_the_task_ends_as_lost() -> None:
    ev = EvalRobot(None, seed=3, overrides=OMNISCIENT)
    try:
        ev.run.advance(1.0)
        task = ev.robot.submit_approach("nurse_clara", "auto", None, 50)
        ev.run.advance(2.0)
        clara = ev.sim.world.person("nurse_clara")
        start = ev.sim.truth()
        ev.sim.world.remove_person("nurse_clara")
        headings, looked = [], []

        def watch(t: float) -> None:
            headings.append(ev.sim.truth().theta)
            looked.append(bool(task.progress.get("looking_around")))

        run_until_final(ev, task, 90.0, watch)
        robot = ev.sim.truth()
        assert task.state.value == "failed" and task.reason == "person lost", (task.state, task.detail)
        assert "last seen" in task.detail and "looked all round" in task.detail, task.detail
        assert math.hypot(robot.x - clara.x, robot.y - clara.y) < math.hypot(start.x - clara.x, start.y - clara.y)
        assert math.hypot(robot.x - clara.x, robot.y - clara.y) <= 1.0  # went to where she was last seen
        turning = [h for h, lk in zip(headings, looked) if lk]
        turned = sum(abs(math.remainder(b - a, 2 * math.pi)) for a, b in zip(turning, turning[1:]))
        assert turned >= math.radians(300)  # and looked all round there (sampled every 0.25 s)
        ev.run.advance(1.0)
        assert abs(ev.sim.truth_twist().linear) < 1e-6
    finally:
        ev.close()


def test_a_person_facing_a_wall_has_no_reachable_pose_in_front() -> None:
    ev = EvalRobot(None, seed=3, overrides=OMNISCIENT + "[approach]\nfallback_r_max = 0\n")
    try:
        ev.sim.world.add_person(SimPerson("resident_erna", 6.0, 0.35, -math.pi / 2, "standing"))
        ev.run.advance(1.5)
        task = ev.robot.submit_approach("resident_erna", "front", None, 50)
        run_until_final(ev, task, 40.0)
        assert task.state.value == "failed" and task.reason == "no reachable pose"
        recovered = " (after 1 recoveries: cleared the sensor layers, looked all round)"
        assert task.detail in ("no free cell in the search area" + recovered, "no reachable cell" + recovered)
    finally:
        ev.close()


def test_stale_marks_round_the_person_are_cleared_and_the_approach_retried_before_it_fails() -> None:
    # bumper marks (which no sensor clears) wall Clara in, 0.45-1.6 m round her: no cell is reachable
    ev = EvalRobot(None, seed=3, overrides=OMNISCIENT)
    try:
        ev.run.advance(1.0)
        clara = ev.sim.world.person("nurse_clara")
        layers = ev.robot.costmap.costmap
        for k in range(72):
            a = math.radians(5 * k)
            for r in (0.45, 0.9, 1.3, 1.6):
                layers.mark_lethal(clara.x + r * math.cos(a), clara.y + r * math.sin(a), 0.1)
        task = ev.robot.submit_approach("nurse_clara", "auto", None, 50)
        run_until_final(ev, task, 90.0)
        robot = ev.sim.truth()
        assert task.state.value == "succeeded", (task.state, task.reason, task.detail)
        assert task.progress.get("approach_recoveries") == 1
        assert 0.45 <= math.hypot(robot.x - clara.x, robot.y - clara.y) <= 1.0
    finally:
        ev.close()


def test_with_no_cell_in_front_the_robot_comes_beside_the_person_instead() -> None:
    ev = EvalRobot(None, seed=3, overrides=OMNISCIENT)
    try:
        ev.sim.world.add_person(SimPerson("resident_erna", 6.0, 0.35, -math.pi / 2, "standing"))
        ev.run.advance(1.5)
        task = ev.robot.submit_approach("resident_erna", "front", None, 50)
        run_until_final(ev, task, 90.0)
        assert task.state.value == "succeeded", (task.reason, task.detail, task.progress)
        robot = ev.sim.truth()
        r = math.hypot(robot.x - 6.0, robot.y - 0.35)
        bearing = abs(math.degrees(math.atan2(robot.y - 0.35, robot.x - 6.0) + math.pi / 2))
        bearing = min(bearing, 360.0 - bearing)
        facing = math.degrees(math.atan2(0.35 - robot.y, 6.0 - robot.x) - robot.theta)
        assert 0.45 - 0.05 <= r <= 1.3 + 0.05 and 90.0 - 1.0 <= bearing <= 135.0 + 5.0, (r, bearing)
        assert abs((facing + 180.0) % 360.0 - 180.0) < 5.0
    finally:
        ev.close()

