"""Services as components: built from their config section, started after the core, closed before it."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Any, ClassVar

from fastapi import APIRouter

from .config_base import Section
from .hub import Subscription
from .scopes import Scope
from .hardware.interfaces import TOPIC_BATTERY, TOPIC_ODOM, TOPIC_SCAN
from .messages import BatteryState, LaserScan, Odometry, Pose2D
from .tasks.manager import Behaviour
from .tasks.model import Reason, Task

if TYPE_CHECKING:
    from .runtime import Robot

TaskFactory = Callable[[Task], Behaviour]


class Component:
    """A care service or integration (Moonraker-style): its own config section, tables, routers and topics.

    Subclasses set ``name`` (the config section, also the key in ``Core.component``), and optionally ``routers``
    (served under ``/api/v1``: each router's prefix starts with ``api.v1.V1``, each route declaring its scope with
    ``api.deps.allow``), ``topics`` (event-driven WebSocket topics it publishes, with the scope a subscriber needs)
    and ``migrations`` (SQL scripts applied once each, in order, versioned per component).
    """

    name: ClassVar[str]
    routers: ClassVar[Sequence[APIRouter]] = ()
    topics: ClassVar[Mapping[str, Scope]] = {}
    migrations: ClassVar[Sequence[str]] = ()
    public_paths: ClassVar[Sequence[str]] = ()  # full paths (``/api/v1/...``) served without a token, e.g. pairing
    ws_ops: ClassVar[Sequence[str]] = ()  # WebSocket ops ({"op": ...}) this component answers (``ws_message``)

    def __init__(self, core: Core, cfg: Section) -> None:
        self.core = core
        self.cfg = cfg

    @classmethod
    def section(cls, cfg: Any) -> Section | None:
        """This component's config section, or None when the config leaves it out (the component is off)."""
        return getattr(cfg, cls.name, None)

    async def start(self) -> None:
        """Load state, spawn supervised jobs with ``core.spawn``; called once, after the core is up."""

    async def close(self) -> None:
        """Release what ``start`` took; idempotent, bounded (the runtime gives it a timeout)."""

    def diagnostics(self) -> dict[str, Any]:
        return {}

    async def ws_message(self, session: Any, msg: dict[str, Any]) -> None:
        """A client's message with one of ``ws_ops``; ``session`` has ``role``, ``device`` and ``send(obj)``."""

    def ws_closed(self, session: Any) -> None:
        """A WebSocket client went away (every component is told, whether it saw the session or not)."""


