"""Simulated devices: the same interfaces as the serial drivers, fed by the in-process simulator."""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Iterable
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
MAX_SYNC_STEPS = 250  # steps a sync takes at most (5 s at 50 Hz: a rest is far shorter)


class SimPhysics:
    """Advances the simulator in fixed steps of ``dt`` [s] so that its time follows the robot clock.

    ``auto_stop`` [s]: a velocity command older than this (in simulated time) is dropped, as the firmware's
    AUTO_STOP drops it: after the daemon was frozen the catch-up follows the last command only until it expired,
    instead of driving the whole frozen time blind (None: the command is held, e.g. an emulated board owns it).

    ``rest`` [s] (0: never): while the simulator rests (a step would change only its time, the battery's charge
    and the odometry's noise draws: see ``Simulator.resting``) and ``full_rate()`` is False, the task wakes only
    this often and takes the steps due at once. The same steps, only later: each attached device syncs it before
    it reads the simulator, and a velocity or axis command first syncs it, then ends the rest at once, so what
    moves is stepped at every ``dt`` as before; the carried drive and bumper are published at each wake (a
    standing drive's unchanged pose and a bumper that cannot be pressed while nothing moves, every ``rest``).
    """

    def __init__(
        self, sim: Simulator, clock: Clock, dt: float, auto_stop: float | None = None, rest: float = 0.0,
        full_rate: Callable[[], bool] = lambda: False,
    ) -> None:
        self.sim, self.clock, self.dt, self.auto_stop = sim, clock, dt, auto_stop
        self.rest, self._full_rate = rest, full_rate
        self._t0: float | None = None
        self._carried: list[_Periodic] = []
        self._resting: asyncio.Future[bool] | None = None  # the wait of a rest in progress (done: it ends now)

    def attach(self, devices: Iterable[object]) -> None:
        """The simulated devices read and command the simulator through this physics (``sync``, ``wake``); each
        whose sample is a plain read at the physics' own rate (the drive's odometry, the bumper) is published by
        it right after the steps of each wake instead of waking a task of its own as often: the same messages at
        the same rate, each as fresh as the physics."""
        for dev in devices:
            if isinstance(dev, _Periodic):
                dev.physics = self
                if dev.carried_at(self.dt):
                    dev.carried = True
                    self._carried.append(dev)

    def sync(self) -> None:
        """During a rest: take the steps due by now (a device is about to read or command the simulator)."""
        if self._resting is not None and self._t0 is not None:
            self.catch_up(self.clock.now() - self._t0, MAX_SYNC_STEPS)

    def wake(self) -> None:
        """End a rest at once if the simulator no longer rests (after a velocity or axis command)."""
        fut = self._resting
        if fut is not None and not fut.done() and not self.sim.resting():
            fut.set_result(True)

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
        """Follow the clock: after each ``dt`` (or rest) the steps due, at most ``chunks`` × ``chunk`` of them,
        yielding to the loop between chunks (a catch-up after the loop was late stays one short callback at a time)."""
        if self._t0 is None:
            self._t0 = self.clock.now() - self.sim.time
        woken = False  # a command ended the last rest: its steps are taken, its messages published
        while True:
            steps = 0
            for _ in range(chunks):
                n = self.catch_up(self.clock.now() - self._t0, chunk)
                steps += n
                if n < chunk:
                    break
                await asyncio.sleep(0)
            if steps or not woken:
                for dev in self._carried:
                    dev.publish(dev.topic, dev.sample())
            if self.rest > self.dt and self.sim.resting() and not self._full_rate():
                woken = await self._rest_a_while()
            else:
                woken = False
                await self.clock.sleep(self.dt)

    async def _rest_a_while(self) -> bool:
        """Wait ``rest`` or until ``wake``; True if woken."""
        loop = asyncio.get_running_loop()
        self._resting = fut = loop.create_future()
        timer = loop.call_later(self.rest / self.clock.scale, _end_rest, fut)
        try:
            return await fut
        finally:
            timer.cancel()
            self._resting = None


def _end_rest(fut: asyncio.Future[bool]) -> None:
    if not fut.done():  # not woken meanwhile
        fut.set_result(False)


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

    def _commanded(self) -> None:
        if self._still is not None and not self._still.done():
            self._still.set_result(None)

    async def move_to(self, height: float) -> None:
        self._command(self.sim.axis_move_to, height)
        self.publish(self.topic, self.sim.axis_state())
        self._commanded()

    async def home(self) -> None:
        self._command(self.sim.axis_home)
        self._commanded()

    async def halt(self) -> None:
        self._command(self.sim.axis_stop)
        self._commanded()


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
