"""The robot process: builds components from config, starts them in order, supervises, stops in reverse."""

from __future__ import annotations

import asyncio
from collections import Counter
import logging
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from .auth import Role, TokenStore, load_tokens
from .calls.lease import ControlLease
from .clock import Clock, VirtualTimeLoop
from .component import Component, Core, TaskFactory
from .components import COMPONENTS
from .config import Config
from .control.durable import DurableLatch
from .control.motion_gate import GateInputs, GateLimits, MotionGate
from .control.watchdog import ProcessWatchdog
from .errors import DeviceError, MobikaError
from .hardware.factory import build_backends
from .hardware.interfaces import (
    TOPIC_AXIS,
    TOPIC_BUMPER,
    TOPIC_DEPTH,
    TOPIC_ODOM,
    TOPIC_SCAN,
    Backends,
    Publish,
)
from .hub import Hub
from .localization.ekf import EkfLocalizer
from .localization.person_mask import MaskedScan, PersonMemory
from .localization.pose_history import PoseHistory
from .localization.service import CorrectionService, RelocalizationService
from .looplag import LoopLagMonitor
from .mapping.active import start_map
from .scopes import TASK_SCOPES, Scope
from .mapping.grid import OccupancyGrid
from .messages import (
    AxisState,
    BumperState,
    LaserScan,
    Odometry,
    Pose2D,
    Twist,
)
from .navigation.perception import CostmapUpdater
from .navigation.service import NavigationService
from .perception.person_service import PersonService
from .robot_map import MapCommands
from .robot_status import StatusViews
from .robot_tasks import TaskCommands
from .sim.wiring import spawn_detector, spawn_emulators, spawn_simulation
from .staff import Sessions, UserStore
from .store.db import Store
from .store import labels as location_labels
from .supervisor import Supervisor
from .tasks.journal import TaskJournal
from .tasks.manager import TaskManager
from .tasks.model import Reason

log = logging.getLogger(__name__)

BackendFactory = Callable[[Config, Publish, Clock, "tuple[float, float, float] | None"], Backends]
SHUTDOWN_TIMEOUT = 0.4  # [s] per component


class AxisError(MobikaError):
    """A tablet-axis request cannot be carried out now (e.g. not homed)."""


