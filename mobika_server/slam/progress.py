"""A text progress bar for the command line (stderr, redrawn at most ten times a second)."""

from __future__ import annotations

import sys
import time
from typing import TextIO

WIDTH = 30  # [characters] of the bar


class ProgressBar:
    """Call with (stage, done, total); a new stage starts a new line."""

    def __init__(self, stream: TextIO | None = None, period: float = 0.1) -> None:
        self.stream, self.period = stream or sys.stderr, period
        self._stage: str | None = None
        self._last = 0.0
        self._t0 = time.monotonic()

    def __call__(self, stage: str, done: int, total: int) -> None:
        now = time.monotonic()
        if stage != self._stage:
            if self._stage is not None:
                self.stream.write("\n")
            self._stage, self._t0 = stage, now
        elif done < total and now - self._last < self.period:
            return
        self._last = now
        frac = done / total if total else 1.0
        bar = "#" * round(frac * WIDTH)
        self.stream.write(f"\r{stage:>14} [{bar:<{WIDTH}}] {done}/{total} {100 * frac:5.1f} % {now - self._t0:6.1f} s")
        self.stream.flush()

    def close(self) -> None:
        if self._stage is not None:
            self.stream.write("\n")
            self.stream.flush()
            self._stage = None
