"""The robot's task commands: navigate and approach requests, their behaviours, events and status."""

from __future__ import annotations

import asyncio
import logging
from typing import Any

from .errors import BatteryCritical, DeviceError, EstopLatched, InvalidRequest
from .geometry import wrap_angle
from .hardware.interfaces import TOPIC_BATTERY
from .mapping.costmap_grid import INSCRIBED, LETHAL
from .messages import Pose2D
from .planning.approach import ApproachConfig, plan_approach
from .store.db import utc_now
from .tasks.approach import ApproachBehaviour, approach_config, search_posture
from .tasks.manager import Behaviour
from .tasks.model import STUCK_REASONS, Task, TaskState



log = logging.getLogger(__name__)
BELOW_CRITICAL = frozenset({"emergency", "dock", "undock"})  # task types a critical battery still lets move the robot


def _report_axis_failure(task: asyncio.Future[None]) -> None:
    """The tablet could not move at the person (e.g. GRBL refused): log it; the approach itself stands."""
    if not task.cancelled() and task.exception() is not None:
        log.warning("the tablet did not move to the posture preset: %s", task.exception())


class TaskCommands:
    """Mixed into :class:`~mobika_server.runtime.Robot`: everything tasks need from the robot, in one place."""

    def _behaviour_for(self, task: Task) -> Behaviour:
        if task.type == "navigate":
            g = task.params["goal"]
            return self.nav.behaviour(Pose2D(g["x"], g["y"], g["theta"]))
        if task.type == "approach":
            p = task.params
            return self.approach_behaviour(p["person_id"], p["mode"], p["preferred_distance"])
        factory = self._task_types.get(task.type)
        if factory is None:
            raise ValueError(f"unknown task type {task.type!r}")
        return factory(task)

    def approach_behaviour(self, person_id: str, mode: str, preferred: float | None) -> ApproachBehaviour:
        """The approach to a tracked person (paper IV), with the tablet to their posture on arrival."""
        return ApproachBehaviour(
            person_id, mode, preferred, self.persons.tracker, self.epoch_now,
            self.nav.behaviour, self._approach_cfg(), self.cfg.approach_task, self._on_arrival,
        )

    def _approach_cfg(self) -> ApproachConfig:
        """[approach] with its detector_near resolved (tasks.approach.approach_config), made once."""
        if getattr(self, "_resolved_approach", None) is None:
            self._resolved_approach = approach_config(self.cfg)
        return self._resolved_approach

    def submit_task(self, task: Task) -> Task:
        """Queue a motion task; refused while shutting down, while the e-stop is latched, or on a critical battery
        unless it is an emergency, a dock or undock task or a navigate task to the charge location; then every
        component's submit check (which may refuse it, or queue what must run first, e.g. leaving the dock)."""
        if self._stopping:
            raise DeviceError("the robot is shutting down")
        if self.gate.estop_latched:
            raise EstopLatched("the e-stop is latched: release it before giving the robot a task")
        if task.type not in BELOW_CRITICAL:
            self._check_battery(task.params.get("location") if task.type == "navigate" else None)
        for check in self.submit_checks:
            check(task)
        return self.tasks.submit(task)

    def _on_arrival(self, posture: str) -> None:
        """At the person: bring the tablet to their posture's height (paper Fig. 2)."""
        height = getattr(self.cfg.axis.presets, posture)
        state = self.axis_state()
        if state is not None and state.homed and not self.gate.estop_latched:
            self._axis_task = asyncio.ensure_future(self.backends.axis.move_to(height))
            self._axis_task.add_done_callback(_report_axis_failure)

    def _check_battery(self, location: str | None) -> None:
        """Refuse motion below [battery] critical_percentage unless the task goes to the charge location."""
        b, cfg = self.hub.latest(TOPIC_BATTERY), self.cfg.battery
        if b is None or b.charging or b.percentage >= cfg.critical_percentage or location == cfg.charge_location:
            return
        raise BatteryCritical(
            f"battery at {b.percentage * 100:.0f} % is below the critical {cfg.critical_percentage * 100:.0f} % "
            f"([battery] critical_percentage): only a navigate task to the charging location "
            f"{cfg.charge_location!r} is accepted"
        )

    def submit_approach(
        self, person_id: str, mode: str, preferred: float | None, priority: int, by: str | None = None
    ) -> Task:
        """Queue an approach task to a tracked person; 422 if the person is not tracked now."""
        if self._stopping:
            raise DeviceError("the robot is shutting down")
        if self.persons.tracker.get(person_id, self.epoch_now()) is None:
            known = ", ".join(t["id"] for t in self.persons.tracks()) or "none"
            raise InvalidRequest("person_id", f"{person_id!r} is not tracked (tracked: {known})")
        if preferred is None:
            preferred = self.cfg.approach_task.preferred_distances.get(person_id)
        params = {"person_id": person_id, "mode": mode, "preferred_distance": preferred}
        return self.submit_task(Task("approach", params, priority=priority, by=by))

    def approach_plan(self, person_id: str, mode: str) -> Any:
        """The cost field around a tracked person as the approach task would rate it now."""
        track = self.persons.tracker.get(person_id, self.epoch_now())
        if track is None:
            known = ", ".join(t["id"] for t in self.persons.tracks()) or "none"
            raise InvalidRequest("person_id", f"{person_id!r} is not tracked (tracked: {known})")
        d = track.latest
        preferred = self.cfg.approach_task.preferred_distances.get(person_id)
        posture = search_posture(mode, d.posture)
        cfg = self._approach_cfg()
        return plan_approach(
            self.costmap.global_costmap(), self.pose(), Pose2D(d.x, d.y, d.theta), posture, cfg, preferred,
            view=self.costmap.view_blockers(), walls=self.costmap.view_walls(), body_posture=d.posture,
            clearance=self.cfg.robot.radius + cfg.goal_clearance,
        )

    def _task_event(self, task: Task) -> None:
        self.task_journal.record(task)
        now = utc_now()
        self.hub.publish("events", {"kind": "task", "time": now, "task": task.as_dict()})
        if task.state is TaskState.FAILED and task.reason in STUCK_REASONS:
            pose = self.pose()
            self.hub.publish("events", {
                "kind": "robot_stuck", "time": now, "task": task.id, "task_type": task.type, "reason": task.reason,
                "detail": task.detail, "pose": {"x": round(pose.x, 3), "y": round(pose.y, 3)},
            })

    def _nav_notice(self, event: dict[str, Any]) -> None:
        """A running behaviour's notice for the tablet (e.g. "May I pass?"), with the time and the task."""
        task = self.tasks.active
        self.hub.publish("events", {**event, "time": utc_now(), "task": None if task is None else task.id})

    def submit_navigate(self, goal: Any, location: str | None, priority: int, by: str | None = None) -> Task:
        """Queue a navigate task to a goal pose or a named location; 422 for unknown names or off-map goals."""
        if self._stopping:
            raise DeviceError("the robot is shutting down")
        if location is not None:
            if location not in self.locations:
                raise InvalidRequest("location", f"unknown location {location!r}")
            pose = self.locations[location][0]
            self._check_goal_free(pose, "location")
        else:
            self.check_on_map(goal.x, goal.y, "goal")
            pose = Pose2D(goal.x, goal.y, wrap_angle(goal.theta))
            self._check_goal_free(pose, "goal.x/y")
        params = {"goal": {"x": pose.x, "y": pose.y, "theta": pose.theta}, "location": location}
        return self.submit_task(Task("navigate", params, priority=priority, by=by))

    def _check_goal_free(self, pose: Pose2D, field: str) -> None:
        """422 if the robot's centre cannot stand at ``pose``: an occupied, inscribed or unknown costmap cell."""
        costmap = self.costmap.global_costmap()
        row, col = (int(v) for v in costmap.world_to_cell(pose.x, pose.y))
        cost = costmap.cost_at(pose.x, pose.y)
        if cost >= INSCRIBED:
            what = {INSCRIBED: "too close to an obstacle for the robot", LETHAL: "occupied"}.get(cost, "unknown")
            raise InvalidRequest(
                field, f"({pose.x:.2f}, {pose.y:.2f}) m lies in costmap cell (row {row}, col {col}), which is {what} "
                f"(cost {cost}); choose a free spot"
            )

    def _task_status(self) -> dict[str, Any] | None:
        task = self.tasks.active
        if task is None:
            return None
        path = self.nav.last_path
        points = [] if path is None else [[round(float(x), 2), round(float(y), 2)] for x, y in path.points[::3]]
        if path is not None and len(path.points):
            points.append([round(float(path.points[-1][0]), 2), round(float(path.points[-1][1]), 2)])
        goal = task.params.get("goal") or task.progress.get("goal")
        return {"id": task.id, "type": task.type, "goal": goal, "progress": task.progress, "path": points}
