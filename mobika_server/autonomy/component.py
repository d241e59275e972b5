"""The autonomy component: dock/undock/patrol task types, the battery plan and the day plan, ticked together."""

from __future__ import annotations

import logging
import math
import uuid
from datetime import datetime, timedelta
from typing import Any, ClassVar
from zoneinfo import ZoneInfo

from ..auth import Role
from ..component import Component, Core
from ..errors import BatteryCritical, InvalidRequest, MobikaError
from ..messages import Pose2D
from ..scopes import Scope
from ..tasks.model import Task, TaskState
from . import store
from .battery_plan import DOCKING, BatteryPlan, PlanInputs, trip_allows, trip_need
from .config import AutonomyConfig
from .dayplan import DayPlan, Job, Run, decide, paused_reason
from .dock_shape import DEFAULT_SHAPE, compose, dock_error
from .dock_task import DockBehaviour, UndockBehaviour, contact
from .model import JobBody
from .patrol import PatrolBehaviour
from .router import router

log = logging.getLogger(__name__)
TOPIC = "autonomy"
EXEMPT = frozenset({"emergency"}) | DOCKING  # tasks the charge never holds back
PLANNED_PRIORITY = 35  # a planned job of a type without its own default (e.g. a drinks round); README "Priorities"
PAUSED = "paused for charging"


class NotFound(MobikaError):
    """No planned job has this id (404)."""


