"""Fall detection from person tracks (pure, time-explicit): lying outside every bed for a while is a suspected fall."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class SuspectedFall:
    person_id: str
    x: float  # [m] where the detector reports them (a lying person's head)
    y: float  # [m]
    since: float  # [s] when they were first seen lying there


class FallDetector:
    """Per track: the time it turned to lying outside the beds; ``lying_time`` [s] later it is reported, once.

    Standing up, sitting, getting into a bed or the track being forgotten re-arms it; so does a track whose
    ``lying_age`` is None (``freshness.with_ages``: all its lying came before staff resolved that person's
    emergency, i.e. they were helped up and not seen lying since). ``beds`` are rectangles
    (x_min, y_min, x_max, y_max) [m], grown by ``margin`` [m] (a lying person is reported at their head, which
    may lie on the edge of the mattress).
    """

    def __init__(self, lying_time: float, beds: Sequence[tuple[float, float, float, float]], margin: float) -> None:
        self.lying_time, self.margin = lying_time, margin
        self.beds = list(beds)
        self._since: dict[str, float] = {}
        self._reported: set[str] = set()

    def in_bed(self, x: float, y: float) -> bool:
        m = self.margin
        return any(x0 - m <= x <= x1 + m and y0 - m <= y <= y1 + m for x0, y0, x1, y1 in self.beds)

    def update(self, tracks: Iterable[dict[str, Any]], t: float) -> list[SuspectedFall]:
        """The tracks seen at ``t`` [s] (id, x, y, posture); the falls that become suspected now."""
        out: list[SuspectedFall] = []
        seen = set()
        for tr in tracks:
            pid = tr["id"]
            seen.add(pid)
            if tr["posture"] != "lying" or tr.get("lying_age", 0.0) is None or self.in_bed(tr["x"], tr["y"]):
                self._since.pop(pid, None)
                self._reported.discard(pid)
                continue
            since = self._since.setdefault(pid, t)
            if t - since >= self.lying_time and pid not in self._reported:
                self._reported.add(pid)
                out.append(SuspectedFall(pid, float(tr["x"]), float(tr["y"]), since))
        for pid in set(self._since) - seen:
            del self._since[pid]
            self._reported.discard(pid)
        return out
