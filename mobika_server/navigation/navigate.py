"""The navigate behaviour: plan on the global costmap, follow on the local one, replan, recover, or fail.

Waiting for a person in the way is bounded: after ``person_notice_after`` [s] of waiting (summed over the task) the
tablet is asked to say "May I pass?", after ``person_detour_after`` a way around is planned that keeps
``person_keepout`` from the person, and after ``person_give_up`` the task fails as ``blocked by person``. An overall
watchdog ends any behaviour that makes no progress toward its goal for ``watchdog_time`` (one recovery first).
A declared pose not yet checked against the whole map is waited for, standing, up to ``pose_check_wait``.
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..messages import Pose2D, Twist
from ..planning.global_planner import NoPathError
from ..tasks.manager import Behaviour, Outcome
from ..tasks.model import Reason, TaskState
from .config import NavigationConfig
from .perception import CostmapUpdater
from .person_wait import NO_PATH_NEAR, PERSON_BODY, PersonWait, nearest

GOAL_SLACK = 0.02  # [m] beyond the controller's xy tolerance (the robot coasts a little after the last command)
from .recovery import SEQUENCE, BackUp, Recovery


@dataclass
class NavContext:
    """What a behaviour may look at and use in one control period (built by the runtime)."""

    pose: Pose2D
    velocity: Twist
    quality: str
    bumper: bool
    costmap: CostmapUpdater
    radius: float
    dt: float
    request_plan: Callable[..., asyncio.Future[Any]]
    persons: list[tuple[float, float]] = field(default_factory=list)
    notify: Callable[[dict[str, Any]], None] = lambda _event: None
    checking_pose: bool = False  # a declared pose awaits its check against the whole map
    keepout: list[tuple[float, float, float, float]] = field(default_factory=list)  # a behaviour's own discs


class NavigateBehaviour(Behaviour):
    """Drives to ``goal``; replans every replan_period and when blocked; runs recoveries before giving up."""

    def __init__(self, goal: Pose2D, cfg: NavigationConfig, controller: Any, progress_checker: Any) -> None:
        self.goal = goal
        self.cfg = cfg
        self.controller = controller
        self.progress_checker = progress_checker
        self.path: Any = None
        self._future: asyncio.Future[Any] | None = None
        self._plan_t = -math.inf
        self._want_plan = True
        self._blocked_since: float | None = None
        self._bumped = False
        self._replanned_at_end = False  # arrived at a plan's end short of the goal: planned afresh from there once
        self.recovery: Recovery | None = None
        self.recoveries = 0
        self._next_recovery = 0
        self._state = "planning"
        self._remaining: float | None = None
        self._last_failure: tuple[str, str] | None = None
        self.persons = PersonWait(cfg, controller.cfg.person_stop_radius)
        self._no_path: str | None = None
        self._watch_best: float | None = None
        self._watch_t = 0.0
        self._watch_recovered = False
        self._pose_wait = 0.0  # [s] stood waiting for a declared pose's check

    def retarget(self, goal: Pose2D) -> None:
        """Drive to a new goal from here on (the current path is followed until the new plan arrives)."""
        if self._watch_best is not None:  # the best distance so far, carried over to the new goal (triangle bound)
            self._watch_best += math.hypot(goal.x - self.goal.x, goal.y - self.goal.y)
        self.goal = goal
        self._want_plan = True

    def progress(self) -> dict[str, Any]:
        return {
            "state": self._state,
            "distance_to_goal": None if self._remaining is None else round(self._remaining, 3),
            "recoveries": self.recoveries,
            "recovery": self.recovery.name if self.recovery else None,
            "person_wait_s": round(self.persons.seconds, 2),
        }

    def stop(self) -> None:
        if self._future is not None:
            self._future.cancel()

    def step(self, t: float, ctx: NavContext) -> Twist | Outcome:
        if ctx.quality == "lost":
            return Outcome(TaskState.FAILED, Reason.LOCALIZATION_LOST, "the robot does not know where it is")
        if ctx.checking_pose and self._pose_wait < self.cfg.pose_check_wait:
            self._pose_wait += ctx.dt
            self._state = "waiting for the pose check"
            return Twist()
        if ctx.bumper and not self._bumped:
            return self._on_bump(t, ctx)
        self._bumped = ctx.bumper
        stuck = self._watchdog(t, ctx)
        if stuck is not None:
            return stuck
        if self.recovery is not None:
            cmd = self.recovery.step(t, ctx)
            if cmd is not None:
                return cmd
            self.recovery = None
            self.path = None
            self._want_plan = True
            self.progress_checker.reset()
        outcome = self._collect_plan(t, ctx)
        if outcome is not None:
            return outcome
        if self._future is None and (self._want_plan or t - self._plan_t >= self.cfg.replan_period):
            self._future = ctx.request_plan(ctx.pose, self.goal, keepout=self.persons.keepout(ctx.pose, ctx.persons, ctx.radius) + ctx.keepout,
                                            current=self.path)
            self._want_plan = False
        if self.path is None:
            self._state = "planning"
            if self._no_path is not None:
                return self._wait_for_person(ctx, f"no way past: {self._no_path}") or Twist()
            return Twist()
        return self._follow(t, ctx)

    def _on_bump(self, t: float, ctx: NavContext) -> Twist | Outcome:
        """Stop, mark what was hit just ahead, back off, then plan around it."""
        self._bumped = True
        p = ctx.pose
        ahead = ctx.radius + 0.5 * self.cfg.bumper_mark_radius
        ctx.costmap.costmap.mark_lethal(
            p.x + ahead * math.cos(p.theta), p.y + ahead * math.sin(p.theta), self.cfg.bumper_mark_radius
        )
        return self._recover_or_fail(Reason.BUMPER, "contact", first=BackUp)

    def _collect_plan(self, t: float, ctx: NavContext) -> Outcome | Twist | None:
        if self._future is None or not self._future.done():
            return None
        future, self._future = self._future, None
        if future.cancelled():
            return None
        err = future.exception()
        if err is not None:
            self.path = None
            if not isinstance(err, NoPathError):
                raise err
            self._plan_t = t
            if self.persons.detour is not None:  # no way around the person: wait on the usual path until the limit
                self.persons.detour = None
                self._want_plan = True
                return None
            person = nearest(ctx.pose, ctx.persons)
            if person is not None and math.hypot(person[0] - ctx.pose.x, person[1] - ctx.pose.y) < NO_PATH_NEAR:
                self._no_path = str(err)  # a person stands in the only way: wait for them (replanning) as above
                return None
            return self._recover_or_fail(Reason.NO_PATH, str(err))
        self.path = future.result()
        self._plan_t = t
        end = self.path.points[-1]
        if math.hypot(end[0] - self.goal.x, end[1] - self.goal.y) <= GOAL_SLACK:
            self._replanned_at_end = False  # a plan to the goal itself: a later moved end gets its fresh plan again
        self._no_path = None
        return None

    def _follow(self, t: float, ctx: NavContext) -> Twist | Outcome:
        result = self.controller.compute(ctx.pose, ctx.velocity, self.path, ctx.costmap.local_costmap(ctx.pose), ctx.persons, ctx.dt)
        self._remaining = math.dist((ctx.pose.x, ctx.pose.y), (self.goal.x, self.goal.y))
        self._state = result.state
        self.persons.forget_detour(ctx.persons)
        if result.state == "arrived":
            return self._arrived(ctx)
        if result.state == "blocked" and result.blocker == "person":
            self._blocked_since = None
            self.progress_checker.reset()
            return self._wait_for_person(ctx, result.detail) or result.cmd
        if result.state == "blocked":
            if self._blocked_since is None:
                self._blocked_since = t
            self._want_plan = True
            if t - self._blocked_since > self.cfg.blocked_timeout:
                self._blocked_since = None
                return self._recover_or_fail(Reason.BLOCKED, result.detail)
            return result.cmd
        self._blocked_since = None
        if not self.progress_checker.check(ctx.pose, t):
            return self._recover_or_fail(Reason.NO_PROGRESS, "stuck: too little movement")
        return result.cmd

    def _arrived(self, ctx: NavContext) -> Outcome | Twist:
        """Succeeded only within the controller's tolerance of the goal itself (the plan may end elsewhere, e.g. when
        the planner moved a goal that became occupied to the nearest free cell)."""
        tol = self.controller.cfg.xy_goal_tolerance
        if self._remaining <= tol + GOAL_SLACK:
            return Outcome(TaskState.SUCCEEDED, None, "goal reached")
        end = self.path.points[-1]
        if math.hypot(end[0] - self.goal.x, end[1] - self.goal.y) > GOAL_SLACK:  # the plan ended short of the goal
            if self._future is not None or self._want_plan:
                self._state = "replanning"
                return Twist()
            at_goal = nearest(self.goal, ctx.persons)
            if at_goal is not None and math.hypot(at_goal[0] - self.goal.x, at_goal[1] - self.goal.y) < ctx.radius + PERSON_BODY:
                # someone stands where the robot should end: wait for them (counted; replans every replan_period)
                return self._wait_for_person(ctx, "a person stands at the goal") or Twist()
            if not self._replanned_at_end:  # the goal was occupied when last planned: one fresh plan from here
                self._replanned_at_end, self._want_plan, self._state = True, True, "replanning"
                return Twist()
        return Outcome(
            TaskState.FAILED, Reason.GOAL_UNREACHABLE,
            f"stopped {self._remaining:.2f} m from the goal (tolerance {tol:.2f} m): the goal is occupied",
        )

    def _wait_for_person(self, ctx: NavContext, detail: str) -> Outcome | None:
        """A person stands where the robot must go: wait (counted), ask to pass, try a way around, then give up."""
        remaining = math.dist((ctx.pose.x, ctx.pose.y), (self.goal.x, self.goal.y))
        out = self.persons.step(ctx.pose, remaining, ctx.persons, ctx.dt, detail, ctx.notify)
        self._state = f"waiting for a person ({self.persons.seconds:.0f} s)"
        if isinstance(out, Outcome):
            return out
        self._want_plan = self._want_plan or out
        return None

    def _watchdog(self, t: float, ctx: NavContext) -> Outcome | Twist | None:
        """No progress toward the goal for watchdog_time, whatever the cause → one recovery, then fail."""
        remaining = math.dist((ctx.pose.x, ctx.pose.y), (self.goal.x, self.goal.y))
        if self._watch_best is None or remaining < self._watch_best - self.cfg.watchdog_distance:
            self._watch_best, self._watch_t = remaining, t
            return None
        if t - self._watch_t <= self.cfg.watchdog_time:
            return None
        detail = f"no progress toward the goal for {self.cfg.watchdog_time:.0f} s ({remaining:.2f} m away)"
        if self._watch_recovered or self.recoveries >= self.cfg.max_recoveries:
            return Outcome(TaskState.FAILED, Reason.NO_PROGRESS, detail)
        self._watch_recovered, self._watch_t = True, t
        self.recovery = None
        return self._recover_or_fail(Reason.NO_PROGRESS, detail)

    def _recover_or_fail(self, reason: str, detail: str, first: type[Recovery] | None = None) -> Twist | Outcome:
        if self.recoveries >= self.cfg.max_recoveries:
            return Outcome(TaskState.FAILED, reason, detail)
        kind = first or SEQUENCE[self._next_recovery % len(SEQUENCE)]
        if first is None:
            self._next_recovery += 1
        self.recoveries += 1
        self.recovery = kind(self.cfg.recovery)
        self._state = f"recovering ({kind.name}: {reason})"
        self.path = None
        return Twist()