class AutonomyComponent(Component):
    name = "autonomy"
    routers = (router,)
    topics: ClassVar = {TOPIC: Scope.PLAN_WRITE}
    migrations = store.MIGRATIONS
    cfg: AutonomyConfig

    @classmethod
    def section(cls, cfg: Any) -> AutonomyConfig | None:
        sec = getattr(cfg, cls.name, None)
        return sec if sec is not None and sec.enabled else None

    def __init__(self, core: Core, cfg: AutonomyConfig) -> None:
        super().__init__(core, cfg)
        self.battery_cfg = core.cfg.battery
        self.plan = BatteryPlan(self.battery_cfg, cfg)
        self.day = DayPlan()
        self.zone = ZoneInfo(cfg.timezone)
        self.dockings: list[dict[str, Any]] = []
        self._dock_task: Task | None = None
        self._docked_at: Pose2D | None = None
        self._idle_since = 0.0
        self._running: dict[str, Run] = {}
        self.alerts_raised: list[str] = []
        self._reporting: set[str] = set()  # persons whose fall found on a round is being reported

    # ---- lifecycle -------------------------------------------------------------------------------
    async def start(self) -> None:
        for task_type, factory in (("dock", self._dock), ("undock", self._undock), ("patrol", self._patrol)):
            self.core.register_task_type(task_type, factory)
        self.core.check_submissions(self._check)
        now = self.core.epoch_now()
        for job_id, body, _ in await self.core.store.call(store.load_jobs):
            self.day.set_job(self._job(job_id, JobBody.model_validate(body)), now)
        for run in await self.core.store.call(store.load_runs, now - 86400.0):
            if run.state in ("pending", "waiting", "running", "paused"):
                run.state, run.reason = "skipped", "the robot restarted before it ran"
                await self.core.store.call(store.save_run, run, now)
            self.day.runs[(run.job_id, run.due)] = run
        self._idle_since = self.core.now()
        self.core.spawn("autonomy.tick", self._run)

    async def _run(self) -> None:
        while True:
            await self.step()
            await self.core.sleep(self.cfg.tick)

    def diagnostics(self) -> dict[str, Any]:
        return {"battery_plan": self.plan.state, "docked": self.docked(), "dockings": len(self.dockings),
                "jobs": len(self.day.jobs)}

    # ---- the dock --------------------------------------------------------------------------------
    def dock_pose(self) -> Pose2D | None:
        """The dock's apex in the map, from the named docked pose ``[battery] charge_location``."""
        docked = self.core.locations().get(self.battery_cfg.charge_location)
        return None if docked is None else compose(docked, Pose2D(DEFAULT_SHAPE.docked_distance, 0.0, math.pi))

    def docked(self) -> bool:
        """On the charger: its current flows, or the last docking succeeded and the robot has not moved since
        (a charger that finished stops its current)."""
        if contact(self.core.battery(), self.cfg.dock):
            return True
        p, q = self._docked_at, self.core.pose()
        return p is not None and math.hypot(p.x - q.x, p.y - q.y) < 0.05

    def _dock(self, task: Task) -> DockBehaviour:
        dock = self.dock_pose()
        if dock is None:
            raise ValueError(f"no named location {self.battery_cfg.charge_location!r} ([battery] charge_location): "
                             "drive the robot onto its dock and save its pose under that name")
        return DockBehaviour(dock, self.cfg.dock, self.core.navigate_behaviour, self.core.scan, self.core.battery)

    def _undock(self, task: Task) -> UndockBehaviour:
        return UndockBehaviour(self.cfg.dock, self.core.scan)

    def _patrol(self, task: Task) -> PatrolBehaviour:
        known = self.core.locations()
        names = task.params.get("locations") or []
        missing = [n for n in names if n not in known]
        if not names or missing:
            raise ValueError(f"locations: unknown {missing}" if missing else "locations: give at least one")
        falls = self._falls()
        return PatrolBehaviour(
            [(n, known[n]) for n in names], bool(task.params.get("look_around", True)), self.cfg.patrol,
            self.core.navigate_behaviour, self.core.persons, falls.in_bed if falls else (lambda _x, _y: False),
            self._suspected_fall,
        )

    def _falls(self) -> Any:
        return self.core.component("emergencies").falls if self.core.has_component("emergencies") else None

    def _suspected_fall(self, track: dict[str, Any], location: str) -> None:
        """A person lying outside every bed on a round: the emergency flow, as the fall detector would report it."""
        if not self.core.has_component("emergencies"):
            log.warning("round: %s lies on the floor at %s, and no emergencies component is configured",
                        track["id"], location)
            return
        from ..care.emergencies.model import EmergencyBody

        if track["id"] in self._reporting:  # its report is under way: the same fall, seen again
            return
        emergencies = self.core.component("emergencies")
        body = EmergencyBody(kind="fall", source=f"round at {location}", place={"x": track["x"], "y": track["y"]},
                             resident_id=emergencies._resident_of_person(track["id"]))
        self._reporting.add(track["id"])
        self.core.spawn(f"autonomy.fall.{track['id']}", lambda: self._report(body, track["id"]), restart=False)

    async def _report(self, body: Any, person_id: str) -> None:
        try:
            await self.core.component("emergencies").report(body, Role.DETECTOR, person_id=person_id)
        except MobikaError as err:
            log.error("the fall found on a round was not reported: %s", err)
        finally:
            self._reporting.discard(person_id)

    # ---- tasks -----------------------------------------------------------------------------------
    def submit(self, task_type: str, params: dict[str, Any], priority: int | None) -> Task:
        """Queue a dock, undock or patrol task (422 naming the field for unknown locations)."""
        if task_type == "patrol":
            known = self.core.locations()
            locations = params.get("locations") or []
            if not locations:
                raise InvalidRequest("locations", "give at least one named location to visit")
            for i, name in enumerate(locations):
                if name not in known:
                    raise InvalidRequest(f"locations[{i}]", f"unknown location {name!r}")
        if task_type == "dock" and self.dock_pose() is None:
            raise InvalidRequest("type", f"no named location {self.battery_cfg.charge_location!r} to dock at")
        priority = self._default_priority(task_type, 50) if priority is None else priority
        return self.core.submit_task(task_type, params, priority)

    def _check(self, task: Task) -> None:
        """Before a task is queued: off the dock first; while charging below resume_percentage a job leaves only
        if the charge allows the trip there and back (else BatteryCritical: the submitter alerts staff)."""
        if task.type in DOCKING or not self.docked():
            return
        b = self.core.battery()
        if task.type not in EXEMPT and b is not None and b.percentage < self.battery_cfg.resume_percentage:
            distance = self._job_distance(task)
            if not trip_allows(b.percentage, distance, self.battery_cfg, self.cfg):
                raise BatteryCritical(
                    f"charging at {b.percentage * 100:.0f} %: a trip of about {distance:.0f} m there and back needs "
                    f"{trip_need(distance, self.cfg) * 100:.0f} % above the critical "
                    f"{self.battery_cfg.critical_percentage * 100:.0f} %; the robot stays on its charger"
                )
        self._docked_at = None
        self.core.submit_task("undock", {}, max(task.priority, self.cfg.dock.priority))

    def _job_distance(self, task: Task) -> float:
        """[m] from the dock to the task's goal, or to the farthest named location when the goal is not known."""
        dock = self.dock_pose() or self.core.pose()
        goal = task.params.get("goal")
        if isinstance(goal, dict) and "x" in goal:
            return math.hypot(goal["x"] - dock.x, goal["y"] - dock.y)
        places = list(self.core.locations().values()) or [dock]
        return max(math.hypot(p.x - dock.x, p.y - dock.y) for p in places)

    # ---- the tick --------------------------------------------------------------------------------
    async def step(self) -> None:
        t, now = self.core.now(), self.core.epoch_now()
        active = self.core.active_task()
        if active is not None:
            self._idle_since = t
        self._follow_dock(active)
        b = self.core.battery()
        docked = self.docked()
        acts = self.plan.step(PlanInputs(t, None if b is None else b.percentage, docked,
                                         None if active is None else active.type, t - self._idle_since))
        if acts.alert is not None:
            await self._alert(acts.alert)
        if acts.pause and active is not None:
            self.core.cancel_task(active.id, PAUSED)
        if acts.dock_priority is not None and self.dock_pose() is not None and not self.core.estop_latched():
            try:
                self._dock_task = self.core.submit_task("dock", {"by": "battery plan"}, acts.dock_priority)
            except MobikaError as err:
                log.info("the battery plan could not submit a dock task: %s", err)
                self.plan.dock_failed(t)
        await self._plan_step(now)

    def _follow_dock(self, active: Task | None) -> None:
        if active is not None and active.type == "dock" and self._dock_task is not active:
            self._dock_task = active
        task = self._dock_task
        if task is None or not task.state.final:
            return
        self._dock_task = None
        entry = {"task": task.id, "state": task.state.value, "reason": task.reason, "detail": task.detail,
                 "tries": task.progress.get("tries"), "final": task.progress.get("final"), "at": self.core.epoch_now()}
        self.dockings.append(entry)
        self.core.publish(TOPIC, {"event": "docking", **entry})
        if task.state is TaskState.SUCCEEDED:
            self._docked_at = self.core.pose()
        elif task.state is TaskState.FAILED:
            self.plan.dock_failed(self.core.now())

    async def _alert(self, message: str) -> None:
        self.alerts_raised.append(message)
        log.warning("%s", message)
        if self.core.has_component("alerts"):
            await self.core.component("alerts").raise_alert(
                "battery_critical", "critical", message, source="battery plan", dedupe_key="battery_critical")

    # ---- the day plan ----------------------------------------------------------------------------
    def _job(self, job_id: str, body: JobBody) -> Job:
        from ..care.reminders.schedule import parse_schedule

        s = body.schedule
        return Job(job_id, body.model_dump(), parse_schedule(s.start, s.timezone or self.cfg.timezone, s.rrule))

    def _default_priority(self, task_type: str, other: int) -> int:
        """The priority table's entry: dock and undock [autonomy.dock] priority, patrol [autonomy.patrol] priority."""
        return {"dock": self.cfg.dock.priority, "undock": self.cfg.dock.priority,
                "patrol": self.cfg.patrol.priority}.get(task_type, other)

    def _priority(self, job: Job) -> int:
        p = job.body.get("priority")
        return p if p is not None else self._default_priority(job.task_type, PLANNED_PRIORITY)

    async def _plan_step(self, now: float) -> None:
        for run in self.day.due(now):
            await self._save(run, now)
        active = self.core.active_task()
        for run in self.day.open_runs():
            job = self.day.jobs.get(run.job_id)
            if run.state == "running":
                await self._follow_run(run, now)
                continue
            if job is None:
                run.state, run.reason = "skipped", "the job was deleted"
                await self._save(run, now)
                continue
            hold = None
            if self.plan.hold_planned and job.task_type not in DOCKING:
                b = self.core.battery()
                pct = "?" if b is None else f"{b.percentage * 100:.0f} %"
                hold = f"charging ({pct}, resumes at {self.battery_cfg.resume_percentage * 100:.0f} %)"
            busy = None if active is None or active.type == "dock" and active.priority < self._priority(job) else (
                active.type, active.priority)
            verdict, why = decide(
                run, now, job.body["window"], hold, busy, self._priority(job), self.day.superseded(run))
            if verdict == "start":
                await self._start_run(run, job, now)
                active = self.core.active_task()
            elif verdict == "skip" or run.reason != why:
                run.state = "skipped" if verdict == "skip" else ("paused" if run.state == "paused" else "waiting")
                run.reason = why if verdict == "skip" or run.state != "paused" else paused_reason(run.reason, why)
                await self._save(run, now)

    async def _start_run(self, run: Run, job: Job, now: float) -> None:
        params = {k: v for k, v in job.body["task"].items() if k != "type"}
        params.update(run.params)
        if job.task_type == "navigate" and "location" in params:  # a planned visit: the location as it is now
            pose = self.core.locations().get(params["location"])
            if pose is None:
                run.state, run.reason = "skipped", f"no named location {params['location']!r}"
                await self._save(run, now)
                return
            params["goal"] = {"x": pose.x, "y": pose.y, "theta": pose.theta}
        try:
            task = self.core.submit_task(job.task_type, {**params, "planned": job.id}, self._priority(job))
        except MobikaError as err:
            run.state, run.reason = "skipped", f"refused: {err}"
        else:
            self._running[task.id] = run
            run.state, run.reason, run.task_id = "running", None, task.id
        await self._save(run, now)

    async def _follow_run(self, run: Run, now: float) -> None:
        task = self.core.task(run.task_id) if run.task_id else None
        if task is None:
            run.state, run.reason = "failed", "its task is gone"
        elif not task.state.final:
            return
        elif task.state is TaskState.SUCCEEDED:
            run.state, run.reason = "ran", task.detail
        elif task.reason == PAUSED or task.state is TaskState.CANCELED and task.reason == "preempted":
            remaining = task.progress.get("remaining")
            run.state, run.reason = "paused", PAUSED if task.reason == PAUSED else f"preempted ({task.detail})"
            if remaining:
                run.params = {"locations": remaining}
        else:
            run.state, run.reason = ("failed" if task.state is TaskState.FAILED else "skipped"), (
                f"{task.reason}: {task.detail}" if task.detail else task.reason)
        await self._save(run, now)

    async def _save(self, run: Run, now: float) -> None:
        await self.core.store.call(store.save_run, run, now)
        self.core.publish(TOPIC, {"event": "run", "run": run.view()})

    # ---- the API ---------------------------------------------------------------------------------
    def _check_job(self, body: JobBody) -> Job:
        task_type = body.task["type"]
        if task_type not in self.core.task_types():
            known = ", ".join(self.core.task_types())
            raise InvalidRequest("task.type", f"unknown task type {task_type!r} (known: {known})")
        if task_type == "patrol":
            known = self.core.locations()
            for i, name in enumerate(body.task.get("locations") or []):
                if name not in known:
                    raise InvalidRequest(f"task.locations[{i}]", f"unknown location {name!r}")
            if not body.task.get("locations"):
                raise InvalidRequest("task.locations", "give at least one location")
        if task_type == "navigate" and body.task.get("location") not in self.core.locations():
            raise InvalidRequest("task.location", f"a planned navigate task needs a known named location, "
                                 f"got {body.task.get('location')!r}")
        return self._job(uuid.uuid4().hex[:12], body)

    async def create_job(self, body: JobBody) -> dict[str, Any]:
        if len(self.day.jobs) >= self.cfg.max_jobs:
            raise InvalidRequest("name", f"the day plan holds {self.cfg.max_jobs} jobs at most ([autonomy] max_jobs)")
        job = self._check_job(body)
        now = self.core.epoch_now()
        await self.core.store.call(store.put_job, job.id, job.body, now)
        self.day.set_job(job, now)
        return {"id": job.id, **job.body}

    async def delete_job(self, job_id: str) -> None:
        if job_id not in self.day.jobs:
            raise NotFound(f"no planned job {job_id!r}")
        await self.core.store.call(store.delete_job, job_id, self.core.epoch_now())
        self.day.remove_job(job_id)

    def jobs(self) -> list[dict[str, Any]]:
        return [{"id": j.id, **j.body} for j in self.day.jobs.values()]

    def today(self, day: str | None = None) -> dict[str, Any]:
        """The plan of a local day (default today, in [autonomy] timezone): every run with its state and why."""
        if day is None:
            local = datetime.fromtimestamp(self.core.epoch_now(), self.zone).date()
        else:
            try:
                local = datetime.fromisoformat(day).date()
            except ValueError as err:
                raise InvalidRequest("date", f"not a date (YYYY-MM-DD): {day!r}") from err
        t0 = datetime(local.year, local.month, local.day, tzinfo=self.zone)
        nxt = local + timedelta(days=1)
        t1 = datetime(nxt.year, nxt.month, nxt.day, tzinfo=self.zone)  # 23 or 25 hours on the days the clocks change
        runs = []
        for r in self.day.between(t0.timestamp(), t1.timestamp()):
            runs.append({**r.view(), "local": datetime.fromtimestamp(r.due, self.zone).strftime("%H:%M")})
        return {"date": local.isoformat(), "timezone": self.cfg.timezone, "runs": runs}

    def status(self) -> dict[str, Any]:
        b = self.core.battery()
        return {
            "battery_plan": self.plan.state, "hold_planned": self.plan.hold_planned, "docked": self.docked(),
            "percentage": None if b is None else round(b.percentage, 4),
            "charging": None if b is None else bool(contact(b, self.cfg.dock)),
            "resume_percentage": self.battery_cfg.resume_percentage, "dock_location": self.battery_cfg.charge_location,
            "dockings": self.dockings[-20:],
        }

    def error_now(self, truth: Pose2D) -> tuple[float, float, float] | None:
        """The given pose against the docked pose [m, m, rad] (for evaluations with the simulator's truth)."""
        dock = self.dock_pose()
        return None if dock is None else dock_error(truth, dock)
