"""One MobiKa robot in an Open-RMF fleet: RMF's navigate, stop and actions become the robot's API tasks; its status
becomes RobotState updates, and each command's end calls execution.finished() exactly once."""

from __future__ import annotations

import asyncio
import math
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from datetime import datetime, timedelta
from typing import Any

from .client import RobotClient
from .errors import RobotApiError
from .frames import Frames, UnknownMap
from .interface import ActivityIdentifier, Destination, Execution, RmfRobot, RobotState

CARE_ACTIONS = frozenset({"guide", "transport", "drinks_round"})  # POST /tasks with the action's description
DOCK_ACTIONS = frozenset({"dock", "undock"})  # POST /autonomy/tasks
ACTIONS = CARE_ACTIONS | DOCK_ACTIONS | {"reminder"}
MOTION = frozenset({"navigate", "dock", "undock"})  # commands that end where RMF's plan expects the robot
OPEN_OCCURRENCE = frozenset({"scheduled", "delivering", "shown", "snoozed"})  # a reminder the robot still acts on
REMINDER_FIELDS = frozenset({"resident_id", "title", "text", "kind", "needs_confirmation"})
REMINDER_LEAD = 2.0  # [s] a reminder action's start after the robot's clock read just before
Submit = Callable[[], Awaitable[dict[str, Any]]]


@dataclass
class Command:
    """One RMF command and the robot task (or reminder) carrying it out."""

    execution: Execution
    kind: str
    submit: Submit | None  # how to submit it (again after the robot's own task preempted it); None: once only
    task_id: str | None = None
    reminder: tuple[str, str] | None = None  # (resident id, reminder id) of a reminder action
    preempted: bool = False
    done: bool = False
    path: tuple[tuple[float, float], ...] = field(default_factory=tuple)


def _soon(robot_time: str) -> str:
    """A reminder's start "now": the robot's clock (status ``time``, UTC) plus REMINDER_LEAD, to the next whole
    second (a one-off start already past is not delivered)."""
    t = datetime.fromisoformat(robot_time.replace("Z", "+00:00")) + timedelta(seconds=REMINDER_LEAD)
    t = t.replace(microsecond=0) + timedelta(seconds=1 if t.microsecond else 0)
    return t.strftime("%Y-%m-%dT%H:%M:%S")


def _path_with_yaw(points: list[tuple[float, float, float]], yaw: float) -> list[list[float]]:
    """[x, y, yaw] waypoints: each heading toward the next point, the last the goal's heading."""
    out = []
    for i, (x, y, _) in enumerate(points):
        if i + 1 < len(points):
            nx, ny, _ = points[i + 1]
            heading = math.atan2(ny - y, nx - x) if (nx, ny) != (x, y) else yaw
        else:
            heading = yaw
        out.append([x, y, heading])
    return out


