"""Lazy recurrence: reminders whose next due time comes within the horizon are expanded into stored occurrences.

Nothing per reminder is held in memory: each reminder's first occurrence not stored yet (``next_due``) is a column
of its row, so start-up reads no rule and keeps no dateutil iterator. A batch of the reminders due soonest is read,
each rule parsed (a small cache: many reminders share a schedule), its occurrences up to the horizon stored and its
cursor and next due time moved, in one transaction in the store's thread.
"""

from __future__ import annotations

import functools
import json
import logging
import math
import sqlite3

from ...errors import InvalidRequest
from .schedule import Compact, Recurrence, compact, expanded, parse_schedule
from .store import Occurrence, insert_occurrence

log = logging.getLogger(__name__)


def stored_rule(start: str, timezone: str, rule: str | None) -> Recurrence:
    """A stored reminder's schedule (validated when it was stored, so not searched for a first occurrence again)."""
    return expanded(_parsed(start, timezone, rule))


@functools.lru_cache(maxsize=2048)
def _parsed(start: str, timezone: str, rule: str | None) -> Compact:
    """The parsed schedules, kept compact (see ``compact``): many reminders share one."""
    return compact(parse_schedule(start, timezone, rule, check=False))


def occurrences(rec: Recurrence, cursor: float, until: float) -> tuple[list[float], float]:
    """The instants in (cursor, until] [UNIX s] and the first one after ``until`` (+inf when the rule has ended)."""
    out = []
    for t in rec.iter_after(cursor):
        if t > until:
            return out, t
        out.append(t)
    return out, math.inf


def expand_due(
    c: sqlite3.Connection, until: float, limit: int, zones: dict[str, str], at: float, only: str | None = None
) -> tuple[list[Occurrence], int]:
    """Store the occurrences up to ``until`` of at most ``limit`` reminders due by then (soonest first; those whose
    next due time is not known yet before them), or of reminder ``only``; returns the new occurrences and how many
    reminders were read."""
    which, args = ("id = ?", (only,)) if only is not None else ("1", ())
    rows = c.execute(
        f"SELECT id, resident_id, body, cursor FROM reminders WHERE deleted_at IS NULL AND {which}"
        " AND (next_due IS NULL OR next_due <= ?) ORDER BY next_due LIMIT ?",
        (*args, until, limit),
    ).fetchall()
    out = []
    with c:
        for rid, resident, text, cursor in rows:
            body = json.loads(text)
            schedule = body["schedule"]
            zone = schedule.get("timezone") or zones.get(resident, "UTC")
            try:
                rec = stored_rule(schedule["start"], zone, schedule.get("rrule"))
            except InvalidRequest as err:  # e.g. a zone this system no longer knows: the reminder stays, unscheduled
                log.error("reminder %s cannot be scheduled: %s", rid, err)
                c.execute("UPDATE reminders SET next_due = ? WHERE id = ?", (math.inf, rid))
                continue
            instants, nxt = occurrences(rec, cursor, until)
            for due in instants:
                occ = insert_occurrence(c, rid, resident, body["kind"], body["title"], due, at)
                if occ is not None:
                    out.append(occ)
            c.execute(
                "UPDATE reminders SET cursor = MAX(cursor, ?), next_due = ? WHERE id = ?",
                (instants[-1] if instants else cursor, nxt, rid),
            )
    return out, len(rows)
