"""Where a loop stall comes from: the loop's own work per iteration and callback, GC pauses, late wake-ups."""

from __future__ import annotations

import asyncio
import asyncio.base_events
import asyncio.events
import gc
import selectors
import threading
import time
from typing import Any


def where(handle: asyncio.Handle) -> str:
    """The task a callback steps (name, then its innermost coroutine frames), else the callback itself."""
    task = getattr(handle._callback, "__self__", None)
    if not isinstance(task, asyncio.Task):
        return repr(handle)[:120]
    frames, coro = [], task.get_coro()
    while coro is not None:
        frame = getattr(coro, "cr_frame", None) or getattr(coro, "gi_frame", None)
        if frame is not None:
            frames.append(f"{frame.f_code.co_name}:{frame.f_lineno}")
        coro = getattr(coro, "cr_await", None) or getattr(coro, "gi_yieldfrom", None)
    return f"{task.get_name()} {' > '.join(frames[-3:])}"


class LoopWatch:
    """Installed for the whole process. The loop thread's CPU time [s] is its own work, whatever the machine's load:
    the longest iteration's (the callbacks a lag probe waits behind) with its costliest callback, and the costliest
    callback's; so is the longest garbage collection's, in CPU time of the thread it ran on (its generation and
    thread; and the longest on the loop's thread); the wall time [s] also counts waits for the GIL and a CPU: the
    longest wait of the loop's select past its timeout."""

    def __init__(self) -> None:
        self._gc_t0: dict[int, float] = {}
        self._top: tuple[float, str] = (0.0, "")
        self._loop_thread = threading.get_ident()  # installed by the thread that runs the loop
        self.reset()

    def reset(self) -> None:
        self.iteration: tuple[float, str] = (0.0, "")
        self.callback: tuple[float, str] = (0.0, "")
        self.collection: tuple[float, int, str] = (0.0, 0, "")
        self.loop_collection = 0.0
        self.late = 0.0

    def install(self) -> None:
        run, select, once, watch = (asyncio.events.Handle._run, selectors.EpollSelector.select,
                                    asyncio.base_events.BaseEventLoop._run_once, self)

        def timed_run(handle: asyncio.Handle) -> None:
            cpu = time.thread_time()
            run(handle)
            took = time.thread_time() - cpu
            if took > watch._top[0]:
                watch._top = (took, where(handle))

        def timed_select(sel: selectors.EpollSelector, timeout: float | None = None) -> Any:
            t = time.perf_counter()
            out = select(sel, timeout)
            if timeout is not None and timeout >= 0:
                watch.late = max(watch.late, time.perf_counter() - t - timeout)
            return out

        def timed_once(loop: asyncio.base_events.BaseEventLoop) -> None:
            watch._top, cpu = (0.0, ""), time.thread_time()
            once(loop)
            took = time.thread_time() - cpu
            if took > watch.iteration[0]:
                watch.iteration = (took, watch._top[1])
            if watch._top[0] > watch.callback[0]:
                watch.callback = watch._top

        asyncio.events.Handle._run = timed_run
        selectors.EpollSelector.select = timed_select
        asyncio.base_events.BaseEventLoop._run_once = timed_once
        gc.callbacks.append(self._collected)

    def _collected(self, phase: str, info: dict[str, int]) -> None:
        ident = threading.get_ident()
        if phase == "start":
            self._gc_t0[ident] = time.thread_time()
            return
        took = time.thread_time() - self._gc_t0.pop(ident, time.thread_time())
        if took > self.collection[0]:
            self.collection = (took, info["generation"], threading.current_thread().name)
        if ident == self._loop_thread:
            self.loop_collection = max(self.loop_collection, took)

    def report(self) -> dict[str, Any]:
        return {"iteration": self.iteration[0], "iteration_where": self.iteration[1], "callback": self.callback[0],
                "callback_where": self.callback[1], "gc": self.collection[0], "gc_gen": self.collection[1],
                "gc_thread": self.collection[2], "gc_loop": self.loop_collection, "late": self.late}

    @staticmethod
    def line(r: dict[str, Any]) -> str:
        ms = 1000.0
        return (f"the loop's own work: longest iteration {r['iteration'] * ms:.1f} ms CPU (most in "
                f"{r['iteration_where'] or '-'}), longest callback {r['callback'] * ms:.1f} ms CPU "
                f"({r['callback_where'] or '-'}); longest collection {r['gc'] * ms:.1f} ms CPU (gen {r['gc_gen']}, "
                f"{r['gc_thread'] or '-'}; on the loop's thread {r['gc_loop'] * ms:.1f} ms); select woke "
                f"{r['late'] * ms:.1f} ms late at most")
