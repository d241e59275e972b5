"""The simulated drive's odometry and the bumper published by the physics after its steps, at their own rate."""

from pathlib import Path

import pytest
from conftest import write_sim_config

from mobika_server.config import load_config
from mobika_server.lockstep import LockstepRunner
from mobika_server.messages import Pose2D


def published_in_a_second(run: LockstepRunner) -> dict[str, int]:
    before = dict(run.robot.hub.counts)
    run.advance(1.0)
    return {topic: n - before.get(topic, 0) for topic, n in run.robot.hub.counts.items()}


def test_the_physics_publishes_the_drive_and_the_bumper_at_their_rate_as_fresh_as_its_last_step(
    tmp_path: Path,
) -> None:
    with LockstepRunner(load_config(write_sim_config(tmp_path))) as run:
        b = run.robot.backends
        assert b.drive.carried and b.bumper.carried
        assert not b.lidar.carried and not b.axis.carried and not b.battery.carried  # other rates, or cast
        run.advance(1.0)
        counts = published_in_a_second(run)
        assert (counts["odom"], counts["bumper"], counts["scan"]) == (50, 50, 10)
        assert run.robot.hub.latest("odom") == run.sim.odometry()
        assert run.robot.hub.latest("bumper") == run.sim.bumper()
        assert b.drive.health() == {"status": "ok", "error": None}
        scan, truth = run.robot.hub.latest("scan"), run.sim.truth()
        heading = truth.theta + scan.angle_min + int(scan.ranges.argmin()) * scan.angle_increment
        run.sim.set_truth(Pose2D(truth.x, truth.y, heading))  # facing the nearest wall
        run.robot.set_pose(Pose2D(truth.x, truth.y, heading))
        pressed = []
        for _ in range(100):  # into the wall: the contact is published with the step that made it
            run.robot.teleop(0.3, 0.0)
            run.advance(0.1)
            assert run.robot.hub.latest("bumper") == run.sim.bumper()
            pressed.append(run.sim.bumper().pressed)
        assert run.sim.collisions == 1 and any(pressed)


@pytest.mark.parametrize("physics_rate", [20.0, 100.0])
def test_at_another_physics_rate_the_drive_and_the_bumper_keep_their_own(tmp_path: Path, physics_rate: float) -> None:
    cfg = load_config(write_sim_config(tmp_path, sim_extra=f"physics_rate = {physics_rate}"))
    with LockstepRunner(cfg) as run:
        assert not run.robot.backends.drive.carried and not run.robot.backends.bumper.carried
        run.advance(1.0)
        counts = published_in_a_second(run)
        assert (counts["odom"], counts["bumper"]) == (50, 50)
