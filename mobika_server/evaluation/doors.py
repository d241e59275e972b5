"""Door passages on a guide, from the simulator's truth: who was through first, where the robot waited (pure)."""

from __future__ import annotations

import math
from dataclasses import dataclass

STAND = 0.02  # [m/s] slower than this the robot stands
IN_DOOR = 0.3  # [m] a robot centre this close to a door's line, within its span, is in the door


@dataclass(frozen=True)
class Door:
    """A door or narrow passage as a segment across it [m, map frame] (its two jambs)."""

    name: str
    a: tuple[float, float]
    b: tuple[float, float]

    def side(self, x: float, y: float) -> float:
        """Signed distance [m] from the door's line (+ on the left of a → b)."""
        (ax, ay), (bx, by) = self.a, self.b
        length = math.hypot(bx - ax, by - ay)
        return ((bx - ax) * (y - ay) - (by - ay) * (x - ax)) / length

    def along(self, x: float, y: float) -> float:
        """Position along a → b (0 at a, 1 at b) of the foot of (x, y)."""
        (ax, ay), (bx, by) = self.a, self.b
        return ((x - ax) * (bx - ax) + (y - ay) * (by - ay)) / ((bx - ax) ** 2 + (by - ay) ** 2)

    def inside(self, x: float, y: float) -> bool:
        return abs(self.side(x, y)) < IN_DOOR and 0.0 <= self.along(x, y) <= 1.0


Sample = tuple[float, float, float, float | None, float | None]  # t [s], robot x, y, follower x, y (None: unseen)


def _crossings(samples: list[tuple[float, float, float]], door: Door) -> list[tuple[float, int]]:
    """(time, direction ±1) of each crossing of the door's line between consecutive samples, through its span."""
    out = []
    for (t0, x0, y0), (t1, x1, y1) in zip(samples, samples[1:]):
        s0, s1 = door.side(x0, y0), door.side(x1, y1)
        if (s0 < 0.0) == (s1 < 0.0):
            continue
        k = s0 / (s0 - s1)
        if 0.0 <= door.along(x0 + k * (x1 - x0), y0 + k * (y1 - y0)) <= 1.0:
            out.append((t1, 1 if s1 > s0 else -1))
    return out


def passages(track: list[Sample], doors: list[Door]) -> list[dict[str, object]]:
    """Each door the robot went through: whether it was through before the follower (``robot_first``), when the
    follower came through after it (``follower_through`` [s after the robot], None: not on this track), how far
    beyond the door's line the robot stood then (``robot_beyond_m``) and how long it stood in the door meanwhile
    (``stood_in_door_s``: 0 when it goes first and waits beyond)."""
    robot = [(t, x, y) for t, x, y, _, _ in track]
    person = [(t, px, py) for t, _, _, px, py in track if px is not None and py is not None]
    out = []
    for door in doors:
        theirs = _crossings(person, door)
        for t, direction in _crossings(robot, door):
            before = [c for c in theirs if c[1] == direction and c[0] < t]
            after = [c for c in theirs if c[1] == direction and c[0] >= t]
            through = after[0][0] if after else None
            end = through if through is not None else track[-1][0]
            stood = 0.0
            for (t0, x0, y0, _, _), (t1, x1, y1, _, _) in zip(track, track[1:]):
                if t <= t0 < end and door.inside(x1, y1) and math.hypot(x1 - x0, y1 - y0) < STAND * (t1 - t0):
                    stood += t1 - t0
            beyond = None
            if through is not None:
                at = min(track, key=lambda s: abs(s[0] - through))
                beyond = round(direction * door.side(at[1], at[2]), 2)
            out.append({"door": door.name, "robot_first": not before or before[-1][0] < t - 60.0,
                        "follower_through": None if through is None else round(through - t, 1),
                        "robot_beyond_m": beyond, "stood_in_door_s": round(stood, 1)})
    return out
