"""The escalation ladder as a pure schedule: which steps of an alert are due at time t, none of them twice."""

from __future__ import annotations

import itertools
from dataclasses import dataclass


@dataclass(frozen=True)
class StepDue:
    """The n-th step sent for an alert: ladder step ``step`` (its ``repeat``-th repetition) due at ``due`` [s]."""

    n: int
    step: int
    repeat: int
    due: float


class Ladder:
    """Steps at ``created + after[i]``; then the last step repeats every ``interval`` [s], ``repeat_max`` times.

    Steps are numbered n = 0, 1, 2, ... in the order they are sent; ``n < len(after)`` is ladder step n, later ones
    are repetitions of the last step. Knowing how many steps an alert has sent is all it takes to resume it.
    """

    def __init__(self, after: list[float], interval: float, repeat_max: int) -> None:
        if not after or any(b <= a for a, b in itertools.pairwise(after)):
            raise ValueError("ladder delays must be given and strictly increase")
        if interval <= 0:
            raise ValueError("repeat interval must be positive")
        self.after, self.interval, self.repeat_max = list(after), interval, repeat_max

    def at(self, created: float, n: int) -> StepDue | None:
        """Step n of an alert raised at ``created`` [s], or None past the last repetition."""
        last = len(self.after) - 1
        if n <= last:
            return StepDue(n, n, 0, created + self.after[n])
        repeat = n - last
        if repeat > self.repeat_max:
            return None
        return StepDue(n, last, repeat, created + self.after[last] + repeat * self.interval)

    def due(self, created: float, sent: int, t: float) -> list[StepDue]:
        """Steps to send at ``t`` [s] after ``sent`` were sent: every ladder step due by then, in order, and of the
        repetitions due by then (after a downtime) only the latest, so a restart never floods the targets."""
        out: list[StepDue] = []
        n = sent
        while (s := self.at(created, n)) is not None and s.due <= t:
            if s.repeat and out and out[-1].repeat:
                out[-1] = s
            else:
                out.append(s)
            n += 1
        return out

    def next_due(self, created: float, sent: int) -> float | None:
        """When the next step falls due [s], or None when the ladder has run out."""
        s = self.at(created, sent)
        return None if s is None else s.due
