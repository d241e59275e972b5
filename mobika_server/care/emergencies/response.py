"""The emergency task: find the person (tracked, else search the place and the rooms nearest it, turning on
the spot, for someone seen lying recently), approach them beside the upper body (dropping them, seen up meanwhile),
stay until staff are there, return."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ...messages import Pose2D, Twist
from ...tasks.manager import Behaviour, Outcome
from ...tasks.model import Reason, TaskState
from .freshness import lying_now, seen_up

NOBODY_FOUND = "nobody found"


@dataclass(frozen=True)
class ResponsePlan:
    """Where to look; whom to help is asked each step (a later report may name the resident)."""

    origin: tuple[float, float] | None  # [m] where the event was reported
    places: list[tuple[str, Pose2D]]  # searched in turn: the place first, then the rooms nearest it
    home: Pose2D | None  # where the robot returns afterwards
    search_radius: float  # [m]
    look_around_speed: float  # [rad/s]
    reapproach: int
    here: bool = False  # Help pressed on the tablet: the person is at the robot, even when it does not see them
    relocalize_wait: float = 0.0  # [s] lost on the way home: turn on the spot this long for the relocalization
    lying_fresh: float = 2.0  # [s] lying is acted on only when seen this recently; seen up this long: not them


class ResponseBehaviour(Behaviour):
    """Phases: search (goto → look, place by place) → approach → stay (until released) → return.

    ``tracks()`` gives the tracked persons (id, x, y, posture, age and lying_age [s], ``freshness.with_ages``);
    ``person_id()`` the track of the person to help, if known (else: anyone seen lying within ``lying_fresh``, not
    in a bed (``in_bed(x, y)``), near the place or a searched place; one seen up while approached is dropped and the
    search goes on). As soon as they are tracked the paper's approach starts (for a lying person its lying search
    area: beside the upper body). ``notify(event, detail)`` reports the progress (searching, not_lying, arrived,
    nobody_found, returning).
    """

    def __init__(
        self,
        plan: ResponsePlan,
        tracks: Callable[[], list[dict[str, Any]]],
        person_id: Callable[[], str | None],
        in_bed: Callable[[float, float], bool],
        navigate: Callable[[Pose2D], Behaviour],
        approach: Callable[[str], Behaviour],
        notify: Callable[[str, dict[str, Any]], None],
    ) -> None:
        self.plan, self.tracks, self.person_id, self.in_bed = plan, tracks, person_id, in_bed
        self.navigate, self.approach, self.notify = navigate, approach, notify
        self.phase = "start"
        self.inner: Behaviour | None = None
        self.place = -1
        self.look_t0 = 0.0
        self.lost = 0
        self.target: str | None = None
        self.by_lying = False  # the target was taken for lying (no person named): verified while approached
        self.released = False
        self.searched: list[str] = []
        self.lost_since: float | None = None  # [s] the drive home failed for a lost pose: relocalizing since

    def release(self) -> None:
        """Staff are there (or the emergency is over): return."""
        self.released = True

    def progress(self) -> dict[str, Any]:
        out = {"phase": self.phase, "person_id": self.target, "searched": list(self.searched)}
        if self.inner is not None:  # the drive or approach under way: its goal, state and why
            out["drive"] = self.inner.progress()
        return out

    def stop(self) -> None:
        self._drop_inner()

    def _drop_inner(self) -> None:
        if self.inner is not None:
            self.inner.stop()
            self.inner = None

    def _find(self) -> str | None:
        tracks = self.tracks()
        pid = self.person_id()
        if pid is not None:
            return pid if any(t["id"] == pid for t in tracks) else None
        centres = [(p.x, p.y) for _, p in self.plan.places[: max(self.place + 1, 1)]]
        if self.plan.origin is not None:
            centres.append(self.plan.origin)
        near = [
            (min(math.hypot(t["x"] - cx, t["y"] - cy) for cx, cy in centres), t["id"])
            for t in tracks if lying_now(t, self.plan.lying_fresh) and not self.in_bed(t["x"], t["y"])
        ]
        near = [n for n in near if n[0] <= self.plan.search_radius]
        return min(near)[1] if near else None

    def step(self, t: float, ctx: Any) -> Twist | Outcome:
        if self.phase == "stay":
            if self.released:
                return self._go_home()
            return Twist()
        if self.phase == "return":
            return self._returning(t, ctx)
        if self.released:
            return self._go_home()
        if self.phase != "approach":
            found = self._find()
            if found is not None:
                self._drop_inner()
                self.target, self.by_lying = found, self.person_id() is None
                self.phase, self.inner = "approach", self.approach(found)
        elif self.by_lying and self._target_up():
            return self._person_up()
        if self.phase == "start" and self.plan.here:
            # someone pressed Help on the tablet: never drive away from them to search elsewhere
            self.phase = "stay"
            self.notify("unseen", {})
            return Twist()
        if self.phase == "start":
            return self._next_place()
        if self.phase == "look":
            if (t - self.look_t0) * self.plan.look_around_speed >= 2.0 * math.pi:
                return self._next_place()
            return Twist(0.0, self.plan.look_around_speed)
        out = self.inner.step(t, ctx)
        if not isinstance(out, Outcome):
            return out
        self.inner = None
        if self.phase == "approach":
            if out.state is TaskState.SUCCEEDED:
                self.phase = "stay"
                self.notify("arrived", {"person_id": self.target, "detail": out.detail})
                return Twist()
            if out.reason == "person lost" and self.lost < self.plan.reapproach:
                self.lost += 1
                self.place = -1
                self.searched.clear()
                return self._next_place()
            return Outcome(TaskState.FAILED, out.reason, out.detail)
        self.phase, self.look_t0 = "look", t  # at the place, or it cannot be reached: look around from here
        return Twist()

    def _target_up(self) -> bool:
        track = next((t for t in self.tracks() if t["id"] == self.target), None)
        return track is not None and seen_up(track, self.plan.lying_fresh)

    def _person_up(self) -> Twist | Outcome:
        """The person taken for lying is seen sitting or standing: not the one to help; search the place again."""
        self._drop_inner()
        self.notify("not_lying", {"person_id": self.target})
        self.target, self.by_lying = None, False
        if self.place >= 0:
            self.place -= 1
        return self._next_place()

    def _next_place(self) -> Twist | Outcome:
        self.place += 1
        if self.place >= len(self.plan.places):
            self.notify("nobody_found", {"searched": list(self.searched)})
            self.released = True
            return self._go_home()
        name, pose = self.plan.places[self.place]
        self.searched.append(name)
        self.notify("searching", {"place": name})
        self.phase, self.inner = "goto", self.navigate(pose)
        return Twist()

    def _go_home(self) -> Twist | Outcome:
        self._drop_inner()
        if self.plan.home is None:
            return self._done()
        self.notify("returning", {})
        self.phase, self.inner = "return", self.navigate(self.plan.home)
        return Twist()

    def _returning(self, t: float, ctx: Any) -> Twist | Outcome:
        if self.inner is None:
            return self._relocalizing(t, ctx)
        out = self.inner.step(t, ctx)
        if not isinstance(out, Outcome):
            return out
        self.inner = None
        if out.reason is Reason.LOCALIZATION_LOST and self.plan.relocalize_wait > 0.0:
            self.lost_since = t
            self.notify("relocalizing", {"detail": out.detail})
            return Twist()
        self.notify("returned", {"reached": out.state is TaskState.SUCCEEDED})
        return self._done()

    def _relocalizing(self, t: float, ctx: Any) -> Twist | Outcome:
        """Lost on the way home: turn on the spot (new views for the global search, merged by odometry) until the
        pose is found again, then drive home again; give up after relocalize_wait."""
        if ctx.quality != "lost":
            self.lost_since = None
            self.notify("returning", {"relocalized": True})
            self.inner = self.navigate(self.plan.home)
            return Twist()
        if t - self.lost_since > self.plan.relocalize_wait:
            self.notify("returned", {"reached": False, "detail": "still lost"})
            return self._done()
        return Twist(0.0, self.plan.look_around_speed)

    def _done(self) -> Outcome:
        if self.target is None and self.plan.here:
            return Outcome(TaskState.SUCCEEDED, None, "stayed at the tablet until staff came")
        if self.target is None:
            return Outcome(TaskState.SUCCEEDED, None, NOBODY_FOUND + ": searched " + ", ".join(self.searched))
        return Outcome(TaskState.SUCCEEDED, None, f"helped {self.target}")
