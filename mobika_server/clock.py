"""Robot time: a scaled view of the event loop's monotonic clock, and a virtual-time loop for lockstep runs."""

from __future__ import annotations

import asyncio
import heapq
import itertools
import selectors
from collections.abc import Callable, Coroutine
from typing import Any, TypeVar

T = TypeVar("T")


class Clock:
    """Robot time [s]: loop time scaled by ``scale`` (simulated seconds per wall second)."""

    def __init__(self, scale: float = 1.0) -> None:
        if scale <= 0:
            raise ValueError("time scale must be positive")
        self.scale = scale
        self._loop: asyncio.AbstractEventLoop | None = None
        self._t0_loop: float | None = None

    def _loop_time(self) -> float:
        if self._loop is None:
            self._loop = asyncio.get_running_loop()
        t = self._loop.time()
        if self._t0_loop is None:
            self._t0_loop = t
        return t

    def now(self) -> float:
        """Robot time since the clock's first use [s]."""
        return (self._loop_time() - (self._t0_loop or 0.0)) * self.scale

    def host_now(self) -> float:
        """The host's monotonic time since the clock's first use [s], unscaled (virtual in lockstep runs)."""
        return self._loop_time() - (self._t0_loop or 0.0)

    async def sleep(self, seconds: float) -> None:
        """Sleep ``seconds`` of robot time."""
        await asyncio.sleep(max(0.0, seconds) / self.scale)


class _VirtualSelector(selectors.DefaultSelector):
    """Polls without blocking and advances the owning loop's virtual clock instead of waiting."""

    def __init__(self) -> None:
        super().__init__()
        self.loop: VirtualTimeLoop | None = None

    def select(self, timeout: float | None = None) -> list[tuple[selectors.SelectorKey, int]]:
        loop = self.loop
        if loop is not None and loop.executor_jobs:
            # a worker thread is busy: wait for it in real time, as if it took no virtual time
            return super().select(None if timeout is None else 0.001 if timeout <= 0 else min(timeout, 0.05))
        events = super().select(0)
        if not events and loop is not None and timeout is not None and timeout > 0:
            loop.advance(timeout)
        return events


class _FifoTimer(asyncio.TimerHandle):
    """A timer that orders after every timer of the same deadline scheduled before it (asyncio's compare only the
    deadline, so equal deadlines come out of the heap in an order that depends on everything pushed meanwhile).
    The loop's heap (heapq) compares with ``<`` only."""

    __slots__ = ("_seq",)

    def __init__(self, when: float, callback: Any, args: Any, loop: Any, context: Any, seq: int) -> None:
        super().__init__(when, callback, args, loop, context)
        self._seq = seq

    def __lt__(self, other: Any) -> bool:
        if isinstance(other, _FifoTimer):
            return (self._when, self._seq) < (other._when, other._seq)
        return super().__lt__(other)

    __hash__ = asyncio.TimerHandle.__hash__


class VirtualTimeLoop(asyncio.SelectorEventLoop):
    """An event loop whose clock jumps to the next timer when idle: the daemon's own tasks in lockstep.

    Sleeps cost no wall time, so a simulated hour runs as fast as the CPU allows, deterministically.
    """

    def __init__(self) -> None:
        selector = _VirtualSelector()
        super().__init__(selector)
        selector.loop = self
        self._virtual_time = 0.0
        self.executor_jobs = 0
        self._timer_seq = itertools.count()

    def call_at(self, when: float, callback: Any, *args: Any, context: Any = None) -> asyncio.TimerHandle:
        """As asyncio's, with timers of equal deadlines run in the order they were scheduled (reproducible runs)."""
        self._check_closed()
        timer = _FifoTimer(when, callback, args, self, context, next(self._timer_seq))
        heapq.heappush(self._scheduled, timer)
        timer._scheduled = True
        return timer

    def run_in_executor(self, executor: Any, func: Any, *args: Any) -> asyncio.Future[Any]:
        fut = super().run_in_executor(executor, func, *args)
        self.executor_jobs += 1
        fut.add_done_callback(self._job_done)
        return fut

    def _job_done(self, _: asyncio.Future[Any]) -> None:
        self.executor_jobs -= 1

    def time(self) -> float:
        return self._virtual_time

    def advance(self, seconds: float) -> None:
        self._virtual_time += seconds


def in_lockstep() -> bool:
    """True on a :class:`VirtualTimeLoop`, where work must run inline to stay deterministic."""
    return isinstance(asyncio.get_running_loop(), VirtualTimeLoop)


async def off_loop(fn: Callable[[], T]) -> T:
    """``fn()`` in a worker thread, so that the event loop keeps time; inline in lockstep runs.

    On a virtual-time loop a worker thread would finish at a wall-clock moment, between tasks of the same virtual
    instant in an order that differs from run to run; inline the run stays reproducible (and costs no virtual time).
    """
    if in_lockstep():
        return fn()
    return await asyncio.to_thread(fn)


def run_virtual(coro: Coroutine[Any, Any, T]) -> T:
    """Run a coroutine to completion on a fresh :class:`VirtualTimeLoop`."""
    loop = VirtualTimeLoop()
    try:
        asyncio.set_event_loop(loop)
        return loop.run_until_complete(coro)
    finally:
        try:
            loop.run_until_complete(loop.shutdown_asyncgens())
        finally:
            asyncio.set_event_loop(None)
            loop.close()
