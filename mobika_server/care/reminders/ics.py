"""Calendar import: VEVENTs of an .ics file as reminders (icalendar; recurrences expanded by recurring-ical-events)."""

from __future__ import annotations

from datetime import date, datetime, timedelta
from typing import Any
from zoneinfo import ZoneInfo

from pydantic import ValidationError

from ...errors import InvalidRequest
from .model import ReminderBody

MAX_EVENTS = 500


def _local(value: Any, tz: ZoneInfo) -> datetime:
    """A DTSTART as a wall-clock time in the resident's zone (floating times are taken as theirs)."""
    if isinstance(value, datetime):
        return value.astimezone(tz).replace(tzinfo=None) if value.tzinfo else value
    if isinstance(value, date):
        return datetime(value.year, value.month, value.day, 9, 0)  # an all-day event: remind at 09:00
    raise InvalidRequest("calendar", f"DTSTART {value!r} is not a date or date-time")


def parse_calendar(data: bytes, resident_id: str, kind: str, tz: ZoneInfo, now: datetime, days: float,
                   lead: float) -> list[ReminderBody]:
    """Reminders for the calendar's events from ``now`` over ``days``, each ``lead`` [s] before the event.

    With the optional ``ics`` extra (recurring-ical-events, LGPL) every instance of a recurring event is
    expanded with its exceptions (EXDATE, RDATE, moved instances) into a one-off reminder; without it, an
    event's RRULE is carried over as is and a series with exceptions is refused (422) rather than imported wrong.
    """
    import icalendar

    try:
        cal = icalendar.Calendar.from_ical(data.decode("utf-8"))
    except (ValueError, UnicodeDecodeError, IndexError, KeyError) as err:
        raise InvalidRequest("calendar", f"not an iCalendar (RFC 5545) file: {err}") from err
    try:
        import recurring_ical_events
    except ImportError:
        return _plain(cal, resident_id, kind, tz, lead)
    end = now + timedelta(days=days)
    try:
        events = recurring_ical_events.of(cal).between(now.astimezone(tz), end.astimezone(tz))
    except (ValueError, TypeError) as err:
        raise InvalidRequest("calendar", f"cannot expand the calendar's recurrences: {err}") from err
    out = [_body(ev, resident_id, kind, tz, lead, None) for ev in events[:MAX_EVENTS + 1]]
    return _checked(out)


def _plain(cal: Any, resident_id: str, kind: str, tz: ZoneInfo, lead: float) -> list[ReminderBody]:
    out = []
    for ev in cal.walk("VEVENT"):
        if any(k in ev for k in ("EXDATE", "RDATE", "RECURRENCE-ID")):
            raise InvalidRequest("calendar", f"event {ev.get('SUMMARY', '')!r} has exceptions: install the 'ics' extra")
        rule = ev.get("RRULE")
        out.append(_body(ev, resident_id, kind, tz, lead, rule.to_ical().decode() if rule is not None else None))
    return _checked(out)


def _checked(out: list[ReminderBody]) -> list[ReminderBody]:
    if len(out) > MAX_EVENTS:
        raise InvalidRequest("calendar", f"more than {MAX_EVENTS} events in the period")
    return out


def _body(ev: Any, resident_id: str, kind: str, tz: ZoneInfo, lead: float, rule: str | None) -> ReminderBody:
    if "DTSTART" not in ev:
        raise InvalidRequest("calendar", f"event {ev.get('SUMMARY', '')!r} has no DTSTART")
    start = _local(ev["DTSTART"].dt, tz) - timedelta(seconds=lead)
    title = str(ev.get("SUMMARY", "") or "Appointment")[:120]
    text = str(ev.get("DESCRIPTION", "") or "")[:2000]
    where = str(ev.get("LOCATION", "") or "")
    if where:
        text = (text + "\n" if text else "") + where
    try:
        return ReminderBody.model_validate({
            "resident_id": resident_id, "kind": kind, "title": title, "text": text[:2000],
            "schedule": {"start": start.strftime("%Y-%m-%dT%H:%M"), "timezone": tz.key, "rrule": rule},
        })
    except ValidationError as err:
        raise InvalidRequest("calendar", f"event {title!r}: {err.errors()[0]['msg']}") from err
