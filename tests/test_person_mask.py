"""Scan beams on a tracked person's body are left out of localization: a fallen resident lying along the wall of
the turtlebot3 arena no longer slides the pose 0.2 m and leaves the robot lost beside them (issue 24)."""

import math

import numpy as np
from conftest import WORLDS

from mobika_server.evaluation.harness import EvalRobot
from mobika_server.localization import person_mask
from mobika_server.localization.person_mask import MaskedScan, PersonMemory, mask_persons
from mobika_server.messages import LaserScan, MountPose, Pose2D

BERND = (1.95, 0.6, math.pi / 2)  # eval emergency's fall spot in the arena's east room: along the east wall
BESIDE = Pose2D(1.22, 0.57, 0.3)  # where the emergency's approach ended beside him


def _scan(ranges: list[float]) -> LaserScan:
    n = len(ranges)
    return LaserScan(0.0, -math.pi, 2 * math.pi / n, 0.1, 12.0, np.array(ranges), MountPose(x=0.1))


def test_beams_ending_on_a_lying_body_become_no_return_and_the_others_stay() -> None:
    # four beams: behind (-pi), right (-pi/2), ahead (0), left (pi/2); the laser 0.1 m ahead of the centre
    scan = _scan([2.0, 1.0, 1.0, 1.0])
    lying = {"x": 1.2, "y": 0.8, "theta": math.pi / 2, "posture": "lying"}  # head north of the beam ahead's end
    out = mask_persons(scan, Pose2D(0.0, 0.0, 0.0), [lying])
    assert out.ranges[2] == np.inf  # ahead ends at (1.1, 0): on the body, 0.8 m back from the head
    assert list(out.ranges[[0, 1, 3]]) == [2.0, 1.0, 1.0]
    assert mask_persons(scan, Pose2D(0.0, 0.0, 0.0), []) is scan
    standing = {"x": 0.1, "y": 1.2, "theta": 0.0, "posture": "standing"}
    assert list(mask_persons(scan, Pose2D(0.0, 0.0, 0.0), [standing]).ranges) == [2.0, 1.0, 1.0, np.inf]


def _beside_fallen(overrides: str) -> tuple[float, str]:
    ev = EvalRobot(WORLDS / "turtlebot3_world.toml", 1, overrides)
    try:
        world = ev.sim.world
        world.move_person("east", *BERND, posture="lying")
        world.move_person("north", -1.5, 1.2)  # out of the way
        task = ev.navigate(BESIDE, 60.0)
        assert task.state.value == "succeeded", task.as_dict()
        worst = 0.0
        for _ in range(40):  # standing beside him for 20 s, as the emergency's stay
            ev.run.advance(0.5)
            p, t = ev.robot.pose(), ev.sim.truth()
            worst = max(worst, math.hypot(p.x - t.x, p.y - t.y))
        return worst, ev.robot.localization.quality
    finally:
        ev.close()


def test_beside_a_resident_lying_along_the_wall_the_pose_holds() -> None:
    worst, quality = _beside_fallen("")
    assert worst < 0.05 and quality != "lost", (worst, quality)


def test_a_body_the_camera_stopped_reporting_stays_left_out_for_the_hold() -> None:
    memory = PersonMemory(hold=60.0)
    lying = {"id": "bernd", "x": 1.2, "y": 0.8, "theta": math.pi / 2, "posture": "lying", "last_seen": 100.0}
    assert memory.update(100.0, [lying]) == [lying]
    assert memory.update(150.0, []) == [lying]  # turned away: no longer tracked, still there
    assert memory.update(161.0, []) == []


def test_a_beam_on_the_maps_wall_beside_a_person_is_kept() -> None:
    scan = _scan([2.0, 1.0, 1.0, 1.0])
    lying = {"x": 1.2, "y": 0.8, "theta": math.pi / 2, "posture": "lying"}
    out = mask_persons(scan, Pose2D(0.0, 0.0, 0.0), [lying], lambda xy: xy[:, 0] > 1.0)  # a wall at x = 1.1
    assert list(out.ranges) == [2.0, 1.0, 1.0, 1.0]



def test_a_standing_robot_masks_only_the_scans_its_corrections_match(monkeypatch) -> None:
    masked: list[float] = []  # stamps of the scans masked
    real = person_mask.mask_persons
    monkeypatch.setattr(person_mask, "mask_persons", lambda scan, *a: masked.append(scan.stamp) or real(scan, *a))
    ev = EvalRobot(WORLDS / "turtlebot3_world.toml", 1, "")
    try:
        ekf, hub = ev.robot.localization, ev.robot.hub
        matched: list[float] = []
        prepare = ekf.prepare

        def counted(scan, t, use=None):
            job = prepare(scan, t, use)
            if job is not None:
                matched.append(scan.stamp)
            return job

        monkeypatch.setattr(ekf, "prepare", counted)
        ev.run.advance(5.0)  # standing since the start: corrections at still_match_rate (1 Hz)
        masked.clear(), matched.clear()
        scans = hub.counts["scan"]
        ev.run.advance(10.0)
        scans = hub.counts["scan"] - scans
        assert ekf.quality == "ok" and ev.robot.relocalization.status()["state"] == "idle"
        assert masked == matched and 5 <= len(matched) <= 15, (masked, matched)
        assert scans >= 5 * len(matched)  # the lidar's 10 Hz: the skipped scans were never masked
    finally:
        ev.close()


def test_a_masked_scan_is_masked_once_and_only_when_taken() -> None:
    scan = _scan([2.0, 1.0, 1.0, 1.0])
    lying = {"x": 1.2, "y": 0.8, "theta": math.pi / 2, "posture": "lying"}
    calls = []
    lazy = MaskedScan(scan, Pose2D(0.0, 0.0, 0.0), [lying], lambda xy: calls.append(len(xy)) or xy[:, 0] > 9.0)
    assert calls == [] and lazy.scan is scan
    first = lazy()
    assert first.ranges[2] == np.inf and lazy() is first and calls == [1]
