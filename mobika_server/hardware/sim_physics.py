"""The simulator's physics task: fixed steps that follow the robot clock, fewer wake-ups while nothing moves."""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, Any

from ..clock import Clock

if TYPE_CHECKING:
    from ..sim.simulator import Simulator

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
        self._carried: list[Any] = []
        self._resting: asyncio.Future[bool] | None = None  # the wait of a rest in progress (done: it ends now)

    def attach(self, devices: Iterable[Any]) -> None:
        """The simulated devices read and command the simulator through this physics (``sync``, ``wake``); each
        whose sample is a plain read at the physics' own rate (the drive's odometry, the bumper) is published by
        it right after the steps of each wake instead of waking a task of its own as often: the same messages at
        the same rate, each as fresh as the physics."""
        for dev in devices:
            carried_at = getattr(dev, "carried_at", None)  # a simulated device (sim_backends._Periodic)
            if carried_at is not None:
                dev.physics = self
                if carried_at(self.dt):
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
            published = False
            for _ in range(chunks):
                n = self.catch_up(self.clock.now() - self._t0, chunk)
                if n:  # each chunk's odometry and bumper before the loop runs on: a catch-up hides no contact
                    self._publish_carried()
                    published = True
                if n < chunk:
                    break
                await asyncio.sleep(0)
            if not published and not woken:
                self._publish_carried()
            if self.rest > self.dt and self.sim.resting() and not self._full_rate():
                woken = await self._rest_a_while()
            else:
                woken = False
                await self.clock.sleep(self.dt)

    def _publish_carried(self) -> None:
        for dev in self._carried:
            dev.publish(dev.topic, dev.sample())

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