class MobikaRobot:
    """The adapter's logic for one robot; RMF's calls (``handle``, executions) go through the interface Protocols."""

    def __init__(self, name: str, client: RobotClient, frames: Frames, priority: int = 50,
                 charger_dock: str | None = None) -> None:
        self.name, self.client, self.frames = name, client, frames
        self.priority, self.charger_dock = priority, charger_dock
        self.handle: RmfRobot | None = None
        self.command: Command | None = None
        self.last_status: dict[str, Any] | None = None
        self._override: tuple[str | None, str | None] = (None, None)  # (RMF status override, why)
        self._lock = asyncio.Lock()

    def attach(self, handle: RmfRobot) -> None:
        """The robot's handle once RMF's fleet has added it (EasyFullControl.add_robot)."""
        self.handle = handle

    # ---- the robot's status -> RMF ---------------------------------------------------------------
    def state_of(self, status: dict[str, Any]) -> RobotState:
        """RMF's RobotState of a GET /status answer; UnknownMap when no RMF map covers the robot's level."""
        if not isinstance(status.get("map"), dict):
            raise UnknownMap("the robot's status names no map (a daemon older than GET /status map {name, level})")
        frame = self.frames.for_level(status["map"]["level"], status["map"]["name"])
        p = status["pose"]
        x, y, yaw = frame.transform.to_rmf(p["x"], p["y"], p["theta"])
        battery = status.get("battery")
        soc = 0.0 if battery is None else min(1.0, max(0.0, float(battery["percentage"])))
        return RobotState(frame.rmf_map, (x, y, yaw), soc)

    async def read_state(self) -> RobotState:
        """The robot's state now (for EasyFullControl.add_robot); RobotApiError or UnknownMap if there is none."""
        self.last_status = await self.client.status()
        return self.state_of(self.last_status)

    async def update(self) -> RobotState | None:
        """One update: poll the robot, follow the command (finished, resubmitted, its path), tell RMF."""
        async with self._lock:
            try:
                status = await self.client.status()
            except RobotApiError as err:
                self._set_override("offline", f"{self.name}: {err}")
                return None
            self.last_status = status
            try:
                state = self.state_of(status)
            except UnknownMap as err:
                self._set_override("error", f"{self.name}: {err}")
                return None
            if status.get("estop"):
                reason = status.get("estop_reason") or "no reason"
                self._set_override("error", f"{self.name}: e-stop latched ({reason})")
            else:
                self._set_override(None, None)
            activity = await self._follow(status)
            self.handle.update(state, activity)
            return state

    def _set_override(self, status: str | None, why: str | None) -> None:
        if (status, why) == self._override:
            return
        self._override = (status, why)
        self.handle.override_status(status)
        if why is None:
            self.handle.log_info(f"{self.name}: back to normal")
        else:
            self.handle.log_error(why)

    # ---- following the command -------------------------------------------------------------------
    async def _follow(self, status: dict[str, Any]) -> ActivityIdentifier | None:
        cmd = self.command
        if cmd is None:
            return None
        if not cmd.execution.okay():  # RMF dropped the command on its side: the robot's task goes too
            await self._replace()
            return None
        if cmd.reminder is not None:
            return await self._follow_reminder(cmd)
        if cmd.preempted:
            if status.get("task") is None and not status.get("estop"):
                await self._resubmit(cmd)
            return None if cmd.done else cmd.execution.identifier
        try:
            task = await self.client.task(cmd.task_id)
        except RobotApiError as err:
            if err.status == 404:
                self._finish(cmd, f"{self.name}: {cmd.kind} task {cmd.task_id} is gone from the robot ({err.message})")
                return None
            return cmd.execution.identifier  # not reachable this time: ask again at the next update
        state = task["state"]
        if state in ("queued", "running"):
            self._schedule(cmd, status)
            return cmd.execution.identifier
        if state == "succeeded":
            self._finish(cmd, None)
        elif state == "canceled" and task.get("reason") == "preempted" and cmd.submit is not None:
            cmd.preempted = True
            self.handle.log_info(f"{self.name}: {cmd.kind} task {cmd.task_id} preempted ({task.get('detail')}): "
                                 "resubmitted once the robot is free")
            return cmd.execution.identifier
        else:
            detail = f" ({task['detail']})" if task.get("detail") else ""
            self._finish(cmd, f"{self.name}: {cmd.kind} task {cmd.task_id} {state}: {task.get('reason')}{detail}",
                         replan=cmd.kind in MOTION and not status.get("estop"))
        return None

    async def _resubmit(self, cmd: Command) -> None:
        try:
            task = await cmd.submit()
        except RobotApiError as err:
            self._finish(cmd, f"{self.name}: {cmd.kind} could not be resubmitted: {err.message}")
            return
        cmd.task_id, cmd.preempted = task["id"], False

    async def _follow_reminder(self, cmd: Command) -> ActivityIdentifier | None:
        resident, rid = cmd.reminder
        try:
            occurrences = [o for o in await self.client.occurrences(resident) if o["reminder_id"] == rid]
        except RobotApiError:
            return cmd.execution.identifier
        if not occurrences or any(o["state"] in OPEN_OCCURRENCE for o in occurrences):
            return cmd.execution.identifier
        states = sorted({o["state"] for o in occurrences})
        self._finish(cmd, None if states == ["confirmed"] else f"{self.name}: reminder {rid} {', '.join(states)}")
        return None

    def _schedule(self, cmd: Command, status: dict[str, Any]) -> None:
        """Tell RMF's traffic schedule the path the robot plans (status task.path), each time it changes."""
        running = status.get("task")
        if not running or running.get("id") != cmd.task_id or not running.get("path"):
            return
        path = tuple((float(x), float(y)) for x, y in running["path"])
        if path == cmd.path:
            return
        cmd.path = path
        frame = self.frames.for_level(status["map"]["level"], status["map"]["name"])
        goal = running.get("goal") or {}
        points = [frame.transform.to_rmf(x, y) for x, y in path]
        _, _, yaw = frame.transform.to_rmf(0.0, 0.0, float(goal.get("theta", 0.0)))
        cmd.execution.override_schedule(frame.rmf_map, _path_with_yaw(points, yaw))

    def _finish(self, cmd: Command, error: str | None, replan: bool = False) -> None:
        """End a command: finished() once; a failure is logged to RMF first, and a motion that did not get there
        asks RMF for a new plan (not while the e-stop is latched: the robot's status is error until released)."""
        if cmd.done:
            return
        cmd.done = True
        if self.command is cmd:
            self.command = None
        if error is not None:
            self.handle.log_error(error)
        cmd.execution.finished()
        if replan:
            self.handle.replan()

    # ---- RMF's callbacks -------------------------------------------------------------------------
    async def navigate(self, destination: Destination, execution: Execution) -> None:
        """RobotCallbacks.navigate: a navigate task to the destination in the robot's frame, or the dock task when
        the destination is this robot's charger dock."""
        async with self._lock:
            await self._replace()
            if destination.dock is not None and destination.dock == self.charger_dock:
                await self._start(execution, "dock", lambda: self.client.autonomy_task("dock", self.priority))
                return
            try:
                frame = self.frames.for_rmf(destination.map)
            except UnknownMap as err:
                self._finish(Command(execution, "navigate", None), f"{self.name}: {err}")
                return
            here = None if self.last_status is None else self.last_status["map"]["level"]
            if here is not None and here != frame.level:
                self._finish(Command(execution, "navigate", None),
                             f"{self.name}: on level {here!r}, cannot reach {destination.map!r} (level "
                             f"{frame.level!r}): this robot uses no lifts")
                return
            x, y, yaw = frame.transform.to_robot(destination.x, destination.y, destination.yaw)
            await self._start(execution, "navigate", lambda: self.client.navigate(x, y, yaw, self.priority))

    async def stop(self, activity: ActivityIdentifier) -> None:
        """RobotCallbacks.stop: cancel the robot's task if ``activity`` is the running command (no finished())."""
        async with self._lock:
            cmd = self.command
            if cmd is None or not cmd.execution.identifier.is_same(activity):
                return
            await self._drop("stopping")

    async def execute_action(self, category: str, description: Any, execution: Execution) -> None:
        """RobotCallbacks.action_executor: dock, undock, guide, transport, drinks_round and reminder actions."""
        async with self._lock:
            await self._replace()
            if category not in ACTIONS:
                self._finish(Command(execution, category, None),
                             f"{self.name}: unknown action {category!r} (known: {', '.join(sorted(ACTIONS))})")
                return
            if not isinstance(description, dict):
                self._finish(Command(execution, category, None), f"{self.name}: {category}: the description must "
                             f"be a JSON object, not {type(description).__name__}")
                return
            if category in DOCK_ACTIONS:
                await self._start(execution, category, lambda: self.client.autonomy_task(category, self.priority))
            elif category in CARE_ACTIONS:
                body = {"priority": self.priority, **description, "type": category}
                await self._start(execution, category, lambda: self.client.care_task(body))
            else:
                await self._start_reminder(execution, description)

    async def _replace(self) -> None:
        """A new command replaces the one running (RMF drops the old execution): cancel its robot task."""
        await self._drop("canceling the replaced")

    async def _drop(self, doing: str) -> None:
        """Forget the running command and cancel its robot task, unless the robot's own task preempted it."""
        cmd = self.command
        if cmd is None:
            return
        self.command, cmd.done = None, True
        if cmd.task_id is not None and not cmd.preempted:
            try:
                await self.client.cancel(cmd.task_id)
            except RobotApiError as err:
                self.handle.log_error(f"{self.name}: {doing} task {cmd.task_id} failed: {err}")

    async def _start(self, execution: Execution, kind: str, submit: Submit) -> None:
        cmd = Command(execution, kind, submit)
        self.command = cmd
        try:
            task = await submit()
        except RobotApiError as err:
            self._finish(cmd, f"{self.name}: {kind} refused: {err.message}")
            return
        cmd.task_id = task["id"]

    async def _start_reminder(self, execution: Execution, description: dict[str, Any]) -> None:
        """A one-off reminder due now (POST /reminders): the robot finds the resident and delivers it."""
        cmd = Command(execution, "reminder", None)
        self.command = cmd
        extra = set(description) - REMINDER_FIELDS
        if extra:
            self._finish(cmd, f"{self.name}: reminder: unknown field {sorted(extra)[0]!r}")
            return
        try:
            body = {"kind": "custom", **description,
                    "schedule": {"start": _soon((await self.client.status())["time"]), "timezone": "UTC"}}
            reminder = await self.client.create_reminder(body)
        except RobotApiError as err:
            self._finish(cmd, f"{self.name}: reminder refused: {err.message}")
            return
        cmd.reminder = (reminder["resident_id"], reminder["id"])
