"""A dose staff gave by hand (pure): when it was given, whether it may be recorded, and the words for its history."""

from __future__ import annotations

from datetime import datetime, time
from zoneinfo import ZoneInfo

from ...errors import Conflict, InvalidRequest
from ...wording.say import At, Say, Scene, in_every_language, say

EARLIEST = 86400.0  # [s] a time given more than a day before the dose was due is a slip of the keyboard


def given_at(value: str | None, zone: str, now: float, due: float) -> float:
    """UNIX time [s] of ``value``: "08:40" (today on the resident's wall clock in ``zone``), a local date-time
    "2026-12-24T08:40", or ISO 8601 with an offset; None is ``now``. Never in the future, nor more than a day
    before ``due`` (InvalidRequest naming ``at``)."""
    if value is None:
        return now
    tz = ZoneInfo(zone)
    try:
        if len(value) <= 5 and ":" in value:
            local = datetime.combine(datetime.fromtimestamp(now, tz).date(), time.fromisoformat(value))
        else:
            local = datetime.fromisoformat(value.replace("Z", "+00:00"))
    except ValueError as err:
        raise InvalidRequest("at", f"not a time: {value!r} (give hh:mm, 2026-12-24T08:40 or ISO 8601)") from err
    t = (local if local.tzinfo is not None else local.replace(tzinfo=tz)).timestamp()
    if t > now:
        when = datetime.fromtimestamp(now, tz).strftime("%H:%M")
        raise InvalidRequest("at", f"{value} is in the future (it is {when} now in {zone}): give the time it was given")
    if t < due - EARLIEST:
        day = datetime.fromtimestamp(due, tz).strftime("%Y-%m-%d %H:%M")
        raise InvalidRequest("at", f"{value} is more than a day before the dose was due ({day} in {zone})")
    return t


def check_due(oid: int, due: float, now: float, zone: str) -> None:
    """Only a dose that is due may be recorded as given: a future one is a Conflict (409) that says so."""
    if due > now:
        local = datetime.fromtimestamp(due, ZoneInfo(zone)).strftime("%H:%M on %Y-%m-%d")
        raise Conflict(f"occurrence {oid} is not due until {local} ({zone}): a dose is recorded as given once due")


def given_words(by: str, at: float, due: float, zone: str) -> Say:
    """"given by Schwester Maria at 08:40" (with the date when it was given on another day than it was due)."""
    tz = ZoneInfo(zone)
    other_day = datetime.fromtimestamp(at, tz).date() != datetime.fromtimestamp(due, tz).date()
    return say("rem.given_day" if other_day else "rem.given", by=by, at=At(at, day=other_day))


def given_detail(by: str, at: float, zone: str) -> str:
    """The engineers' history line: "given by Schwester Maria at 08:40 on 2026-12-24 (Europe/Berlin)"."""
    return f"given by {by} at {datetime.fromtimestamp(at, ZoneInfo(zone)):%H:%M on %Y-%m-%d} ({zone})"



def record_given(
    oid: int, due: float, value: str | None, now: float, by: str, zone: str
) -> tuple[float, str, dict[str, str]]:
    """(when it was given, the engineers' history line, the line's words in every language) for staff member ``by``
    giving occurrence ``oid`` at ``value``; Conflict before it is due, InvalidRequest naming ``at``."""
    check_due(oid, due, now, zone)
    t = given_at(value, zone, now, due)
    return t, given_detail(by, t, zone), in_every_language(given_words(by, t, due, zone), Scene(zone))
