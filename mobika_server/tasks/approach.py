"""The approach task (paper §IV): recompute the best pose around a person continuously and drive there."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Annotated, Any, Literal

from pydantic import Field

from ..config_base import Section
from ..geometry import wrap_angle
from ..messages import Pose2D, Twist
from ..navigation.navigate import NavContext, NavigateBehaviour
from ..perception.persons import Detection, PersonTracker
from ..planning.approach import (
    ApproachConfig,
    ApproachPlan,
    ApproachTracker,
    facing,
    plan_approach,
)
from .body_keepout import torso_keepout
from .manager import Behaviour, Outcome
from .model import Reason, TaskState
from .still_person import StillEstimate

Mode = Literal["auto", "front", "sides"]
SEARCH_POSTURE = {"front": "standing", "sides": "sitting"}  # which of the paper's search areas a mode uses


class ApproachTaskConfig(Section):
    """[approach_task]: how often the goal is recomputed and when the task gives up."""

    rate: float = Field(20.0, ge=1, le=50, description="[Hz] goal recomputation while approaching (at most the control rate)")
    no_pose_grace: float = Field(2.0, ge=0, le=30, description="[s] without any reachable pose before recovering")
    no_pose_recoveries: int = Field(
        1, ge=0, le=5, description="times the robot clears the sensor layers and looks all round (as navigate's "
        "recovery) when no pose is reachable, before the task fails 'no reachable pose'"
    )
    retarget_distance: float = Field(
        0.02, ge=0, le=1, description="[m] goal change that triggers a replan (below xy_tolerance, so the robot "
        "ends within xy_tolerance of the goal chosen last)"
    )
    retarget_angle_deg: float = Field(
        1.5, ge=0, le=90, description="[deg] goal heading change that triggers a replan (below yaw_tolerance_deg)"
    )
    xy_tolerance: float = Field(
        0.03, gt=0, le=0.5, description="[m] the approach ends this close to the chosen cell's centre (the navigate "
        "controller's xy_goal_tolerance, made tight so the final distance stays within [r_min, r_max])"
    )
    yaw_tolerance_deg: float = Field(
        2.0, gt=0, le=45, description="[deg] the approach ends this close to facing the person's centre"
    )
    relax_after: float = Field(
        1.0, ge=0, le=30, description="[s] the search area has had no usable cell this long: search all round the "
        "person ([approach] fallback_r_max); a moment's flicker of the marks does not send the robot elsewhere"
    )
    settle_after: float = Field(
        6.0, ge=0, le=60, description="[s] within [approach] lock_distance of its goals this long without arriving "
        "(the cells of a tight spot flicker between usable and not as the lidar's marks move), the robot stays where "
        "it is if that is within r_min..fallback_r_max of the person, and turns to face them; 0: never"
    )
    occupied_retries: int = Field(
        3, ge=0, le=10, description="times the drive may stop short of its goal because the planner found the "
        "goal's cell occupied (a mark the approach's own rating did not have yet) before the task fails; within "
        "r_min..fallback_r_max of the person the robot stays there instead, facing them"
    )
    lost_timeout: float = Field(
        45.0, gt=0, le=600, description="[s] the person unseen this long in all (tracks drop after [persons] timeout), "
        "the task fails with 'person lost'; until then the robot drives to where they were last seen and looks round"
    )
    look_around_speed: float = Field(
        0.8, ge=0.1, le=1.5, description="[rad/s] turning on the spot at the last-seen goal while the person is unseen"
    )
    still_window: float = Field(
        5.0, ge=0, le=60, description="[s] a lying person's position and heading are the mean of their "
        "detections of this long since they last moved (the detector's noise moves a lying person's search area "
        "by centimetres and the cells at its edges in and out); 0: the latest detection as it is"
    )
    still_radius: float = Field(
        0.25, gt=0, le=2.0, description="[m] a detection this far from that mean: the person moved, the mean starts "
        "afresh"
    )
    preferred_distances: dict[str, Annotated[float, Field(ge=0.3, le=2.0)]] = Field(
        default_factory=dict, description="[m] per person id: the distance that person likes (c_dist = |r − r_pref|)"
    )


def approach_config(cfg: Any) -> ApproachConfig:
    """[approach] as the robot plans with it (``cfg`` the whole config): detector_near unset is 0, but when the
    simulator's camera model is the detector, its robot camera's near limit (mount x + range_min)."""
    a = cfg.approach
    if a.detector_near is not None:
        return a
    near = 0.0
    det = None if cfg.sim is None else cfg.sim.detector
    if det is not None and det.enabled and det.model == "camera" and det.robot_camera.enabled:
        near = max(det.robot_camera.x, 0.0) + det.robot_camera.range_min
    return ApproachConfig.model_validate({**a.model_dump(), "detector_near": near})


def search_posture(mode: str, posture: str) -> str:
    """The posture whose search area is used: a lying person always gets the lying area; else the mode decides."""
    if posture == "lying" or mode == "auto":
        return posture
    return SEARCH_POSTURE[mode]


class ApproachBehaviour(Behaviour):
    """Tracks one person; each recompute rates the cells around them (with hysteresis) and retargets the drive."""

    def __init__(
        self,
        person_id: str,
        mode: str,
        preferred_distance: float | None,
        tracks: PersonTracker,
        now: Callable[[], float],
        navigate: Callable[[Pose2D, float, float], NavigateBehaviour],
        cfg: ApproachConfig,
        task_cfg: ApproachTaskConfig,
        on_arrival: Callable[[str], None],
    ) -> None:
        self.person_id, self.mode, self.preferred = person_id, mode, preferred_distance
        self.tracks, self.now, self.navigate = tracks, now, navigate
        self.cfg, self.task_cfg, self.on_arrival = cfg, task_cfg, on_arrival
        self.tracker = ApproachTracker(cfg)
        self.nav: NavigateBehaviour | None = None
        self.plan: ApproachPlan | None = None
        self.recomputes = 0
        self._last = -math.inf
        self._no_pose_since: float | None = None
        self._near_since: float | None = None
        self._strict_failed_since: float | None = None
        self._settled: tuple[Pose2D, Pose2D] | None = None  # (goal where the robot stayed, the person then)
        self._posture = "standing"
        self._seen: Detection | None = None  # the person's last detection, kept while the track is gone
        self._still = StillEstimate(task_cfg.still_radius, task_cfg.still_window)
        self._raw: Detection | None = None  # the track's latest detection as reported
        self._lost_since: float | None = None
        self._look: LookAround | None = None
        self._recovery: LookAround | None = None  # clearing the sensor layers done, looking all round
        self.recoveries = 0
        self.occupied = 0  # drives that stopped short at an occupied goal cell
        self.arrived_posture: str | None = None  # the posture whose preset the tablet was sent to on arrival

    def progress(self) -> dict[str, Any]:
        goal = self.tracker.goal if self._settled is None else self._settled[0]
        out = {
            "person_id": self.person_id,
            "recomputes": self.recomputes,
            "goal": None if goal is None else {"x": goal.x, "y": goal.y, "theta": goal.theta},
            "goal_reason": "settled" if self._settled is not None else self.tracker.reason,
            "person_seen": self._lost_since is None,
            "relaxed": bool(self.plan is not None and self.plan.relaxed and self._settled is None),
        }
        if self._look is not None:
            out["looking_around"] = True
        if self.recoveries:
            out["approach_recoveries"] = self.recoveries
        if self.occupied:
            out["goals_occupied"] = self.occupied
        if self.nav is not None:
            out.update(self.nav.progress())
        return out

    def stop(self) -> None:
        if self.nav is not None:
            self.nav.stop()

    def step(self, t: float, ctx: NavContext) -> Twist | Outcome:
        d = self._person(t)
        if isinstance(d, Outcome):
            return d
        person = Pose2D(d.x, d.y, d.theta)
        self._posture = d.posture
        if self._look is not None:
            turn = self._look.step(ctx.pose.theta)
            return self._lost(t, "looked all round") if turn is None else turn
        if self._recovery is not None:
            turn = self._recovery.step(ctx.pose.theta)
            if turn is not None:
                return turn
            self._recovery, self._last = None, -math.inf  # looked all round: rate the cells afresh
        if t - self._last >= 0.999 / self.task_cfg.rate:
            self._last = t
            outcome = self._recompute(t, ctx, person)
            if outcome is not None:
                return outcome
        if self.nav is None:
            return Twist()
        raw = self._raw  # ctx.persons holds the tracks' latest detections, not the mean: leave this person out
        ctx.persons = [p for p in ctx.persons if math.hypot(p[0] - raw.x, p[1] - raw.y) > 0.05]
        ctx.keepout = torso_keepout(Pose2D(raw.x, raw.y, raw.theta), raw.posture, ctx.radius, ctx.pose, self.nav.goal)
        out = self.nav.step(t, ctx)
        if isinstance(out, Outcome) and out.state is TaskState.FAILED and out.reason == Reason.GOAL_UNREACHABLE:
            return self._goal_occupied(ctx.pose, out)
        if isinstance(out, Outcome) and out.state is TaskState.SUCCEEDED:
            if self._lost_since is not None:  # at the goal round where they were last seen, and not seen: look round
                self._look = LookAround(self.task_cfg.look_around_speed, ctx.pose.theta)
                return Twist()
            self.on_arrival(d.posture)
            self.arrived_posture = d.posture
            dist = math.hypot(ctx.pose.x - d.x, ctx.pose.y - d.y)
            return Outcome(TaskState.SUCCEEDED, None, f"{dist:.2f} m from {self.person_id}")
        return out

    def _person(self, t: float) -> Detection | Outcome:
        """The person's current detection (a lying one's: the mean of the recent ones), else the last one (the
        robot keeps going there); 'person lost' when the track never existed or has been gone for lost_timeout."""
        track = self.tracks.get(self.person_id, self.now())
        if track is not None:
            self._lost_since = None
            if self._look is not None:  # seen again while looking round at the goal: approach afresh from here
                self.stop()
                self._look, self._settled, self.nav = None, None, None
                self.tracker.reset()
                self._last = -math.inf
            self._raw = track.latest
            self._seen = self._still.update(track.latest)
            return self._seen
        if self._seen is None:
            return Outcome(TaskState.FAILED, "person lost", f"{self.person_id!r} not seen for {self.tracks.cfg.timeout} s")
        if self._lost_since is None:
            self._lost_since = t
        if t - self._lost_since > self.task_cfg.lost_timeout:
            return self._lost(t, f"not found within lost_timeout ({self.task_cfg.lost_timeout} s)")
        return self._seen

    def _lost(self, t: float, why: str) -> Outcome:
        s = self._seen
        unseen = t - (self._lost_since if self._lost_since is not None else t) + self.tracks.cfg.timeout
        detail = (f"{self.person_id!r} not seen for {unseen:.0f} s: went to where they were last seen "
                  f"({s.x:.2f}, {s.y:.2f}) and {why}")
        return Outcome(TaskState.FAILED, "person lost", detail)

    def _recompute(self, t: float, ctx: NavContext, person: Pose2D) -> Outcome | None:
        if self._settled is not None:
            if math.hypot(person.x - self._settled[1].x, person.y - self._settled[1].y) <= self.cfg.reset_move:
                return None
            self._settled, self._near_since = None, None
            self.tracker.reset()
        posture = search_posture(self.mode, self._posture)
        relax = self._strict_failed_since is not None and t - self._strict_failed_since >= self.task_cfg.relax_after
        self.plan = plan_approach(
            ctx.costmap.global_costmap(), ctx.pose, person, posture, self.cfg, self.preferred,
            view=ctx.costmap.view_blockers(), walls=ctx.costmap.view_walls(), body_posture=self._posture, relax=relax,
            clearance=ctx.radius + self.cfg.goal_clearance,
        )
        self.recomputes += 1
        if self.plan.goal is not None and not self.plan.relaxed:
            self._strict_failed_since = None
        elif self._strict_failed_since is None:
            self._strict_failed_since = t
        goal = self.tracker.update(self.plan, ctx.pose, t)
        if goal is None:
            if self._no_pose_since is None:
                self._no_pose_since = t
            if t - self._no_pose_since > self.task_cfg.no_pose_grace:
                return self._recover(ctx)
            return None
        self._no_pose_since = None
        if self._settle(t, ctx.pose, goal):
            return None
        if self.nav is None:
            self.nav = self.navigate(goal, self.task_cfg.xy_tolerance, self.task_cfg.yaw_tolerance_deg)
        elif self._differs(goal, self.nav.goal):
            self.nav.retarget(goal)
        return None

    def _recover(self, ctx: NavContext) -> Outcome | None:
        """No reachable pose for no_pose_grace: clear the sensor layers (a stale mark may wall the person in) and
        look all round, no_pose_recoveries times; then fail."""
        if self.recoveries >= self.task_cfg.no_pose_recoveries:
            after = f" (after {self.recoveries} recoveries: cleared the sensor layers, looked all round)"
            return Outcome(TaskState.FAILED, "no reachable pose", self.plan.reason + (after if self.recoveries else ""))
        self.recoveries += 1
        ctx.costmap.costmap.clear_obstacles()
        self.stop()
        self.nav, self._no_pose_since, self._settled, self._near_since = None, None, None, None
        self.tracker.reset()
        self._recovery = LookAround(self.task_cfg.look_around_speed, ctx.pose.theta)
        return None

    def _goal_occupied(self, pose: Pose2D, failed: Outcome) -> Twist | Outcome:
        """The drive stopped short: its planner found the goal's cell occupied. Near enough to the person, stay and
        turn to them; else rate the cells afresh from here (occupied_retries times), then fail as the drive did."""
        self.occupied += 1
        stay = self._stay_pose(pose)
        if stay is not None:
            self._settled = (stay, self.plan.person)
            self.nav = self.navigate(stay, self.task_cfg.xy_tolerance, self.task_cfg.yaw_tolerance_deg)
            return Twist()
        if self.occupied > self.task_cfg.occupied_retries:
            return failed
        self.nav, self._near_since, self._last = None, None, -math.inf
        self.tracker.reset()
        return Twist()

    def _stay_pose(self, pose: Pose2D) -> Pose2D | None:
        """Here, facing the person, if here is within r_min..fallback_r_max of them; else None."""
        center = self.plan.center
        r = math.hypot(pose.x - center[0], pose.y - center[1])
        if not self.cfg.r_min - self.task_cfg.xy_tolerance <= r <= max(self.cfg.fallback_r_max, self.cfg.r_max):
            return None
        return facing(pose.x, pose.y, center)

    def _settle(self, t: float, pose: Pose2D, goal: Pose2D) -> bool:
        """Near the goals for settle_after without arriving: stay here, facing the person, if that is close enough."""
        if math.hypot(pose.x - goal.x, pose.y - goal.y) >= self.cfg.lock_distance:
            self._near_since = None
            return False
        if self._near_since is None:
            self._near_since = t
        if self.nav is None or self.task_cfg.settle_after <= 0 or t - self._near_since < self.task_cfg.settle_after:
            return False
        stay = self._stay_pose(pose)
        if stay is None:
            return False
        self._settled = (stay, self.plan.person)
        self.nav.retarget(stay)
        return True

    def _differs(self, a: Pose2D, b: Pose2D) -> bool:
        far = math.hypot(a.x - b.x, a.y - b.y) > self.task_cfg.retarget_distance
        return far or abs(wrap_angle(a.theta - b.theta)) > math.radians(self.task_cfg.retarget_angle_deg)


class LookAround:
    """Turns on the spot through a full circle; ``step`` gives the velocity, or None once round."""

    def __init__(self, speed: float, theta: float) -> None:
        self.speed, self._last, self.turned = speed, theta, 0.0

    def step(self, theta: float) -> Twist | None:
        self.turned += abs(wrap_angle(theta - self._last))
        self._last = theta
        return None if self.turned >= 2.0 * math.pi else Twist(0.0, self.speed)
