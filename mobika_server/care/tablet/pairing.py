"""Pairing codes (six digits, short-lived, single-use, compared in constant time) and sliding-window rate limits."""

from __future__ import annotations

import hmac
import secrets
from collections import deque
from dataclasses import dataclass

from ...errors import MobikaError

CODE_DIGITS = 6


class RateLimited(MobikaError):
    """Too many pairing attempts (429); ``retry_after`` [s]."""

    def __init__(self, message: str, retry_after: float) -> None:
        super().__init__(message)
        self.retry_after = retry_after


class BadCode(MobikaError):
    """No open pairing code matches (403)."""


@dataclass
class Code:
    code: str
    label: str
    expires: float  # [s] on the robot's monotonic clock


class PairingCodes:
    """Open pairing codes; ``redeem`` checks a guess against every open code in constant time and spends a match."""

    def __init__(self, ttl: float, max_open: int) -> None:
        self.ttl, self.max_open = ttl, max_open
        self._codes: list[Code] = []

    def issue(self, label: str, t: float) -> Code:
        """A fresh random code valid for ``ttl`` seconds from ``t``; the oldest open code goes beyond ``max_open``."""
        self._expire(t)
        taken = {c.code for c in self._codes}
        while True:
            code = f"{secrets.randbelow(10**CODE_DIGITS):0{CODE_DIGITS}d}"
            if code not in taken:
                break
        entry = Code(code, label, t + self.ttl)
        self._codes = [*self._codes, entry][-self.max_open:]
        return entry

    def redeem(self, guess: str, t: float) -> Code | None:
        """The open code equal to ``guess`` (removed: a code works once), or None.

        Every open code is compared, all with ``hmac.compare_digest``, so the time taken does not tell a near guess.
        """
        self._expire(t)
        probe = guess.encode("ascii", "replace")
        match = None
        for entry in self._codes:
            if hmac.compare_digest(entry.code.encode("ascii"), probe):
                match = entry
        if match is not None:
            self._codes = [c for c in self._codes if c is not match]
        return match

    def open_count(self, t: float) -> int:
        self._expire(t)
        return len(self._codes)

    def _expire(self, t: float) -> None:
        self._codes = [c for c in self._codes if c.expires > t]


class SlidingWindow:
    """At most ``limit`` events per ``window`` seconds for each key (and for all keys together under ``total``)."""

    def __init__(self, limit: int, total: int, window: float, max_keys: int = 4096) -> None:
        self.limit, self.total, self.window, self.max_keys = limit, total, window, max_keys
        self._events: dict[str, deque[float]] = {}
        self._all: deque[float] = deque()

    def allow(self, key: str, t: float) -> float:
        """0 when an event for ``key`` at ``t`` is allowed (and counted); else the seconds until one will be."""
        self._drop(self._all, t)
        events = self._events.get(key)
        if events is not None:
            self._drop(events, t)
        if len(self._all) >= self.total:
            return self._all[0] + self.window - t
        if events is not None and len(events) >= self.limit:
            return events[0] + self.window - t
        if events is None:
            if len(self._events) >= self.max_keys:
                self._events = {k: v for k, v in self._events.items() if v and v[-1] > t - self.window}
            events = self._events.setdefault(key, deque())
        events.append(t)
        self._all.append(t)
        return 0.0

    def _drop(self, events: deque[float], t: float) -> None:
        while events and events[0] <= t - self.window:
            events.popleft()
