"""The reminder task: find the resident (tracked, else room and usual places, looking around), approach, show, wait."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ...messages import Pose2D, Twist
from ...tasks.manager import Behaviour, Outcome
from ...tasks.model import TaskState

NOT_FOUND = "resident not found"
UNANSWERED = "unanswered"


@dataclass(frozen=True)
class DeliveryPlan:
    """What one delivery needs: whom to find (a detector track id, or None), where to look, how to ask."""

    person_id: str | None
    places: list[tuple[str, Pose2D]]
    mode: str
    preferred_distance: float | None
    needs_confirmation: bool
    reask_interval: float  # [s] between asks while unanswered
    reask_count: int  # asks after the first
    look_around_speed: float  # [rad/s]
    reapproach: int  # searches again after losing the person while approaching
    axis_wait: float = 0.0  # [s] at the resident, shown once the axis is settled or after this long


class DeliveryBehaviour(Behaviour):
    """Phases: search (go to each place in turn, turn on the spot there) → approach → raise (until the tablet axis
    has reached the resident's height, at most axis_wait) → wait for the answer.

    The person is looked for at every step: as soon as the detector tracks them, the paper's approach starts.
    A resident without a track id is served at their room. ``answer()`` (from the API) ends the task.
    """

    def __init__(
        self,
        plan: DeliveryPlan,
        find: Callable[[], dict[str, Any] | None],
        navigate: Callable[[Pose2D], Behaviour],
        approach: Callable[[], Behaviour],
        on_shown: Callable[[int], None],
        axis_at: Callable[[str], bool] = lambda preset: True,
    ) -> None:
        self.plan, self.find, self.navigate, self.approach, self.on_shown = plan, find, navigate, approach, on_shown
        self.axis_at = axis_at
        self.raise_t0 = 0.0
        self.posture = "sitting"  # the person's posture at the arrival: the preset the tablet moves to
        self.axis_waited: float | None = None  # [s] from arrival until shown, the last time
        self.phase = "start"
        self.inner: Behaviour | None = None
        self.place = -1
        self.look_t0 = 0.0
        self.asks = 0
        self.last_ask = 0.0
        self.lost = 0
        self.answer_given: str | None = None
        self.searched: list[str] = []

    def answer(self, what: str) -> None:
        self.answer_given = what

    def progress(self) -> dict[str, Any]:
        where = self.plan.places[self.place][0] if 0 <= self.place < len(self.plan.places) else None
        out = {"phase": self.phase, "place": where, "searched": list(self.searched), "asks": self.asks,
               "axis_waited_s": None if self.axis_waited is None else round(self.axis_waited, 2)}
        if self.inner is not None:  # the drive or approach under way: its goal, state and why
            out["drive"] = self.inner.progress()
        return out

    def stop(self) -> None:
        self._drop_inner()

    def _drop_inner(self) -> None:
        if self.inner is not None:
            self.inner.stop()
            self.inner = None

    def step(self, t: float, ctx: Any) -> Twist | Outcome:
        if self.answer_given is not None:
            return Outcome(TaskState.SUCCEEDED, None, f"answered: {self.answer_given}")
        if self.phase == "wait":
            return self._wait(t)
        if self.phase == "raise":
            return self._raise(t)
        if self.phase != "approach" and self.plan.person_id is not None and self.find() is not None:
            self._drop_inner()
            self.phase, self.inner = "approach", self.approach()
        if self.phase == "start":
            return self._next_place(t)
        if self.phase == "look":
            if (t - self.look_t0) * self.plan.look_around_speed >= 2.0 * math.pi:
                return self._next_place(t)
            return Twist(0.0, self.plan.look_around_speed)
        out = self.inner.step(t, ctx)
        if not isinstance(out, Outcome):
            return out
        self.posture = getattr(self.inner, "arrived_posture", None) or self.posture
        self.inner = None
        if self.phase == "approach":
            if out.state is TaskState.SUCCEEDED:  # the tablet is on its way to the resident's height
                self.phase, self.raise_t0 = "raise", t
                return Twist()
            if out.reason == "person lost" and self.lost < self.plan.reapproach:
                self.lost += 1
                self.place = -1
                return self._next_place(t)
            return Outcome(TaskState.FAILED, out.reason, out.detail)
        # phase "goto": at the place (or it cannot be reached: try the next one)
        if out.state is TaskState.SUCCEEDED:
            if self.plan.person_id is None:
                return self._arrive(t)
            self.phase, self.look_t0 = "look", t
            return Twist()
        return self._next_place(t)

    def _next_place(self, t: float) -> Twist | Outcome:
        self.place += 1
        if self.place >= len(self.plan.places):
            return Outcome(TaskState.FAILED, NOT_FOUND, "searched " + (", ".join(self.searched) or "nowhere"))
        name, pose = self.plan.places[self.place]
        self.searched.append(name)
        self.phase, self.inner = "goto", self.navigate(pose)
        return Twist()

    def _raise(self, t: float) -> Twist | Outcome:
        """Shown once the axis reports the tablet at the arrival posture's preset, or after axis_wait at most."""
        waited = t - self.raise_t0
        if self.axis_at(self.posture) or waited >= self.plan.axis_wait:
            self.axis_waited = waited
            return self._arrive(t)
        return Twist()

    def _arrive(self, t: float) -> Twist | Outcome:
        self.phase, self.asks, self.last_ask = "wait", 1, t
        self.on_shown(1)
        if not self.plan.needs_confirmation:
            return Outcome(TaskState.SUCCEEDED, None, "shown")
        return Twist()

    def _wait(self, t: float) -> Twist | Outcome:
        if t - self.last_ask < self.plan.reask_interval:
            return Twist()
        if self.asks > self.plan.reask_count:
            return Outcome(TaskState.FAILED, UNANSWERED, f"asked {self.asks} times")
        self.asks += 1
        self.last_ask = t
        self.on_shown(self.asks)
        return Twist()
