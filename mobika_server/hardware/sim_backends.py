"""Simulated devices: the same interfaces as the serial drivers, fed by the in-process simulator."""

from __future__ import annotations

import asyncio
from collections.abc import Iterable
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

T = TypeVar("T")


class SimPhysics:
    """Advances the simulator in fixed steps of ``dt`` [s] so that its time follows the robot clock.

    ``auto_stop`` [s]: a velocity command older than this (in simulated time) is dropped, as the firmware's
    AUTO_STOP drops it: after the daemon was frozen the catch-up follows the last command only until it expired,
    instead of driving the whole frozen time blind (None: the command is held, e.g. an emulated board owns it).
    """

    def __init__(self, sim: Simulator, clock: Clock, dt: float, auto_stop: float | None = None) -> None:
        self.sim, self.clock, self.dt, self.auto_stop = sim, clock, dt, auto_stop
        self._t0: float | None = None
        self._carried: list[_Periodic] = []

    def carry(self, devices: Iterable[object]) -> None:
        """Publish each of ``devices`` whose sample is a plain read at the physics' own rate (the simulated drive's
        odometry, the bumper) right after the steps of each wake, instead of waking a task of its own as often: the
        same messages at the same rate, each as fresh as the physics (two fewer wake-ups per physics step)."""
        for dev in devices:
            if isinstance(dev, _Periodic) and dev.carried_at(self.dt):
                dev.carried = True
                self._carried.append(dev)

    def catch_up(self, target: float, max_steps: int = 50) -> int:
        """Step towards simulated time ``target`` [s] (at most ``max_steps`` steps); returns the steps taken."""
        sim, steps = self.sim, 0
        while sim.time + 0.5 * self.dt <= target and steps < max_steps:
            if self._expired():
                sim.set_velocity_command(0.0, 0.0)
            sim.step(self.dt)
            steps += 1
        return steps

    def _expired(self) -> bool:
        sim, limit = self.sim, self.auto_stop
        return limit is not None and sim.time - sim.commanded_at > limit and sim.commanded() != (0.0, 0.0)

    async def run(self, chunk: int = 10, chunks: int = 5) -> None:
        """Follow the clock: after each ``dt`` the steps due, at most ``chunks`` × ``chunk`` of them, yielding to the
        loop between chunks (a catch-up after the loop was late stays one short callback at a time)."""
        if self._t0 is None:
            self._t0 = self.clock.now() - self.sim.time
        while True:
            for _ in range(chunks):
                if self.catch_up(self.clock.now() - self._t0, chunk) < chunk:
                    break
                await asyncio.sleep(0)
            for dev in self._carried:
                dev.publish(dev.topic, dev.sample())
            await self.clock.sleep(self.dt)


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

    def sample(self) -> object:
        raise NotImplementedError

    async def acquire(self) -> object:
        """The next message; sensors that ray-cast override it to cast off the event loop."""
        return self.sample()

    def carried_at(self, dt: float) -> bool:
        """True when the physics stepping every ``dt`` [s] can publish this device: its rate, a plain sample."""
        return type(self).acquire is _Periodic.acquire and abs(self.period - dt) <= 1e-9 * dt

    async def run(self) -> None:
        self.status = "ok"
        if self.carried:
            await asyncio.get_running_loop().create_future()  # never done: the physics publishes it (until cancelled)
        while True:
            t0 = self.clock.now()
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
        self.sim.set_velocity_command(linear, angular)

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

    def sample(self) -> object:
        return self.sim.axis_state()

    async def move_to(self, height: float) -> None:
        self.sim.axis_move_to(height)
        self.publish(self.topic, self.sim.axis_state())

    async def home(self) -> None:
        self.sim.axis_home()

    async def halt(self) -> None:
        self.sim.axis_stop()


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
