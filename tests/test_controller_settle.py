"""The final turn on the spot comes to rest inside a tight yaw tolerance when the pose arrives a period late."""

import math

import numpy as np
import pytest

from mobika_server.config import RobotConfig
from mobika_server.messages import Pose2D, Twist
from mobika_server.planning.controller import Controller, ControllerConfig
from mobika_server.planning.global_planner import Path
from mobika_server.sim.kinematics import DiffDrive

CONTROL_DT = 0.1  # [s] the control period the care eval's robot ran at when it kept turning
PHYSICS_DT = 0.01  # [s]


def settle(start_deg: float, lag: int, periods: int = 100) -> tuple[int | None, float]:
    """The approach's settle: at the goal's position, facing ``start_deg`` off the goal heading 0, with the
    approach's tolerances (3 cm, 2 deg); the simulator's acceleration-limited base, the pose and velocity it reports
    ``lag`` control periods late. The period it arrived in (None: never) and the true heading [deg] then."""
    ctl = Controller(ControllerConfig(xy_goal_tolerance=0.03, yaw_goal_tolerance_deg=2.0))
    base = DiffDrive(RobotConfig(), (0.0, 0.0, math.radians(start_deg)))
    path = Path(np.zeros((2, 2)), np.zeros(2), 0.0, 0.0)
    seen = [(base.pose, 0.0)] * (lag + 1)
    for k in range(periods):
        (x, y, th), w = seen[-1 - lag]
        result = ctl.compute(Pose2D(x, y, th), Twist(0.0, w), path, None, (), CONTROL_DT)
        if result.state == "arrived":
            return k, math.degrees(base.pose[2])
        base.command(result.cmd.linear, result.cmd.angular)
        for _ in range(round(CONTROL_DT / PHYSICS_DT)):
            base.accept(*base.propose(PHYSICS_DT))
        seen.append((base.pose, base.moved_w))
    return None, math.degrees(base.pose[2])


@pytest.mark.parametrize("start_deg", [20.0, -45.0, 8.0, 3.0, 90.0])
def test_the_final_rotation_arrives_within_the_tolerance_with_a_late_pose(start_deg: float) -> None:
    # before: with the pose one period late the stopping profile overshot both ways, ±5 deg round the goal heading,
    # never still inside ±2 deg, until the stuck recovery ended it (12 s in the care eval's settle beside Bernd)
    arrived, heading = settle(start_deg, lag=1)
    assert arrived is not None, f"still turning after 10 s, at {heading:.1f} deg"
    assert abs(heading) <= 2.5  # arrived only once still in what it measured too: the late pose is the true one
