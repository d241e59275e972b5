"""The drive watchdog: a thread that zeroes the drive when the control loop stops ticking, needing no event loop."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

log = logging.getLogger(__name__)


class LoopWatchdog:
    """Calls ``zero()`` from its own thread once the control loop has not ticked for ``timeout`` [s].

    The control loop calls :meth:`tick` every period. A stall (a blocked call, a long computation, a bug that stops
    the loop) is detected within ``timeout`` plus one check period (``timeout / 5``) and reported in
    :meth:`diagnostics`; ``zero`` is called once per stall and must be safe from any thread.
    """

    def __init__(self, timeout: float, zero: Callable[[], None], clock: Callable[[], float] = time.monotonic) -> None:
        self.timeout = timeout
        self._zero = zero
        self._clock = clock
        self._last_tick = clock()
        self._stall_started: float | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.stalls = 0
        self.zero_errors = 0
        self.longest_stall = 0.0
        self.last_stall: dict[str, float] | None = None

    def tick(self) -> None:
        now = self._clock()
        started = self._stall_started
        if started is not None:
            self._stall_started = None
            duration = now - self._last_tick
            self.longest_stall = max(self.longest_stall, duration)
            self.last_stall = {"detected_after": started - self._last_tick, "duration": duration, "ended": time.time()}
            log.error("control loop stalled for %.2f s: the drive was zeroed by the watchdog", duration)
        self._last_tick = now

    def check(self) -> bool:
        """One check (the thread calls it; tests may too): True if it zeroed the drive just now."""
        now = self._clock()
        if self._stall_started is not None or now - self._last_tick <= self.timeout:
            return False
        self._stall_started = now
        self.stalls += 1
        try:
            self._zero()
        except Exception:
            self.zero_errors += 1
            log.exception("watchdog: zeroing the drive failed")
        return True

    def start(self) -> None:
        if self._thread is None:
            self._last_tick = self._clock()
            self._thread = threading.Thread(target=self._run, name="drive-watchdog", daemon=True)
            self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self.timeout / 5):
            self.check()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None

    def diagnostics(self) -> dict[str, Any]:
        stalled = self._stall_started is not None
        return {
            "timeout": self.timeout,
            "running": self._thread is not None,
            "stalled_now": stalled,
            "stalls": self.stalls,
            "longest_stall": round(self.longest_stall, 3),
            "last_stall": self.last_stall,
            "zero_errors": self.zero_errors,
        }
