"""The drive counts as stale from the arrival of its last new odometry sample, whatever clock stamps it."""

from __future__ import annotations

import asyncio
from pathlib import Path

from conftest import TOKEN_ENV, write_sim_config

from mobika_server.clock import run_virtual
from mobika_server.config import load_config
from mobika_server.control.motion_gate import GateInputs
from mobika_server.hardware.interfaces import TOPIC_ODOM
from mobika_server.messages import Odometry, Pose2D, Twist
from mobika_server.runtime import Robot


def sample(stamp: float) -> Odometry:
    return Odometry(stamp, Pose2D(0.0, 0.0, 0.0), Twist())


def test_odometry_stamped_on_another_clock_is_fresh_while_new_samples_arrive_and_stale_once_they_repeat(
    tmp_path: Path,
) -> None:
    robot = Robot(load_config(write_sim_config(tmp_path)), environ=TOKEN_ENV)
    gate = robot.gate  # the gate as the config builds it (odom_stale 0.5 s)

    def mode(t: float) -> str:
        gate.update(t, GateInputs(False, t, robot._odom_arrived[1], 0.1), Twist(0.2, 0.0))
        return gate.mode

    async def main() -> list[str]:
        modes = []
        for _ in range(10):  # a drive whose clock trails the robot's by 100 s (a simulator started late, firmware)
            robot._publish(TOPIC_ODOM, sample(robot.now() - 100.0))
            await asyncio.sleep(0.1)
            modes.append(mode(robot.now()))
        frozen = sample(robot.now() - 100.0)
        for _ in range(10):  # then it repeats one sample: its stamp no longer moves
            robot._publish(TOPIC_ODOM, frozen)
            await asyncio.sleep(0.1)
            modes.append(mode(robot.now()))
        return modes

    modes = run_virtual(main())
    assert modes[:10] == ["task"] * 10, modes
    assert modes[10:14] == ["task"] * 4 and modes[-1] == "drive_stale", modes  # stale 0.5 s after the last new one
