"""Cuts a stream of lidar samples into complete revolutions, at a start flag or where the angle wraps (pure)."""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import numpy as np

WRAP_MARGIN = 8  # [samples] a wrap this close to a turn's first or last sample belongs to its start flag
LONG_TURN = 1.6  # a turn with this many times the samples or duration of the last one lost turns in between


@dataclass(frozen=True, slots=True)
class Revolution:
    """One full turn: robot time of its first sample [s], duration [s], samples (clockwise angle [deg], range [m])."""

    stamp: float
    duration: float
    angles_cw_deg: np.ndarray
    ranges_m: np.ndarray


def _wraps(a: np.ndarray) -> np.ndarray:
    """Indices i where the angle drops by more than 180 deg from sample i - 1 (a new turn begins at i)."""
    return np.flatnonzero(a[1:] < a[:-1] - 180.0) + 1


class RevolutionAssembler:
    """Collects samples fed with their arrival time; emits each revolution once the next one begins.

    Sample i of a chunk of n that arrived at t was measured at t - (n - 1 - i) * ``sample_period`` [s].

    A revolution begins at a sample whose start flag is set (RPLIDAR ``S``), or, without flags, at a sample whose
    angle is more than 180 deg below the previous one (LD06). Samples before the first boundary are a partial
    turn and dropped. Turns are counted, never silently merged:

    - ``missed_starts``: a flagged turn whose angle wrapped inside it lost its start flag; it is split at the wrap.
    - ``lost_turns``: turns never published: a turn that grew beyond ``max_samples``, and the turns swallowed by
      a revolution with ``LONG_TURN`` times the samples (a merge) or the duration (an outage) of the previous one;
      such a revolution is dropped too, being no single turn.
    """

    def __init__(self, sample_period: float = 0.0, max_samples: int = 20000) -> None:
        self.sample_period, self.max_samples = sample_period, max_samples
        self._angles: list[np.ndarray] = []
        self._ranges: list[np.ndarray] = []
        self._count = 0
        self._t_start: float | None = None
        self._last_angle: float | None = None
        self._typical: tuple[int, float] | None = None  # (samples, duration [s]) of the last turn
        self.overflows = 0
        self.missed_starts = 0
        self.lost_turns = 0

    def reset(self) -> None:
        """Drop the turn in progress (the stream was interrupted)."""
        self._angles, self._ranges, self._count = [], [], 0
        self._t_start, self._last_angle = None, None

    def feed(
        self, t: float, angles_cw_deg: np.ndarray, ranges_m: np.ndarray, starts: np.ndarray | None = None
    ) -> list[Revolution]:
        if len(angles_cw_deg) == 0:
            return []
        a = np.asarray(angles_cw_deg, dtype=np.float64)
        r = np.asarray(ranges_m, dtype=np.float64)
        if starts is not None:
            cuts = np.flatnonzero(starts)
        else:
            prev = np.concatenate(([a[0] if self._last_angle is None else self._last_angle], a[:-1]))
            cuts = np.flatnonzero(a < prev - 180.0)
        self._last_angle = float(a[-1])
        out: list[Revolution] = []
        lo, n = 0, len(a)
        for c in cuts:
            t_cut = t - (n - 1 - int(c)) * self.sample_period
            self._append(a[lo:c], r[lo:c])
            if self._t_start is not None and self._count:
                out += self._finish(t_cut, flagged=starts is not None)
            self._angles, self._ranges, self._count = [], [], 0
            self._t_start = t_cut
            lo = int(c)
        self._append(a[lo:], r[lo:])
        if self._count > self.max_samples:
            self.overflows += 1
            self.lost_turns += 1
            self._angles, self._ranges, self._count, self._t_start = [], [], 0, None
        return out

    def _append(self, a: np.ndarray, r: np.ndarray) -> None:
        if self._t_start is not None and len(a):
            self._angles.append(a)
            self._ranges.append(r)
            self._count += len(a)

    def _finish(self, t_end: float, flagged: bool) -> list[Revolution]:
        t0 = self._t_start if self._t_start is not None else t_end
        a, r = np.concatenate(self._angles), np.concatenate(self._ranges)
        bounds = [0, len(a)]
        if flagged:
            inner = [int(i) for i in _wraps(a) if WRAP_MARGIN <= i <= len(a) - WRAP_MARGIN]
            self.missed_starts += len(inner)
            bounds = [0, *inner, len(a)]
        per_sample = (t_end - t0) / len(a)
        out = []
        for lo, hi in pairwise(bounds):
            rev = Revolution(t0 + lo * per_sample, (hi - lo) * per_sample, a[lo:hi], r[lo:hi])
            if self._regular(hi - lo, rev.duration):
                out.append(rev)
        return out

    def _regular(self, samples: int, duration: float) -> bool:
        """False, and the turns it swallowed counted, for a revolution with LONG_TURN times the samples (a merge)
        or the duration (bytes lost in between) of the previous one: it is no single turn."""
        typical, self._typical = self._typical, (samples, duration)
        if typical is None:
            return True
        n0, d0 = typical
        ratio = max(samples / n0, duration / d0 if d0 > 0 else 0.0)
        if ratio >= LONG_TURN:
            self.lost_turns += max(1, round(ratio) - 1)
            return False
        return True