class Robot(TaskCommands, MapCommands, StatusViews):
    """Owns the devices, the motion gate, the pose and the store; the API calls only its methods."""

    def __init__(
        self,
        cfg: Config,
        clock: Clock | None = None,
        backend_factory: BackendFactory = build_backends,
        environ: Mapping[str, str] | None = None,
        components: Sequence[type[Component]] = COMPONENTS,
        epoch: float | None = None,
    ) -> None:
        self.cfg = cfg
        self.clock = clock or Clock(cfg.server.time_scale)
        self.hub = Hub()
        self.supervisor = Supervisor()
        self.lag = LoopLagMonitor()
        self._backend_factory = backend_factory
        self.backends: Backends | None = None
        self.store = Store(cfg.data_dir() / cfg.store.path)
        self.task_journal = TaskJournal(self.store)
        self.start_report: dict[str, Any] = {}
        self.tokens: TokenStore
        self.staff: UserStore
        self.generated_tokens: dict[str, str] = {}
        self._environ = os.environ if environ is None else environ
        r = cfg.robot
        self.gate = MotionGate(
            GateLimits(
                r.max_linear, r.max_angular, r.max_linear_accel, r.max_angular_accel,
                r.teleop_deadman, cfg.lidar.stale_after if cfg.lidar.backend != "none" else None,
            )
        )
        self.localization: EkfLocalizer | None = None
        self.relocalization: RelocalizationService | None = None
        self.correction: CorrectionService | None = None
        self.costmap: CostmapUpdater | None = None
        self.nav: NavigationService | None = None
        self.tasks = TaskManager(self._behaviour_for, self._task_event)
        self.pose_history = PoseHistory()
        self.persons: PersonService | None = None
        self._person_memory = PersonMemory(cfg.localization.ignore_persons_hold)  # bodies left out of localization
        self._epoch0 = time.time() if epoch is None else epoch
        self._epoch_given = epoch is not None
        self.component_classes = tuple(c for c in components if c.section(cfg) is not None)
        self.components: dict[str, Component] = {}
        self._task_types: dict[str, TaskFactory] = {}
        self.task_scopes: dict[str, Scope] = dict(TASK_SCOPES)  # the scope submitting a task of each type needs
        self.submit_checks: list[Callable[[Any], None]] = []
        self.lease = ControlLease()  # one driver at a time: staff > emergency flow > guest calls > apps
        self.grid: OccupancyGrid | None = None
        self.map_path = cfg.resolve(cfg.map.file)
        self.map_state: dict[str, Any] = {"configured": str(self.map_path), "activated": None, "fallback": None}
        self.command = Twist()
        self.started_at: float | None = None
        self.components_started = asyncio.Event()  # set once every component's start() has returned
        self.start_duration: float | None = None
        self.restored_pose: dict[str, Any] | None = None
        self._stopping = False
        self._last_saved: Pose2D | None = None
        self._map_png: bytes | None = None
        self._map_identity: tuple[Any, dict[str, str]] | None = None  # (map_path, identity) of map_identity()
        self.locations: dict[str, tuple[Pose2D, str]] = {}
        self.location_labels: dict[str, dict[str, str]] = {}  # name -> {lang: display name}
        self._loop: asyncio.AbstractEventLoop | None = None
        self._last_odom: Odometry | None = None
        self._last_scan: LaserScan | None = None
        self._scan_arrived = 0.0  # [s] robot time the newest scan was published
        # [s] robot time odometry with another stamp than the last was published: a simulator stamps in its own time,
        # which trails the robot clock by the start-up before its physics first ran (at time_scale 3 on a loaded
        # machine over odom_stale: the drive counted stale for good); a drive whose stamp stops moving still goes stale
        self._odom_arrived: tuple[float, float] | None = None  # (stamp, arrival)
        self._zero_task: asyncio.Future[None] | None = None
        self._axis_task: asyncio.Future[None] | None = None
        self.drive_lost_at: float | None = None
        self.ws_clients: Counter[Role] = Counter()
        self.watchdog: ProcessWatchdog | None = None
        self.server_faults: dict[str, Any] = {}
        self.latch = DurableLatch(self.gate, self.store, self.server_faults)

    # ---- lifecycle -------------------------------------------------------------------------------

    async def start(self) -> None:
        """Start in dependency order: tokens, store, map, devices, control loop, background jobs."""
        t0 = time.perf_counter()
        self._loop = asyncio.get_running_loop()
        if not self._epoch_given:
            self._epoch0 = time.time() - self.clock.now()  # robot epoch anchored where the robot clock starts
        cfg = self.cfg
        self.tokens, generated = load_tokens(
            cfg.data_dir() / cfg.auth.token_file, cfg.auth.generate, self._environ, cfg.auth.ws_ticket_ttl
        )
        self.generated_tokens = {r.value: t for r, t in generated.items()}
        self.staff = UserStore(cfg.data_dir() / cfg.auth.user_file)
        self.tokens.sessions = Sessions(cfg.auth.session_ttl, self.staff.current)
        chosen = await asyncio.to_thread(start_map, self.cfg.resolve(self.cfg.map.file), self.cfg.data_dir())
        self.grid, self.map_path = chosen.grid, chosen.path
        self.map_state.update(activated=chosen.activated, fallback=chosen.fallback)
        await self.store.open()
        await self._restore_safety()
        self.locations = await self.store.locations()
        await self.store.migrate(location_labels.NAME, location_labels.MIGRATIONS)
        self.location_labels = await self.store.call(location_labels.read_all)
        restored = await self.store.load_pose()
        initial = None
        if restored is not None and self.map_state["fallback"] is not None:
            log.warning("the saved pose belongs to the activated map, not to %s: not restored", self.map_path)
        elif restored is not None:
            pose, saved_at = restored
            initial = pose.as_tuple()
            self.restored_pose = {"x": pose.x, "y": pose.y, "theta": pose.theta, "saved_at": saved_at}
        self.backends = self._backend_factory(cfg, self._publish, self.clock, initial)
        if initial is None:
            sim = self.backends.simulator
            initial = sim.truth().as_tuple() if sim is not None else (0.0, 0.0, 0.0)
        self.localization = await asyncio.to_thread(EkfLocalizer, self.grid, cfg.localization, Pose2D(*initial))
        self.relocalization = await asyncio.to_thread(RelocalizationService, self.localization, self.grid)
        self.correction = CorrectionService(self.localization)
        self.costmap = await self._costmap_for(self.map_path, self.grid)
        self.persons = PersonService(cfg.persons, self.grid, self.pose_history, self.epoch_now)
        self.nav = NavigationService(
            self.grid, cfg.robot.radius, self.costmap, cfg.navigation, cfg.planner, cfg.controller, self._nav_notice
        )
        sv = self.supervisor
        drive = self.backends.drive
        if not isinstance(self._loop, VirtualTimeLoop):  # lockstep runs never freeze: no watchdog there
            self.watchdog = ProcessWatchdog(cfg.server.loop_watchdog, drive.port_stop())
            drive.count_foreign_replies(self.watchdog.replies_drawn)
            sv.spawn("drive_watchdog", self.watchdog.run)
        if self.backends.simulator is not None:
            spawn_simulation(self)
        if self.backends.emulators is not None:
            spawn_emulators(self)
        for dev in self.backends.devices():
            sv.spawn(f"device.{dev.name}", self._device_runner(dev))
        sv.spawn("control", self._control_loop)
        if self.backends.simulator is not None and cfg.sim.detector.enabled:
            spawn_detector(self)
        sv.spawn("pose_saver", self._pose_saver)
        sv.spawn("loop_lag", self.lag.run)
        if cfg.axis.home_on_start:
            await self.backends.axis.home()
        await self._start_components()
        self.started_at = time.time()
        self.start_duration = time.perf_counter() - t0

    async def _restore_safety(self) -> None:
        """Before anything can move: the e-stop latch as stored (or as an unclean stop calls for), and the tasks
        the last process left unfinished, recorded as interrupted."""
        last = await self.latch.restore(self.cfg.safety.start_latched)
        interrupted = await self.task_journal.open()
        for task in interrupted:
            self.tasks.restore(task)
        self.start_report = {**self.latch.report, "interrupted_tasks": [t.as_dict() for t in interrupted]}
        if self.start_report["unclean"] or interrupted:
            log.warning("the last run (started %s) did not stop cleanly%s; %d task(s) interrupted",
                        last.started_at if last else "?", ": e-stop latched" * self.gate.estop_latched, len(interrupted))

    async def _start_components(self) -> None:
        """Build each configured component from its section, bring its tables up to date, start it, in order."""
        core = Core(self)
        for cls in self.component_classes:
            await self.store.migrate(cls.name, cls.migrations)
            comp = cls(core, cls.section(self.cfg))
            self.components[cls.name] = comp
            await comp.start()
        self.components_started.set()

    async def _close_components(self) -> None:
        for name, comp in reversed(list(self.components.items())):
            try:
                await asyncio.wait_for(comp.close(), SHUTDOWN_TIMEOUT)
            except (TimeoutError, Exception) as err:  # noqa: BLE001 - shutdown must go on
                log.error("closing component %s failed: %s", name, err)

    def register_task_type(self, task_type: str, factory: TaskFactory, scope: Scope = Scope.TASKS_WRITE) -> None:
        if task_type in self._task_types or task_type in TASK_SCOPES:
            raise ValueError(f"task type {task_type!r} is registered already")
        self._task_types[task_type] = factory
        self.task_scopes[task_type] = scope

    def ws_topics(self) -> dict[str, Scope]:
        """Event-driven WebSocket topics of the running components, with the scope a subscriber needs."""
        return {t: roles for c in self.components.values() for t, roles in c.topics.items()}

    def _device_runner(self, dev: Any) -> Callable[[], Any]:
        async def run() -> None:
            try:
                dev.status = "starting"
                dev.error = None
                await dev.run()
            except asyncio.CancelledError:
                raise
            except Exception as err:
                dev.status = "error"
                dev.error = f"{type(err).__name__}: {err}"
                if dev is self.backends.drive:
                    self._drive_lost()
                raise

        return run

    def _drive_lost(self) -> None:
        """The drive link failed: command zero, forget teleop and end tasks, so motion resumes only on request."""
        self.command = Twist()
        self.gate.clear_teleop()
        self.tasks.cancel_all(Reason.DRIVE_LOST)
        self.drive_lost_at = self.now()

    def emergency_zero(self) -> None:
        """Stop commanding motion and send zero to the drive now (safe to call from a signal handler)."""
        self._stopping = True
        self.gate.clear_teleop()
        self.command = Twist()
        if self._loop is not None and self.backends is not None:
            self._loop.call_soon_threadsafe(self._spawn_zero)

    def _spawn_zero(self) -> None:
        self._zero_task = asyncio.ensure_future(self._zero_drive())

    async def _zero_drive(self) -> None:
        try:
            await asyncio.wait_for(self.backends.drive.set_velocity(0.0, 0.0), SHUTDOWN_TIMEOUT)
            log.info("shutdown: drive commanded to zero")
        except (TimeoutError, Exception) as err:  # noqa: BLE001 - shutdown must go on
            log.error("shutdown: could not command the drive to zero: %s", err)

    async def stop(self) -> None:
        """Ordered, bounded shutdown: drive to zero first, then control, saver, devices (reverse), store."""
        self._stopping = True
        self.gate.clear_teleop()
        self.tasks.cancel_all(Reason.SHUTDOWN)
        if self.backends is not None:
            await self._zero_drive()
        self.command = Twist()
        await self._close_components()
        for name in ("control", "pose_saver"):
            await self.supervisor.stop(name, SHUTDOWN_TIMEOUT)
        if self.watchdog is not None:
            await self.supervisor.stop("drive_watchdog", SHUTDOWN_TIMEOUT)
            await self.watchdog.stop()
        await self._save_pose_now()
        await self.task_journal.flush()
        await self.supervisor.stop_all(SHUTDOWN_TIMEOUT)
        if self.backends is not None:
            for dev in reversed(self.backends.devices()):
                try:
                    await asyncio.wait_for(dev.close(), SHUTDOWN_TIMEOUT)
                except (TimeoutError, Exception) as err:  # noqa: BLE001
                    log.error("closing %s failed: %s", dev.name, err)
        if self.backends is not None and self.backends.emulators is not None:
            await self.backends.emulators.close()
        if self.nav is not None:
            self.nav.close()
        await self.latch.clean_stop()
        await self.store.close()
        if self.watchdog is not None:
            self.watchdog.close()
        log.info("shutdown: robot stopped")

    # ---- background jobs -------------------------------------------------------------------------

    def _publish(self, topic: str, msg: Any) -> None:
        if topic == TOPIC_SCAN:
            self._scan_arrived = self.clock.now()  # the gate measures lidar staleness from arrival
        elif topic == TOPIC_ODOM and (self._odom_arrived is None or msg.stamp != self._odom_arrived[0]):
            self._odom_arrived = (msg.stamp, self.clock.now())  # and the drive's from a new sample's arrival
        self.hub.publish(topic, msg)

    async def _control_loop(self) -> None:
        period = 1.0 / self.cfg.server.control_rate
        while True:
            if self.watchdog is not None:
                self.watchdog.tick()
            await self._control_step()
            await self.clock.sleep(period)

    def _localize(self, odom: Odometry | None, scan: LaserScan | None) -> None:
        """Predict with the newest odometry; correct with a scan not used before (the EKF limits the rate)."""
        if odom is not None and odom is not self._last_odom:
            self.localization.predict(odom)
            self._last_odom = odom
        new_scan = scan if scan is not None and scan is not self._last_scan and odom is not None else None
        masked = None
        if new_scan is not None and self.cfg.localization.ignore_persons:  # masked only if the EKF or a search takes it
            persons = self._person_memory.update(self.epoch_now(), self.persons.tracks())
            masked = MaskedScan(new_scan, self.localization.pose(odom), persons, self.localization.on_map)
        if scan is not None and scan is not self._last_scan:
            self._last_scan = scan
            if new_scan is not None:
                self.correction.offer(new_scan, masked)
        self.relocalization.update(self.now(), odom, new_scan, masked)

    async def _control_step(self) -> None:
        bumper: BumperState | None = self.hub.latest(TOPIC_BUMPER)
        scan: LaserScan | None = self.hub.latest(TOPIC_SCAN)
        odom: Odometry | None = self.hub.latest(TOPIC_ODOM)
        self._localize(odom, scan)
        pose = self.pose()
        self.pose_history.add(self.epoch_now(), pose)
        busy = self.tasks.active is not None or self.gate.teleop_active(self.now()) or self.command != Twist()
        self.costmap.update(pose, scan, self.hub.latest(TOPIC_DEPTH), busy)
        inputs = GateInputs(
            bumper_pressed=None if bumper is None else bumper.pressed,
            last_scan=self._scan_arrived if scan else None,
            last_odom=self._odom_arrived[1] if odom and self._odom_arrived else None,
            scan_period=scan.scan_time if scan else 0.0,
            watchdog_armed=self.watchdog is None or self.watchdog.armed(),
        )
        t = self.now()
        auto = None
        if not self._stopping and not self.gate.estop_latched and not self.gate.teleop_active(t):
            velocity = odom.twist if odom is not None else Twist()
            ctx = self.nav.context(
                pose, velocity, self.localization.quality, bool(inputs.bumper_pressed), 1.0 / self.cfg.server.control_rate
            )
            ctx.persons = self.persons.positions()
            ctx.checking_pose = self.localization.checking
            auto = self.tasks.step(t, ctx)
        idle = auto is None and not self._stopping and not self.gate.estop_latched and not self.gate.teleop_active(t)
        turn = self.relocalization.turn(odom, idle)  # a turn in place for more view, asked only when idle
        if turn is not None:
            auto = turn
        cmd = Twist() if self._stopping else self.gate.update(t, inputs, auto)
        self.command = cmd
        await self.backends.drive.set_velocity(cmd.linear, cmd.angular)

    async def _pose_saver(self) -> None:
        while True:
            await self.clock.sleep(self.cfg.store.pose_save_interval)
            await self._save_pose_now()

    async def _save_pose_now(self) -> None:
        if self.hub.latest(TOPIC_ODOM) is None:
            return
        pose = self.pose()
        last = self._last_saved
        if last is not None and math.hypot(pose.x - last.x, pose.y - last.y) < 1e-3 and abs(pose.theta - last.theta) < 1e-3:
            return
        try:
            await self.store.save_pose(pose)
            self._last_saved = pose
        except MobikaError as err:
            log.error("saving the pose failed: %s", err)

    # ---- queries ---------------------------------------------------------------------------------

    def now(self) -> float:
        return self.clock.now()

    def epoch_now(self) -> float:
        """UNIX time [s] as the robot counts it (wall time in real time; scaled or virtual in simulation)."""
        return self._epoch0 + self.clock.now()

    def pose(self) -> Pose2D:
        return self.localization.pose(self.hub.latest(TOPIC_ODOM))

    def set_pose(self, pose: Pose2D) -> None:
        """Declare the robot's pose in the map (initial pose, or after it was carried elsewhere). The sensor layers
        are cleared: their marks were taken at a pose now known to be wrong (the static map stays)."""
        odom = self.hub.latest(TOPIC_ODOM)
        self.localization.set_pose(pose, odom)
        if self.costmap is not None:
            self.costmap.costmap.clear_obstacles()
        self._last_odom = odom
        self.relocalization.reset(check=True, stamp=-math.inf if odom is None else odom.stamp)

    @property
    def simulated(self) -> bool:
        return self.backends is not None and self.backends.simulator is not None

    def axis_state(self) -> AxisState | None:
        return self.hub.latest(TOPIC_AXIS)

    # ---- commands --------------------------------------------------------------------------------

    def teleop(self, linear: float, angular: float) -> Twist:
        """Drive by hand; takes over from (and cancels) any task."""
        if self._stopping:
            raise DeviceError("the robot is shutting down")
        if self.tasks.active is not None:
            self.tasks.cancel_all(Reason.TELEOP)
        return self.gate.teleop(linear, angular, self.now())

    async def estop(self, reason: str, by: str | None = None) -> bool:
        """Latch the e-stop and command zero at once, not at the next control period; then store the latch so that
        no restart releases it. Returns whether it is stored (False: the disk refused; the latch holds anyway)."""
        self.latch.latch(reason, by)
        self.tasks.cancel_all(Reason.ESTOP)
        self.command = Twist()
        try:
            await self.backends.drive.set_velocity(0.0, 0.0)
            await self.backends.axis.halt()
        finally:
            stored = await self.latch.store()
        return stored

    async def release_estop(self, by: str | None = None) -> bool:
        """Release the latch and store that; an axis whose homing the e-stop interrupted homes again."""
        self.latch.release(by)
        stored = await self.latch.store()
        state = self.axis_state()
        if state is not None and not state.homed and not state.moving:
            await self.backends.axis.home()
        return stored

    async def home_axis(self) -> None:
        """Run the tablet axis homing cycle (down to the lower limit switch)."""
        if self.gate.estop_latched:
            raise AxisError("e-stop is latched: release it before homing the tablet")
        await self.backends.axis.home()

    async def set_axis_height(self, height: float) -> float:
        """Move the tablet to ``height`` [m]; returns the target."""
        state = self.axis_state()
        if self.gate.estop_latched:
            raise AxisError("e-stop is latched: release it before moving the tablet")
        if state is None or not state.homed:
            raise AxisError("the tablet axis is not homed yet")
        await self.backends.axis.move_to(height)
        return height

    def sim_truth(self) -> dict[str, Any]:
        return self.backends.simulator.truth_snapshot()
