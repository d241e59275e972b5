"""Simulated residents: daily routines (walking between places by waypoints) and answers to the tablet, seeded."""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field

from ..geometry import wrap_angle
from .world import SimPerson, World

AWAY = "away"  # the place of a person out of the building


@dataclass(frozen=True)
class Place:
    """Where a person sits, stands or lies (x, y [m], theta [rad]) and the waypoints from the corridor to it."""

    x: float
    y: float
    theta: float
    via: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class Activity:
    """From ``start`` [s after local midnight] the person goes to ``place`` and takes ``posture`` there."""

    start: float
    place: str
    posture: str


@dataclass
class Routine:
    """One simulated resident's day and how they answer: 'confirm' after 5–40 s, or 'never'; lying = asleep."""

    person_id: str
    activities: list[Activity]
    speed: float = 0.6  # [m/s] walking, 0.3–1.0
    answers: str = "confirm"
    answer_delay: tuple[float, float] = (5.0, 40.0)  # [s]

    def __post_init__(self) -> None:
        if not 0.3 <= self.speed <= 1.0:
            raise ValueError(f"{self.person_id}: walking speed {self.speed} m/s outside 0.3–1.0")
        self.activities = sorted(self.activities, key=lambda a: a.start)

    def activity(self, t_day: float) -> Activity:
        """The activity at ``t_day`` [s after local midnight] (the first one before the first start)."""
        current = self.activities[0]
        for a in self.activities:
            if a.start <= t_day:
                current = a
        return current


@dataclass
class _Walker:
    x: float
    y: float
    theta: float
    posture: str
    place: str
    path: list[tuple[float, float]] = field(default_factory=list)


def _route(places: dict[str, Place], src: str, dst: str) -> list[tuple[float, float]]:
    """Waypoints from place ``src`` to place ``dst``: back out through src's waypoints, in through dst's."""
    a, b = places[src], places[dst]
    return [*reversed(a.via), *b.via, (b.x, b.y)]


