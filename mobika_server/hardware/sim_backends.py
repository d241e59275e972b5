"""Simulated devices: the same interfaces as the serial drivers, fed by the in-process simulator."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import TYPE_CHECKING, TypeVar

from ..clock import Clock, off_loop
from .interfaces import (
    TOPIC_AXIS,
    TOPIC_BATTERY,
    TOPIC_BUMPER,
    TOPIC_DEPTH,
    TOPIC_ODOM,
    TOPIC_SCAN,
    AxisDevice,
    BatteryDevice,
    BumperDevice,
    DepthCameraDevice,
    DriveDevice,
    LidarDevice,
    Publish,
)

if TYPE_CHECKING:
    from ..sim.simulator import Simulator
    from ..sim.still import RenderJob
    from .sim_physics import SimPhysics

T = TypeVar("T")


async def _render(job: RenderJob[T]) -> T:
    """A sensor frame: ray cast in a worker thread, or inline when the still render is cached (the noise alone)."""
    return job() if job.still else await off_loop(job)


class _Periodic:
    """Mixin: publish ``sample()`` on ``topic`` every ``period`` [s] of robot time (``carried``: SimPhysics does)."""

    topic: str
    period: float
    clock: Clock
    publish: Publish
    carried = False
    physics: SimPhysics | None = None  # what steps the simulator (SimPhysics.attach): synced before each sample

    def sample(self) -> object:
        raise NotImplementedError

    async def acquire(self) -> object:
        """The next message; sensors that ray-cast override it to cast off the event loop."""
        return self.sample()

    def _command(self, command: Callable[..., object], *args: float) -> None:
        """Give the simulator a command at the clock's time: a resting physics takes its steps due first and then
        steps at its full rate again if the command ends the rest."""
        physics = self.physics
        if physics is not None:
            physics.sync()
        command(*args)
        if physics is not None:
            physics.wake()

    def carried_at(self, dt: float) -> bool:
        """True when the physics stepping every ``dt`` [s] can publish this device: its rate, a plain sample."""
        return type(self).acquire is _Periodic.acquire and abs(self.period - dt) <= 1e-9 * dt

    async def run(self) -> None:
        self.status = "ok"
        if self.carried:
            await asyncio.get_running_loop().create_future()  # never done: the physics publishes it (until cancelled)
        while True:
            t0 = self.clock.now()
            if self.physics is not None:
                self.physics.sync()
            self.publish(self.topic, await self.acquire())
            await self.clock.sleep(self.period - (self.clock.now() - t0))  # the rate holds while a worker casts


class SimDrive(_Periodic, DriveDevice):
    topic = TOPIC_ODOM

    def __init__(self, publish: Publish, sim: Simulator, clock: Clock, rate: float = 50.0) -> None:
        super().__init__(publish)
        self.sim, self.clock, self.period = sim, clock, 1.0 / rate

    def sample(self) -> object:
        return self.sim.odometry()

    async def set_velocity(self, linear: float, angular: float) -> None:
        if linear == angular == 0.0 and self.sim.commanded() == (0.0, 0.0):  # as it is: nothing to sync or wake
            self.sim.set_velocity_command(0.0, 0.0)
            return
        self._command(self.sim.set_velocity_command, linear, angular)

    async def close(self) -> None:
        self.sim.set_velocity_command(0.0, 0.0)
        await super().close()


class SimLidar(_Periodic, LidarDevice):
    topic = TOPIC_SCAN

    def __init__(self, publish: Publish, sim: Simulator, clock: Clock, rate: float) -> None:
        super().__init__(publish)
        self.sim, self.clock, self.period = sim, clock, 1.0 / rate

    def sample(self) -> object:
        return self.sim.scan()

    async def acquire(self) -> object:
        return await _render(self.sim.scan_job())  # ~5 ms of ray casting


class SimDepthCamera(_Periodic, DepthCameraDevice):
    topic = TOPIC_DEPTH

    def __init__(self, publish: Publish, sim: Simulator, clock: Clock, rate: float) -> None:
        super().__init__(publish)
        self.sim, self.clock, self.period = sim, clock, 1.0 / rate

    def sample(self) -> object:
        return self.sim.depth_frame()

    async def acquire(self) -> object:
        return await _render(self.sim.depth_job())  # ~10 ms of ray casting, 4,800 rays at 80 x 60


class SimAxis(_Periodic, AxisDevice):
    topic = TOPIC_AXIS

    def __init__(self, publish: Publish, sim: Simulator, clock: Clock, rate: float = 10.0) -> None:
        super().__init__(publish)
        self.sim, self.clock, self.period = sim, clock, 1.0 / rate
        self._still: asyncio.Future[None] | None = None  # the wait of a still carriage for the next command

    def sample(self) -> object:
        return self.sim.axis_state()

    async def run(self) -> None:
        """The state every ``period``; with a resting physics (``SimPhysics.rest``, real time) only while the carriage
        moves: a still one changes only with a command, so its state is published once, then again at the next
        command. In lockstep runs at every period as ever (the instants of the samples stay the same)."""
        physics = self.physics
        if physics is None or not physics.rest:
            await super().run()
            return
        self.status = "ok"
        loop = asyncio.get_running_loop()
        while True:
            t0 = self.clock.now()
            physics.sync()
            state = self.sim.axis_state()
            self.publish(self.topic, state)
            if state.moving:
                await self.clock.sleep(self.period - (self.clock.now() - t0))
                continue
            self._still = loop.create_future()
            try:
                await self._still
            finally:
                self._still = None

    def _command(self, command: Callable[..., object], *args: float) -> None:
        super()._command(command, *args)
        if self._still is not None and not self._still.done():
            self._still.set_result(None)  # the next state is published by the task

    async def move_to(self, height: float) -> None:
        self._command(self.sim.axis_move_to, height)
        self.publish(self.topic, self.sim.axis_state())

    async def home(self) -> None:
        self._command(self.sim.axis_home)

    async def halt(self) -> None:
        self._command(self.sim.axis_stop)


class SimBumper(_Periodic, BumperDevice):
    topic = TOPIC_BUMPER

    def __init__(self, publish: Publish, sim: Simulator, clock: Clock, rate: float = 50.0) -> None:
        super().__init__(publish)
        self.sim, self.clock, self.period = sim, clock, 1.0 / rate

    def sample(self) -> object:
        return self.sim.bumper()


class SimBattery(_Periodic, BatteryDevice):
    topic = TOPIC_BATTERY

    def __init__(self, publish: Publish, sim: Simulator, clock: Clock, rate: float = 1.0) -> None:
        super().__init__(publish)
        self.sim, self.clock, self.period = sim, clock, 1.0 / rate

    def sample(self) -> object:
        return self.sim.battery()
