"""The simulation's own tasks in a running robot: physics, emulated device boards and the simulated detector."""

from __future__ import annotations

import logging
from functools import partial
from typing import TYPE_CHECKING

import numpy as np

from ..clock import in_lockstep
from ..errors import InvalidRequest
from ..hardware.interfaces import TOPIC_ODOM

if TYPE_CHECKING:
    from ..runtime import Robot
    from .detector import SimDetector

log = logging.getLogger(__name__)

REST = 0.1  # [s] the physics wakes this often while the simulator rests: odometry at 10 Hz, far inside odom_stale


def spawn_simulation(robot: Robot) -> None:
    """Spawn, under the robot's supervisor, what the simulated devices need besides their own device tasks."""
    from ..hardware.sim_backends import SimDrive
    from ..hardware.sim_physics import SimPhysics

    cfg, backends, sv = robot.cfg, robot.backends, robot.supervisor
    drive = backends.drive
    auto_stop = cfg.server.loop_watchdog if isinstance(drive, SimDrive) else None
    board = backends.emulators.items.get("arduino") if backends.emulators is not None else None
    if board is not None:
        auto_stop = board.auto_stop  # the emulated firmware's AUTO_STOP_INTERVAL: it refreshes the command
    # resting in real time only, with the simulator's own devices (an emulated board commands it behind their back);
    # lockstep runs step every dt (their wake-ups cost no sleep, and the steps' order with the sensors stays as it was)
    rest = 0.0 if in_lockstep() or (backends.emulators is not None and backends.emulators.items) else REST

    def odom_wanted() -> bool:  # at the full rate, e.g. for a map recording (it takes every odometry)
        return robot.hub.subscriber_count(TOPIC_ODOM) > 0

    physics = SimPhysics(backends.simulator, robot.clock, 1.0 / cfg.sim.physics_rate, auto_stop, rest, odom_wanted)
    physics.attach(backends.devices())
    sv.spawn("sim.physics", physics.run)


def spawn_emulators(robot: Robot) -> None:
    """The emulated device boards (bytes on a pseudo-terminal), each a supervised task."""
    for name, emu in robot.backends.emulators.items.items():
        robot.supervisor.spawn(f"emulator.{name}", emu.run)


def spawn_detector(robot: Robot) -> None:
    """The simulated person detector, unless a real device is attached: simulated persons must never reach a real
    robot's planners."""
    cfg = robot.cfg
    if cfg.hardware_devices():
        log.warning("simulated person detector off: real devices %s", ", ".join(cfg.hardware_devices()))
        return
    from .detector import SimDetector

    sim_rng = np.random.default_rng(cfg.sim.seed + 101)
    detector = SimDetector(robot.backends.simulator.world, cfg.sim.detector, sim_rng)
    robot.supervisor.spawn("sim.detector", partial(_detect, robot, detector))


async def _detect(robot: Robot, detector: SimDetector) -> None:
    """Emulates the external person detector: batches of what it sees, through the API's own path."""
    from ..api.schemas import PersonsBatch

    cfg = robot.cfg.sim.detector
    sim = robot.backends.simulator
    while True:
        await robot.clock.sleep(1.0 / cfg.rate)
        stamp = robot.epoch_now() - cfg.latency
        batch = detector.batch(sim.truth(), stamp)
        try:
            robot.persons.ingest(PersonsBatch.model_validate(batch))
        except InvalidRequest as err:
            log.debug("simulated detector batch refused: %s", err)
