"""Next-due occurrences of many reminders: one lazy iterator per reminder and a heap of their next instants."""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Iterator

from .schedule import Recurrence


class ReminderScheduler:
    """Pure and time-explicit: ``pop_until(t)`` returns every occurrence due at or before ``t`` [UNIX s].

    Each reminder contributes its next occurrence to a binary heap; popping one pushes that reminder's next,
    so finding what is due costs O(log n) per occurrence instead of a scan of every reminder. Removing or
    replacing a reminder leaves its heap entry behind, skipped when it surfaces (a generation number tells).
    """

    def __init__(self) -> None:
        self._heap: list[tuple[float, int, str]] = []
        self._iters: dict[str, tuple[int, Iterator[float]]] = {}
        self._gen = itertools.count()

    def __len__(self) -> int:
        return len(self._iters)

    def set(self, reminder_id: str, recurrence: Recurrence, after: float) -> None:
        """(Re)schedule a reminder: its occurrences strictly after ``after`` [UNIX s] will be due."""
        gen = next(self._gen)
        it = recurrence.iter_after(after)
        self._iters[reminder_id] = (gen, it)
        self._push(reminder_id, gen, it)

    def remove(self, reminder_id: str) -> None:
        self._iters.pop(reminder_id, None)

    def _push(self, reminder_id: str, gen: int, it: Iterator[float]) -> None:
        nxt = next(it, None)
        if nxt is None:
            self._iters.pop(reminder_id, None)
            return
        heapq.heappush(self._heap, (nxt, gen, reminder_id))

    def _clean(self) -> None:
        heap = self._heap
        while heap:
            _, gen, rid = heap[0]
            cur = self._iters.get(rid)
            if cur is not None and cur[0] == gen:
                return
            heapq.heappop(heap)

    def next_due(self) -> tuple[float, str] | None:
        """The earliest pending occurrence (instant [UNIX s], reminder id), or None."""
        self._clean()
        if not self._heap:
            return None
        t, _, rid = self._heap[0]
        return t, rid

    def pop_until(self, t: float) -> list[tuple[str, float]]:
        """Every occurrence at or before ``t`` [UNIX s] as (reminder id, instant), in time order."""
        out: list[tuple[str, float]] = []
        while True:
            self._clean()
            if not self._heap or self._heap[0][0] > t:
                return out
            due, gen, rid = heapq.heappop(self._heap)
            out.append((rid, due))
            self._push(rid, gen, self._iters[rid][1])
