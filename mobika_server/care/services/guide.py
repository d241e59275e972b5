"""The guide's pace controller: keep the follower behind at a comfortable gap, wait, look for them, give up (pure)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...geometry import wrap_angle
from .config import GuideConfig

LEAD, WAIT, LOOK, LOST = "lead", "wait", "look", "lost"
PERSON_LOST = "person lost"


@dataclass(frozen=True)
class Seen:
    """Where the follower was seen [m, map frame] and when [s, robot clock]."""

    x: float
    y: float
    t: float


@dataclass(frozen=True)
class Pace:
    """One decision: ``mode`` lead (drive at most ``speed`` [m/s]), wait (stand), look (turn to ``heading`` [rad]),
    lost (give up); ``say``: what the tablet should say now ('follow_me', 'found'), if anything."""

    mode: str
    speed: float = 0.0
    heading: float | None = None
    say: str | None = None
    gap: float | None = None


class GuideController:
    """``update(t, robot, seen, narrow)`` once per control period.

    The gap is the distance from the robot to the follower. Inside the band the robot goes at the follower's
    estimated speed plus ``gain`` × (the band's middle − gap): it draws ahead when they are close, eases off as
    they drop back. Beyond ``gap_max`` it stops and waits until they are back at the middle of the band. Unseen
    for ``lost_grace`` it stops, turns to where they were last seen and asks again every ``reask_interval``;
    seen again, it goes on (counted as re-found). Lost for ``lost_timeout`` in one go: LOST. In a door or
    narrow hall (``narrow``) it never stands: it goes on at ``min_speed`` and waits beyond.
    """

    def __init__(self, cfg: GuideConfig) -> None:
        self.cfg = cfg
        self.mode = LEAD
        self.last: Seen | None = None
        self.speed = 0.0  # [m/s] the follower's estimated walking speed
        self.lost_count = 0
        self.refound = 0
        self.waits = 0
        self._lost_since: float | None = None
        self._asked_at = -math.inf
        self._history: list[Seen] = []
        self._paces: list[tuple[float, float]] = []  # (t, speed estimate) over the last pace_memory

    @property
    def middle(self) -> float:
        return 0.5 * (self.cfg.gap_min + self.cfg.gap_max)

    def update(self, t: float, robot: tuple[float, float, float], seen: Seen | None, narrow: bool = False) -> Pace:
        """The pace for this period from the robot's pose (x, y, θ) and the follower's newest sighting (or None)."""
        if seen is not None and (self.last is None or seen.t > self.last.t):
            self._observe(seen)
        fresh = self.last is not None and t - self.last.t < self.cfg.lost_grace
        if not fresh:
            return self._unseen(t, robot, narrow)
        say = None
        if self._lost_since is not None:
            self._lost_since, say = None, "found"
            self.refound += 1
            self.mode = WAIT
        gap = math.hypot(self.last.x - robot[0], self.last.y - robot[1])
        if self.mode == WAIT and gap <= self.middle:
            self.mode = LEAD
        elif self.mode != WAIT and gap > self.cfg.gap_max:
            self.mode = WAIT
            self.waits += 1
        elif self.mode == LOOK:
            self.mode = LEAD
        if self.mode == WAIT:
            if narrow:
                return Pace(LEAD, self.cfg.min_speed, say=say, gap=gap)
            return Pace(WAIT, 0.0, say=say, gap=gap)
        base = self.speed if gap > self.middle else max(self.speed, self.held_pace(t))
        want = base + self.cfg.gain * (self.middle - gap)
        floor = self.cfg.min_speed if narrow else 0.0
        return Pace(LEAD, min(max(want, floor), self.cfg.max_speed), say=say, gap=gap)

    def _observe(self, seen: Seen) -> None:
        """Speed over the sightings of the last speed_window (one batch's noise over a short step is no speed)."""
        self.last = seen
        self._history = [s for s in self._history if seen.t - s.t <= self.cfg.speed_window] + [seen]
        first = self._history[0]
        dt = seen.t - first.t
        if dt < 0.5 * self.cfg.speed_window:
            return
        v = math.hypot(seen.x - first.x, seen.y - first.y) / dt
        a = self.cfg.speed_smoothing
        self.speed = (1.0 - a) * self.speed + a * min(v, 2.0 * self.cfg.max_speed)
        self._paces = [p for p in self._paces if seen.t - p[0] <= self.cfg.pace_memory] + [(seen.t, self.speed)]

    def held_pace(self, t: float) -> float:
        """[m/s] the fastest the follower's speed estimate was over the last ``pace_memory`` (their pace as shown)."""
        return max((v for at, v in self._paces if t - at <= self.cfg.pace_memory), default=0.0)

    def _unseen(self, t: float, robot: tuple[float, float, float], narrow: bool) -> Pace:
        if narrow:
            return Pace(LEAD, self.cfg.min_speed)
        if self._lost_since is None:
            self._lost_since = t
            self.lost_count += 1
            self.speed, self._history, self._paces = 0.0, [], []
        if t - self._lost_since >= self.cfg.lost_timeout:
            self.mode = LOST
            return Pace(LOST)
        self.mode = LOOK
        say = None
        if t - self._asked_at >= self.cfg.reask_interval:
            self._asked_at, say = t, "follow_me"
        heading = None
        if self.last is not None:
            heading = math.atan2(self.last.y - robot[1], self.last.x - robot[0])
        return Pace(LOOK, 0.0, heading=heading, say=say)

    def lost_for(self, t: float) -> float:
        """[s] the follower has been lost in this spell (0 while seen)."""
        return 0.0 if self._lost_since is None else t - self._lost_since


def turn_toward(theta: float, heading: float | None, speed: float, tolerance: float) -> tuple[float, bool]:
    """The turn rate [rad/s] that brings ``theta`` to ``heading`` (proportional, at most ``speed``) and whether it is
    within ``tolerance`` [rad] already; no heading: stand."""
    if heading is None:
        return 0.0, True
    err = wrap_angle(heading - theta)
    if abs(err) <= tolerance:
        return 0.0, True
    return max(-speed, min(speed, 1.5 * err)), False
