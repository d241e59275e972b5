"""Simulated devices: the same interfaces as the serial drivers, fed by the in-process simulator."""

from __future__ import annotations

from typing import TYPE_CHECKING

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


class SimPhysics:
    """Advances the simulator in fixed steps of ``dt`` [s] so that its time follows the robot clock."""

    def __init__(self, sim: Simulator, clock: Clock, dt: float) -> None:
        self.sim, self.clock, self.dt = sim, clock, dt
        self._t0: float | None = None

    async def run(self) -> None:
        if self._t0 is None:
            self._t0 = self.clock.now() - self.sim.time
        while True:
            target = self.clock.now() - self._t0
            steps = 0
            while self.sim.time + 0.5 * self.dt <= target and steps < 50:
                self.sim.step(self.dt)
                steps += 1
            await self.clock.sleep(self.dt)


class _Periodic:
    """Mixin: publish ``sample()`` on ``topic`` every ``period`` [s] of robot time."""

    topic: str
    period: float
    clock: Clock
    publish: Publish

    def sample(self) -> object:
        raise NotImplementedError

    async def acquire(self) -> object:
        """The next message; sensors that ray-cast override it to cast off the event loop."""
        return self.sample()

    async def run(self) -> None:
        self.status = "ok"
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

    def zero_from_thread(self) -> None:
        self.sim.set_velocity_command(0.0, 0.0)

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
        return await off_loop(self.sim.scan_job())  # ~5 ms of ray casting


class SimDepthCamera(_Periodic, DepthCameraDevice):
    topic = TOPIC_DEPTH

    def __init__(self, publish: Publish, sim: Simulator, clock: Clock, rate: float) -> None:
        super().__init__(publish)
        self.sim, self.clock, self.period = sim, clock, 1.0 / rate

    def sample(self) -> object:
        return self.sim.depth_frame()

    async def acquire(self) -> object:
        return await off_loop(self.sim.depth_job())  # ~10 ms of ray casting, 4,800 rays at 80 x 60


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
