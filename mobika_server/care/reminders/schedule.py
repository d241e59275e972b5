"""A reminder's schedule: a local start in an IANA zone and an optional RFC 5545 RRULE, expanded in that zone."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from math import gcd
from zoneinfo import ZoneInfo, ZoneInfoNotFoundError

from dateutil.rrule import rrule, rrulestr

from ...errors import InvalidRequest

FORBIDDEN_FREQ = ("SECONDLY", "MINUTELY")  # a care reminder recurs hourly at most: nobody is asked every minute


@dataclass(frozen=True)
class Recurrence:
    """Occurrences of a schedule as UTC instants [UNIX s].

    The rule runs on the resident's wall clock (dateutil's rrule with an aware ``start`` keeps 08:00 at 08:00 in
    the zone, whatever the UTC offset that day). A local time inside a spring-forward gap is read with the offset
    before the gap (02:30 becomes 03:30 summer time) and an ambiguous one as its first instance, as RFC 5545
    §3.3.5 says, so no dose is skipped or doubled across a change.
    """

    start: datetime
    rule: rrule | None
    period_days: int | None = None  # whole days after which the rule repeats itself exactly (None: unknown)

    def iter_after(self, t: float) -> Iterator[float]:
        """Occurrences strictly after UNIX time ``t`` [s], in order."""
        after = datetime.fromtimestamp(t, UTC).astimezone(self.start.tzinfo)
        if self.rule is None:
            if self.start > after:
                yield self.start.timestamp()
            return
        for dt in self._rebased(after).xafter(after, inc=False):
            yield dt.timestamp()

    def _rebased(self, after: datetime) -> rrule:
        """The rule with its start moved forward by whole periods to just before ``after``.

        dateutil walks a rule from its start, so a daily reminder set up years ago would cost a thousand steps
        to find tomorrow's dose. A rule without COUNT or BYSETPOS repeats itself after ``period_days`` of wall
        time (INTERVAL days, INTERVAL weeks, or the whole days an hourly INTERVAL fits into), so starting it a
        multiple of that later, at the same wall-clock time, yields the same occurrences from there on.
        """
        if self.period_days is None:
            return self.rule
        days = (after.date() - self.start.date()).days - 1
        shift = days // self.period_days * self.period_days
        if shift <= 0:
            return self.rule
        return self.rule.replace(dtstart=self.start + timedelta(days=shift))

    def between(self, t0: float, t1: float) -> list[float]:
        """Occurrences in (t0, t1] [UNIX s]."""
        out = []
        for t in self.iter_after(t0):
            if t > t1:
                break
            out.append(t)
        return out


def zone(name: str, field: str = "schedule.timezone") -> ZoneInfo:
    try:
        return ZoneInfo(name)
    except (ZoneInfoNotFoundError, ValueError) as err:
        raise InvalidRequest(field, f"unknown IANA time zone {name!r}") from err


def parse_schedule(start: str, timezone: str, rule: str | None) -> Recurrence:
    """Validate a schedule; InvalidRequest (422) names ``schedule.start``, ``schedule.timezone`` or ``schedule.rrule``."""
    tz = zone(timezone)
    try:
        local = datetime.fromisoformat(start)
    except ValueError as err:
        raise InvalidRequest("schedule.start", f"not an ISO 8601 local date-time: {start!r}") from err
    if local.tzinfo is not None:
        raise InvalidRequest("schedule.start", "give the local time without an offset; the zone is schedule.timezone")
    begin = local.replace(tzinfo=tz, fold=0)
    if not rule:
        return Recurrence(begin, None)
    text = rule.strip()
    text = text[len("RRULE:"):] if text.upper().startswith("RRULE:") else text
    if "\n" in text or "DTSTART" in text.upper():
        raise InvalidRequest("schedule.rrule", "give one RRULE value; the start is schedule.start")
    parts = dict(p.split("=", 1) for p in text.upper().split(";") if "=" in p)
    if parts.get("FREQ") in FORBIDDEN_FREQ:
        raise InvalidRequest("schedule.rrule", f"FREQ={parts['FREQ']} is not allowed (hourly at most often)")
    try:
        parsed = rrulestr(text, dtstart=begin)
    except (ValueError, TypeError, KeyError, IndexError) as err:
        raise InvalidRequest("schedule.rrule", f"not a valid RFC 5545 RRULE {rule!r}: {err}") from err
    if not isinstance(parsed, rrule):
        raise InvalidRequest("schedule.rrule", f"not a single RRULE: {rule!r}")
    return Recurrence(begin, parsed, _period_days(parts))


def _period_days(parts: dict[str, str]) -> int | None:
    """Days after which a rule repeats exactly in wall time, for the simple frequencies; None otherwise."""
    if "COUNT" in parts or "BYSETPOS" in parts:
        return None
    interval = int(parts.get("INTERVAL", "1"))
    freq = parts.get("FREQ")
    if freq == "DAILY":
        return interval
    if freq == "WEEKLY":
        return 7 * interval
    if freq == "HOURLY" and "BYDAY" not in parts and "BYMONTHDAY" not in parts:
        return interval // gcd(24, interval)
    return None