class SimResidents:
    """Moves the world's persons through their routines; pure and time-explicit: ``step(t_day, dt)``.

    Each person walks the waypoint route to the place of their current activity at their speed, standing while
    walking, and takes the activity's posture on arrival; at the place ``AWAY`` they leave the world (out of
    the building) and come back through the same door. ``answer`` says what a person does when the tablet shows
    them a reminder — deterministic per (seed, person, occurrence) so a scenario knows its truth in advance.
    """

    def __init__(self, routines: list[Routine], places: dict[str, Place], seed: int) -> None:
        self.routines = {r.person_id: r for r in routines}
        self.places, self.seed = places, seed
        self._walkers: dict[str, _Walker] = {}
        self._falls: dict[str, tuple[float, float | None]] = {}  # person -> (when [s of day], heading [rad] or None)
        self.fallen: dict[str, float] = {}  # person -> when they fell [s of day]
        self._sent: dict[str, Activity] = {}  # person -> where they were sent, overriding their routine

    def attach(self, world: World, t_day: float) -> None:
        """Put every person where their routine has them at ``t_day`` (a fresh world after a restart, too)."""
        for pid, routine in self.routines.items():
            w = self._walkers.get(pid)
            if w is None:
                a = routine.activity(t_day)
                p = self.places[a.place]
                w = _Walker(p.x, p.y, p.theta, a.posture, a.place)
                self._walkers[pid] = w
            self._sync(world, pid, w)

    def fall_at(self, pid: str, t_day: float, theta: float | None = None) -> None:
        """``pid`` falls where they are at ``t_day`` [s of day] (mid-walk too) and lies there until helped up;
        lying with their head towards ``theta`` [rad], or a heading drawn from (seed, person, time)."""
        if pid not in self.routines:
            raise KeyError(f"no routine for {pid!r}")
        self._falls[pid] = (t_day, theta)

    def send(self, pid: str, place: str, posture: str, t_day: float) -> None:
        """``pid`` leaves their routine now and walks to ``place`` to take ``posture`` there (until helped up)."""
        if place not in self.places:
            raise KeyError(f"no place {place!r}")
        self._sent[pid] = Activity(t_day, place, posture)

    def help_up(self, pid: str, t_day: float) -> None:
        """Staff helped ``pid`` up and to the place of their activity at ``t_day``; their routine goes on."""
        self._sent.pop(pid, None)
        if self.fallen.pop(pid, None) is not None:
            a = self.routines[pid].activity(t_day)
            p = self.places[a.place]
            w = self._walkers[pid]
            w.x, w.y, w.theta, w.posture, w.place, w.path = p.x, p.y, p.theta, a.posture, a.place, []

    def _fall(self, pid: str, w: _Walker, t_day: float) -> bool:
        """Whether ``pid`` lies fallen at ``t_day`` (falling now if their time has come)."""
        if pid in self.fallen:
            return True
        at, theta = self._falls.get(pid, (math.inf, None))
        if t_day < at:
            return False
        del self._falls[pid]
        if theta is None:
            h = hashlib.sha256(f"{self.seed}:{pid}:fall:{at}".encode()).digest()
            theta = wrap_angle(int.from_bytes(h[:8], "big") / 2**64 * 2.0 * math.pi)
        w.path, w.posture, w.theta = [], "lying", theta
        self.fallen[pid] = t_day
        return True

    def step(self, world: World, t_day: float, dt: float) -> None:
        """Advance every person by ``dt`` [s] at local time of day ``t_day`` [s]."""
        for pid, routine in self.routines.items():
            w = self._walkers[pid]
            if self._fall(pid, w, t_day):
                self._sync(world, pid, w)
                continue
            a = self._sent.get(pid) or routine.activity(t_day)
            if a.place != w.place and not w.path:
                w.path = _route(self.places, w.place, a.place)
                w.place = a.place
                w.posture = "standing"
            if w.path:
                self._walk(w, routine.speed * dt)
                if not w.path:
                    p = self.places[w.place]
                    w.x, w.y, w.theta, w.posture = p.x, p.y, p.theta, a.posture
            elif w.posture != a.posture:
                w.posture = a.posture
            self._sync(world, pid, w)

    def _walk(self, w: _Walker, dist: float) -> None:
        while w.path and dist > 0:
            tx, ty = w.path[0]
            d = math.hypot(tx - w.x, ty - w.y)
            if d > 1e-9:
                w.theta = wrap_angle(math.atan2(ty - w.y, tx - w.x))
            if d <= dist:
                w.x, w.y = tx, ty
                w.path.pop(0)
                dist -= d
            else:
                w.x += (tx - w.x) * dist / d
                w.y += (ty - w.y) * dist / d
                dist = 0.0

    def _sync(self, world: World, pid: str, w: _Walker) -> None:
        present = pid in {p.id for p in world.persons}
        gone = w.place == AWAY and not w.path
        if gone:
            if present:
                world.remove_person(pid)
            return
        if not present:
            world.add_person(SimPerson(pid, w.x, w.y, w.theta, w.posture))
            return
        cur = world.person(pid)
        if (cur.x, cur.y, cur.theta, cur.posture) != (w.x, w.y, w.theta, w.posture):
            world.move_person(pid, w.x, w.y, w.theta, w.posture)

    def where(self, pid: str) -> tuple[str, str, bool]:
        """(place, posture, walking) of a person now."""
        w = self._walkers[pid]
        return w.place, w.posture, bool(w.path)

    def answer(self, pid: str, occurrence_key: str) -> tuple[str, float] | None:
        """What ``pid`` does when shown ``occurrence_key``: ('confirm', delay [s]) or None (no answer).

        Asleep (lying) and 'never' residents do not answer; the delay is drawn from a hash of (seed, person,
        occurrence), so it is the same in every run and does not depend on what else happened.
        """
        routine = self.routines.get(pid)
        w = self._walkers.get(pid)
        if routine is None or w is None or routine.answers == "never" or w.posture == "lying":
            return None
        h = hashlib.sha256(f"{self.seed}:{pid}:{occurrence_key}".encode()).digest()
        u = int.from_bytes(h[:8], "big") / 2**64
        lo, hi = routine.answer_delay
        return "confirm", lo + u * (hi - lo)