class Core:
    """The small surface components use to reach the robot; nothing else of the robot is theirs to touch."""

    def __init__(self, robot: Robot) -> None:
        self._robot = robot

    # ---- time ------------------------------------------------------------------------------------
    def now(self) -> float:
        """The robot's monotonic clock [s] (virtual in lockstep runs)."""
        return self._robot.now()

    def host_now(self) -> float:
        """The host's monotonic clock [s], whatever [server] time_scale (virtual in lockstep runs): what happens in
        wall time, such as a tablet's heartbeats, is judged in it."""
        return self._robot.clock.host_now()

    def time_scale(self) -> float:
        """Robot seconds per host second."""
        return self._robot.clock.scale

    def epoch_now(self) -> float:
        """UNIX time [s] as the robot counts it (scaled or virtual in simulation)."""
        return self._robot.epoch_now()

    def utc_now(self) -> datetime:
        """The robot's wall clock as an aware UTC datetime: people's schedules convert from it with zoneinfo."""
        return datetime.fromtimestamp(self._robot.epoch_now(), UTC)

    async def sleep(self, seconds: float) -> None:
        """Sleep on the robot's clock [s] (scaled in simulation, virtual in lockstep)."""
        await self._robot.clock.sleep(seconds)

    async def started(self) -> None:
        """Wait until every component has started: a background job's bulk work (e.g. expanding 100,000 reminders
        in the store's thread) waits for it, so the later components' start-up does not queue behind it."""
        await self._robot.components_started.wait()

    # ---- jobs, store, events ---------------------------------------------------------------------
    @property
    def cfg(self) -> Any:
        return self._robot.cfg

    @property
    def store(self) -> Any:
        """The SQLite store: ``await core.store.call(fn, *args)`` runs ``fn(conn, *args)`` in the store's thread."""
        return self._robot.store

    def spawn(self, name: str, factory: Callable[[], Any], restart: bool = True) -> None:
        """Run a background job under the supervisor (restarted with backoff if it crashes, stopped at shutdown);
        ``restart=False``: a one-shot job, done when it returns."""
        self._robot.supervisor.spawn(name, factory, restart)

    def publish(self, topic: str, data: Any) -> None:
        """Publish on a hub topic (a component's WebSocket topic, or ``events``)."""
        self._robot.hub.publish(topic, data)

    def subscribe(self, topic: str, maxsize: int = 256) -> Subscription:
        """Receive a hub topic: ``events`` carries task changes and robot notices."""
        return self._robot.hub.subscribe(topic, maxsize)

    @property
    def tokens(self) -> Any:
        """The token store (``auth.TokenStore``): pairing adds and revokes device tokens through it."""
        return self._robot.tokens

    @property
    def lease(self) -> Any:
        """The control lease (``calls.lease.ControlLease``): who may drive now, by rank."""
        return self._robot.lease

    def component(self, name: str) -> Any:
        """Another component by name (KeyError if it is not configured)."""
        return self._robot.components[name]

    def has_component(self, name: str) -> bool:
        return name in self._robot.components

    # ---- tasks -----------------------------------------------------------------------------------
    def register_task_type(self, task_type: str, factory: TaskFactory, scope: Scope = Scope.TASKS_WRITE) -> None:
        """Let tasks of ``task_type`` run with the behaviour ``factory(task)`` builds; submitting one through the API
        needs ``scope``."""
        self._robot.register_task_type(task_type, factory, scope)

    def task_types(self) -> list[str]:
        """Every task type the robot runs: navigate, approach and those the components registered."""
        return ["navigate", "approach", *self._robot._task_types]

    def check_submissions(self, check: Callable[[Task], None]) -> None:
        """Call ``check(task)`` before every motion task is queued: it may raise a MobikaError to refuse the task, or
        queue a task that must run before it (of equal or higher priority, so it runs first)."""
        self._robot.submit_checks.append(check)

    def submit_task(self, task_type: str, params: dict[str, Any], priority: int, by: str | None = None) -> Task:
        """Queue a motion task (its type registered before) for ``by`` (who asked); the e-stop and shutdown refuse
        it."""
        return self._robot.submit_task(Task(task_type, params, priority=priority, by=by))

    async def flush_tasks(self) -> None:
        """Wait until the task journal holds every task submitted so far (answer a request only then)."""
        await self._robot.task_journal.flush()

    async def navigate_to(self, location: str, priority: int, by: str | None = None) -> Task:
        """Queue a navigate task to a named location as ``POST /tasks`` does (422 for an unknown name), answered once
        the task journal holds it."""
        task = self._robot.submit_navigate(None, location, priority, by)
        await self._robot.task_journal.flush()
        return task

    async def estop(self, reason: str, by: str) -> bool:
        """Latch the e-stop as ``POST /stop`` does (motors to zero at once); returns whether the latch is stored."""
        return await self._robot.estop(reason, by)

    async def release_estop(self, by: str) -> bool:
        """Release the e-stop as ``POST /stop/release`` does; returns whether the release is stored."""
        return await self._robot.release_estop(by)

    def active_task(self) -> Task | None:
        return self._robot.tasks.active

    def teleop(self, linear: float, angular: float) -> Any:
        """Drive by hand for the teleop deadman (0.5 s); cancels a running task; the e-stop and every safety stop
        still win (the motion gate). Returns the command as clamped to ``[robot]``."""
        return self._robot.teleop(linear, angular)

    def teleop_active(self) -> bool:
        """A teleop command is within its deadman now (someone drives by hand)."""
        return bool(self._robot.gate.teleop_active(self._robot.now()))

    def stop_teleop(self) -> None:
        """End a teleop command at once (tasks are left alone)."""
        self._robot.gate.clear_teleop()

    def estop_latched(self) -> bool:
        return bool(self._robot.gate.estop_latched)

    def cancel_task(self, task_id: str, reason: str = Reason.CANCELED) -> Task | None:
        return self._robot.tasks.cancel(task_id, reason)

    def task(self, task_id: str) -> Task | None:
        return self._robot.tasks.get(task_id)

    def navigate_behaviour(self, goal: Pose2D, cruise: float | None = None) -> Behaviour:
        """The navigate behaviour to a goal pose, to compose into a component's own behaviour; ``cruise`` [m/s]
        overrides the controller's desired_linear (e.g. a guide leading a brisk walker)."""
        return self._robot.nav.behaviour(goal, cruise=cruise)

    def approach_behaviour(self, person_id: str, mode: str, preferred_distance: float | None) -> Behaviour:
        """The paper's approach to a tracked person (tablet to their posture on arrival)."""
        return self._robot.approach_behaviour(person_id, mode, preferred_distance)

    # ---- the world as the robot knows it ---------------------------------------------------------
    def pose(self) -> Pose2D:
        return self._robot.pose()

    def battery(self) -> BatteryState | None:
        """What the battery reported last: voltage [V], current [A] (> 0 discharging), percentage, charging."""
        return self._robot.hub.latest(TOPIC_BATTERY)

    def scan(self) -> LaserScan | None:
        """The newest lidar scan (laser frame, with its mount pose)."""
        return self._robot.hub.latest(TOPIC_SCAN)

    def odometry(self) -> Odometry | None:
        """The newest wheel odometry (odom frame)."""
        return self._robot.hub.latest(TOPIC_ODOM)

    def person(self, person_id: str) -> dict[str, Any] | None:
        """A tracked person's latest detection (id, x, y, theta, posture, confidence), or None."""
        return next((t for t in self._robot.persons.tracks() if t["id"] == person_id), None)

    def persons(self) -> list[dict[str, Any]]:
        return self._robot.persons.tracks()

    def locations(self) -> dict[str, Pose2D]:
        return {name: pose for name, (pose, _) in self._robot.locations.items()}

    def location_labels(self) -> dict[str, dict[str, str]]:
        """Display names of the named locations per language: ``{name: {"de": "Speisesaal", ...}}``."""
        return {name: dict(labels) for name, labels in self._robot.location_labels.items()}

    def start_report(self) -> dict[str, Any]:
        """How this run started: whether the last one stopped cleanly, the e-stop restored, tasks interrupted."""
        return self._robot.start_report

    def check_on_map(self, x: float, y: float, field: str) -> None:
        """InvalidRequest (422) naming ``field`` unless (x, y) [m] lies on the map the robot uses now."""
        self._robot.check_on_map(x, y, field)

    def status(self) -> dict[str, Any]:
        """The robot's status as ``GET /status`` gives it (battery, axis, mode, localization, ...)."""
        return self._robot.status()

    def devices(self) -> dict[str, dict[str, Any]]:
        """Each device's health by name: ``{"status": "running" | "error" | ..., "error": text or None}``."""
        backends = self._robot.backends
        return {} if backends is None else {dev.name: dev.health() for dev in backends.devices()}

    def axis_at(self, preset: str) -> bool:
        """The tablet axis reports itself at the preset's height ('lying', 'sitting', 'standing'; 1 cm) and still;
        True without an axis or when it is not homed (it will not move)."""
        state = self._robot.axis_state()
        if state is None or not state.homed or state.height is None:
            return True
        height = getattr(self._robot.cfg.axis.presets, preset)
        return abs(state.height - height) < 0.01 and not state.moving and state.target is None

    def axis_report(self) -> dict[str, Any] | None:
        """What the axis reported last: height, target [m], moving, homed, fault (None without an axis)."""
        s = self._robot.axis_state()
        if s is None:
            return None
        return {"height": s.height, "target": s.target, "moving": s.moving, "homed": s.homed, "fault": s.fault}

    async def move_axis(self, preset: str) -> float:
        """Move the tablet to a preset height ('lying', 'sitting', 'standing'); returns the target [m]."""
        return await self._robot.set_axis_height(getattr(self._robot.cfg.axis.presets, preset))
