"""The control lease (pure): one driver at a time, by rank: staff > the emergency flow > guest calls > apps. A higher
rank takes it from a lower one, never the reverse; an app's lease lapses when the app stops renewing it."""

from __future__ import annotations

from dataclasses import dataclass

RANK = {"app": 0, "guest": 1, "emergency": 2, "staff": 3}


@dataclass(frozen=True)
class Lease:
    call_id: str  # the call holding it, or "app:<id>" for an app
    holder: str  # staff | emergency | guest | app
    since: float
    expires: float | None = None  # [s] robot time an app's lease lapses unless renewed (None: until released)


class ControlLease:
    """Who may drive now. ``acquire`` grants, keeps or refuses; ``release`` ends a call's or an app's lease."""

    def __init__(self) -> None:
        self._lease: Lease | None = None
        self.now = 0.0  # [s] the time of the last acquire: a lapsed app lease reads as none from then on

    @property
    def lease(self) -> Lease | None:
        held = self._lease
        return None if held is None or (held.expires is not None and self.now > held.expires) else held

    @lease.setter
    def lease(self, value: Lease | None) -> None:
        self._lease = value

    def acquire(self, call_id: str, holder: str, t: float, ttl: float | None = None) -> tuple[bool, Lease | None]:
        """(granted, the lease taken from another holder, if any); ``ttl`` [s]: lapses unless acquired again."""
        self.now = max(self.now, t)
        held = self.lease
        expires = None if ttl is None else t + ttl
        if held is not None and held.call_id == call_id:
            self._lease = Lease(call_id, holder, held.since, expires)
            return True, None
        if held is None or RANK[holder] > RANK[held.holder]:
            self._lease = Lease(call_id, holder, t, expires)
            return True, held
        return False, None

    def held_by(self, t: float) -> Lease | None:
        """The lease at robot time ``t`` (an app's lapsed lease counts as none)."""
        self.now = max(self.now, t)
        return self.lease

    def release(self, call_id: str) -> bool:
        if self._lease is not None and self._lease.call_id == call_id:
            self._lease = None
            return True
        return False

    def drop_rank(self, holder: str) -> Lease | None:
        """Take the lease away from ``holder`` (staff driving by hand take it from an app); the lease dropped."""
        held = self._lease
        if held is not None and held.holder == holder:
            self._lease = None
            return held
        return None

    def view(self) -> dict[str, object] | None:
        lease = self.lease
        return None if lease is None else {"call": lease.call_id, "holder": lease.holder, "since": lease.since}
