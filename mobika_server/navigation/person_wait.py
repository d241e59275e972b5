"""Waiting for a person in the way, bounded: ask to pass, plan a way around, give up; and the persons' keep-out."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

from ..messages import Pose2D
from ..tasks.manager import Outcome
from ..tasks.model import Reason, TaskState
from .config import NavigationConfig

WAIT_RESET_PROGRESS = 1.0  # [m] closer to the goal than when the wait began: the person wait starts over
KEEPOUT_GAP = 0.05  # [m] a person's hard keep-out core stays this far short of the robot (a plan starts outside it)
KEEPOUT_FOLLOW = 0.3  # [m] the way around a person is kept while a person is this close to where they stood
KEEPOUT_RANGE = 8.0  # [m] persons farther than this from the robot get no keep-out in its plan
PERSON_BODY = 0.2  # [m] a person's radius at the lidar's height (legs, a walker), beside the robot's radius
NO_PATH_NEAR = 2.0  # [m] no path while a tracked person is this close: they may be what blocks the way

Point = tuple[float, float]


def nearest(pose: Pose2D, persons: Sequence[Point]) -> Point | None:
    """The tracked person nearest to the robot (the one the controller waits for)."""
    return min(persons, key=lambda p: math.hypot(p[0] - pose.x, p[1] - pose.y), default=None)


class PersonWait:
    """Time-explicit: :meth:`step` once per control period of ``dt`` [s] while a person blocks the way.

    The wait is summed over the task (a person stepping in and out cannot reset it), and starts over only once the
    robot got WAIT_RESET_PROGRESS closer to its goal than where the wait began.
    """

    def __init__(self, cfg: NavigationConfig, stop_radius: float) -> None:
        self.cfg, self.stop_radius = cfg, stop_radius
        self.seconds = 0.0
        self._ref: float | None = None
        self._noticed = False
        self._detoured = False
        self.detour: Point | None = None

    def step(
        self, pose: Pose2D, remaining: float, persons: Sequence[Point], dt: float, detail: str,
        notify: Callable[[dict[str, Any]], None],
    ) -> Outcome | bool:
        """The outcome when waiting is over (give up), else True if a way around should be planned now."""
        cfg = self.cfg
        if self._ref is not None and remaining < self._ref - WAIT_RESET_PROGRESS:
            self.seconds, self._noticed, self._detoured = 0.0, False, False
        if self._ref is None or self.seconds == 0.0:
            self._ref = remaining
        self.seconds += dt
        person = nearest(pose, persons)
        if self.seconds >= cfg.person_give_up:
            return Outcome(
                TaskState.FAILED, Reason.BLOCKED_BY_PERSON,
                f"a person stayed in the way for {self.seconds:.0f} s ({detail})",
            )
        if not self._noticed and self.seconds >= cfg.person_notice_after:
            self._noticed = True
            notify({
                "kind": "notice", "code": "may_i_pass", "text": "May I pass?",
                "person": None if person is None else {"x": round(person[0], 2), "y": round(person[1], 2)},
            })
        if not self._detoured and self.seconds >= cfg.person_detour_after and person is not None:
            self._detoured = True
            self.detour = person
            return True
        return False

    def keepout(self, pose: Pose2D, persons: Sequence[Point], radius: float) -> list[tuple[float, float, float, float]]:
        """Social keep-out discs (x, y, hard, soft) [m] for a plan: around every tracked person a cost ramp out to
        person_keepout, a hard core of the robot ``radius`` [m] plus a body; the person being detoured gets a hard
        core out to the stop radius. A core never reaches the robot (a plan may not start inside it)."""
        out = []
        for px, py in persons:
            gap = math.hypot(px - pose.x, py - pose.y)
            if gap > KEEPOUT_RANGE:
                continue
            around = self.detour is not None and math.hypot(px - self.detour[0], py - self.detour[1]) < KEEPOUT_FOLLOW
            hard = min(self.stop_radius + KEEPOUT_GAP if around else radius + PERSON_BODY, gap - KEEPOUT_GAP)
            soft = max(self.cfg.person_keepout, hard + KEEPOUT_GAP)
            out.append((px, py, max(hard, 0.0), soft))
        return out

    def forget_detour(self, persons: Sequence[Point]) -> None:
        """Drop the way around once its person has walked off (no person near where they stood)."""
        if self.detour is not None and not any(
            math.hypot(px - self.detour[0], py - self.detour[1]) < KEEPOUT_FOLLOW for px, py in persons
        ):
            self.detour = None
