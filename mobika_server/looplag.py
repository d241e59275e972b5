"""Measures how late the event loop wakes a sleeping task: the runtime's own responsiveness figure."""

from __future__ import annotations

import asyncio
from collections import deque

import numpy as np


class LoopLagMonitor:
    """Sleeps ``interval`` [s] over and over and records the overshoot [s] of each wake-up."""

    def __init__(self, interval: float = 0.05, window: int = 1200) -> None:
        self.interval = interval
        self.samples: deque[float] = deque(maxlen=window)

    async def run(self) -> None:
        loop = asyncio.get_running_loop()
        while True:
            t0 = loop.time()
            await asyncio.sleep(self.interval)
            self.samples.append(max(0.0, loop.time() - t0 - self.interval))

    def stats(self, seconds: float | None = None) -> dict[str, float | int]:
        """p50, p99 and max lag [ms] over the window, or over its last ``seconds`` [s]."""
        samples = list(self.samples)
        if seconds is not None:
            samples = samples[-max(1, round(seconds / self.interval)):]
        if not samples:
            return {"samples": 0, "p50_ms": 0.0, "p99_ms": 0.0, "max_ms": 0.0}
        a = np.asarray(samples, float) * 1000.0
        return {
            "samples": int(a.size),
            "p50_ms": round(float(np.percentile(a, 50)), 3),
            "p99_ms": round(float(np.percentile(a, 99)), 3),
            "max_ms": round(float(a.max()), 3),
        }
