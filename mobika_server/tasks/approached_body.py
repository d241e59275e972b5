"""The approached person's torso as a keep-out of the drive's plan: the lidar below it sees only their legs."""

from __future__ import annotations

import math

from ..messages import Pose2D

Disc = tuple[float, float, float, float]  # x, y [m], hard, soft [m]: a keep-out disc as navigation/service.py takes it
GAP = 0.05  # [m] a disc's hard core stays this far short of the goal and of the robot (a plan may start and end there)


def torso_keepout(
    person: Pose2D, posture: str, robot: Pose2D, goal: Pose2D, radius: float, width: float, depth: float
) -> list[Disc]:
    """Three discs covering a standing or sitting person's torso box (``width`` across the shoulders, ``depth``
    chest to back [m], facing person.theta), each grown by the robot ``radius``: no plan passes where the robot
    would touch the torso. A lying person has none (their body lies in the lidar's plane). A core never reaches
    the goal or the robot (each is capped GAP short of them)."""
    if posture == "lying":
        return []
    c, s = math.cos(person.theta), math.sin(person.theta)
    reach = radius + math.hypot(depth / 2.0, width / 6.0)  # a third of the box per disc
    out = []
    for k in (-1.0, 0.0, 1.0):
        x, y = person.x - s * k * width / 3.0, person.y + c * k * width / 3.0
        cap = min(math.hypot(goal.x - x, goal.y - y), math.hypot(robot.x - x, robot.y - y)) - GAP
        hard = min(reach, cap)
        if hard > 0.0:
            out.append((x, y, hard, hard + GAP))
    return out
