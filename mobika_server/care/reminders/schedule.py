"""A reminder's schedule: a local start in an IANA zone and an optional RFC 5545 RRULE, expanded in that zone."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from math import gcd
from typing import Any
from zoneinfo import ZoneInfo, ZoneInfoNotFoundError

from dateutil.rrule import MONTHLY, rrule, rrulestr

from ...errors import InvalidRequest

FORBIDDEN_FREQ = ("SECONDLY", "MINUTELY")  # a care reminder recurs hourly at most: nobody is asked every minute
FIRES_WITHIN = timedelta(days=5 * 366 + 1)  # a rule with no occurrence this long after its start is refused
DATE_ONLY = 10  # len("2026-12-24")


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


Compact = tuple[datetime, tuple[tuple[str, Any], ...] | None, int | None]


def compact(rec: Recurrence) -> Compact:
    """``rec`` as a tuple of immutable values (the rule as the arguments ``rrule.replace`` gives it, its weekdays as
    numbers where dateutil reads them so): the garbage collector untracks such a tuple, so a cache of thousands of
    them adds nothing to a full collection, where as many live rules (with their sets and weekdays) took half
    its time. :func:`expanded` makes the same rule of it again."""
    if rec.rule is None:
        return rec.start, None, rec.period_days
    r = rec.rule
    args = {"interval": r._interval, "count": r._count, "dtstart": r._dtstart, "freq": r._freq, "until": r._until,
            "wkst": r._wkst, "cache": r._cache is not None, **r._original_rule}
    if "byweekday" in args:  # a weekday without n, or any in a rule more frequent than monthly, counts as its number
        args["byweekday"] = tuple(w.weekday if not w.n or r._freq > MONTHLY else w for w in args["byweekday"])
    return rec.start, tuple(sorted(args.items())), rec.period_days


def expanded(c: Compact) -> Recurrence:
    """The Recurrence that :func:`compact` made ``c`` of."""
    start, args, period_days = c
    return Recurrence(start, None if args is None else rrule(**dict(args)), period_days)


def zone(name: str, field: str = "schedule.timezone") -> ZoneInfo:
    try:
        return ZoneInfo(name)
    except (ZoneInfoNotFoundError, ValueError) as err:
        raise InvalidRequest(field, f"unknown IANA time zone {name!r}") from err


def parse_schedule(start: str, timezone: str, rule: str | None, check: bool = True) -> Recurrence:
    """Validate a schedule; InvalidRequest (422) names ``schedule.start``, ``schedule.timezone`` or ``schedule.rrule``.
    ``check``: refuse a rule that never fires (False for one stored after that check)."""
    tz = zone(timezone)
    try:
        local = datetime.fromisoformat(start)
    except ValueError as err:
        raise InvalidRequest("schedule.start", f"not an ISO 8601 local date-time: {start!r}") from err
    if len(start.strip()) <= DATE_ONLY:
        raise InvalidRequest("schedule.start", f"{start!r} is a date without a time: give the time too ({start}T08:00)")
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
    if check:
        _fires(parsed, parts, begin, rule)
    return Recurrence(begin, parsed, _period_days(parts))


MONTH_DAYS = (31, 29, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31)  # the most days each month can have


def _impossible_days(parts: dict[str, str]) -> bool:
    """BYMONTHDAY that no month of BYMONTH has (30 February): dateutil would search until the year 9999 for it."""
    if "BYMONTHDAY" not in parts:
        return False
    try:
        days = [int(d) for d in parts["BYMONTHDAY"].split(",")]
        months = [int(m) for m in parts["BYMONTH"].split(",")] if "BYMONTH" in parts else list(range(1, 13))
    except ValueError:
        return False  # dateutil has refused it already
    return not any(1 <= m <= 12 and abs(d) <= MONTH_DAYS[m - 1] for m in months for d in days)


def _fires(parsed: rrule, parts: dict[str, str], begin: datetime, rule: str) -> None:
    """InvalidRequest unless the rule has an occurrence within FIRES_WITHIN of its start: COUNT=0, an UNTIL before
    the start, or 30 February never fire (those are found without expanding the rule)."""
    never = parsed._count == 0 or (parsed._until is not None and parsed._until < begin) or _impossible_days(parts)
    if not never:
        never = next(iter(parsed.replace(until=begin + FIRES_WITHIN, count=None)), None) is None
    if never:
        raise InvalidRequest("schedule.rrule", f"{rule!r} never fires: it has no occurrence within 5 years of "
                             f"{begin:%Y-%m-%d %H:%M} (its start)")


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


PREVIEW_MAX = 500  # occurrences listed at most by a preview


def preview(rec: Recurrence, t0: float, days: int) -> list[dict[str, str]]:
    """The occurrences over ``days`` days from ``t0`` (now), or from the start of a schedule that begins later, as
    the scheduler makes them: each in UTC and on the resident's wall clock with its offset (a DST change shows as
    +01:00 → +02:00 at the same local time)."""
    t0 = max(t0, rec.start.timestamp() - 0.001)  # iter_after is strictly after: the start itself counts
    end = (datetime.fromtimestamp(t0, UTC).astimezone(rec.start.tzinfo) + timedelta(days=days)).timestamp()  # wall days
    out = []
    for t in rec.iter_after(t0):
        if t > end or len(out) >= PREVIEW_MAX:
            break
        local = datetime.fromtimestamp(t, UTC).astimezone(rec.start.tzinfo)
        out.append({"due": datetime.fromtimestamp(t, UTC).isoformat().replace("+00:00", "Z"),
                    "local": local.isoformat(timespec="minutes")})
    return out
