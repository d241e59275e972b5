"""Keep-out discs round an approached person's upper body, so the drive's plan passes their shoulders, not through them."""

from __future__ import annotations

import math

from ..messages import Pose2D

SHOULDER_HALF = 0.22  # [m] half the shoulders' width (a torso about 0.44 m across)
TORSO_HALF_DEPTH = 0.13  # [m] half the torso's depth, chest to back
END_INSET = 0.05  # [m] the outer discs' centres this far inside the shoulders (five discs, 0.085 m apart)
MARGIN = 0.03  # [m] beyond the robot's radius: the controller wanders this much off its plan
RAMP = 0.15  # [m] a cost ramp outside the core keeps plans off the shoulders where there is room
GAP = 0.05  # [m] a core stays this far short of the goal and of the robot (a plan starts and ends outside it)


def torso_keepout(
    person: Pose2D, posture: str, radius: float, robot: Pose2D, goal: Pose2D | None,
) -> list[tuple[float, float, float, float]]:
    """Discs (x, y, hard, soft) [m] covering a standing or sitting person's torso at ``person`` (x, y, facing
    theta), grown by the robot's ``radius`` [m]: five along the shoulders. The approached person is left out of the
    drive's social keep-out (the robot must end 0.45–0.9 m from them), and neither the lidar, below the torso, nor
    the depth camera, looking down ahead, sees the shoulders: without these a plan may pass through them. None for
    a lying person (their body is on the floor, where the sensors see it)."""
    if posture == "lying":
        return []
    along = person.theta + math.pi / 2
    end = SHOULDER_HALF - END_INSET
    core = math.hypot(TORSO_HALF_DEPTH, max(END_INSET, end / 4))  # reaches the torso's corners and between discs
    out = []
    for k in (-1.0, -0.5, 0.0, 0.5, 1.0):
        cx, cy = person.x + k * end * math.cos(along), person.y + k * end * math.sin(along)
        hard = radius + core + MARGIN
        for tip in (robot, goal):
            if tip is not None:
                hard = min(hard, math.hypot(tip.x - cx, tip.y - cy) - GAP)
        if hard > 0:
            out.append((cx, cy, hard, hard + RAMP))
    return out
