"""The reminders table read on demand: one reminder, a resident's, by import key, and those due for expansion."""

from __future__ import annotations

import json
import sqlite3
from typing import Any

from .store import iso

COLUMNS = "id, body, cursor, created_at, updated_at, source, changed_by, next_due"
# the next occurrence after ``now`` of a reminder: its first stored one not canceled, else its first not stored yet
NEXT = (
    "COALESCE((SELECT MIN(o.due) FROM occurrences o WHERE o.reminder_id = reminders.id AND o.due > ? "
    "AND o.state != 'canceled'), next_due)"
)


def record(row: tuple[Any, ...], zones: dict[str, str]) -> dict[str, Any]:
    """A stored row as the API shows a reminder; the schedule's zone is its own, else its resident's (else UTC)."""
    rid, body, _, created, updated, source, by, _ = row[:8]
    data = json.loads(body)
    data["schedule"]["timezone"] = data["schedule"].get("timezone") or zones.get(data["resident_id"], "UTC")
    return {"id": rid, **data, "source": source, "created_at": created, "updated_at": updated, "changed_by": by}


def get(c: sqlite3.Connection, rid: str, zones: dict[str, str], now: float) -> dict[str, Any] | None:
    row = c.execute(f"SELECT {COLUMNS}, {NEXT} FROM reminders WHERE id = ? AND deleted_at IS NULL", (now, rid))
    found = row.fetchone()
    return None if found is None else {**record(found, zones), "next_due": iso(found[8])}


def many(c: sqlite3.Connection, rids: list[str], zones: dict[str, str]) -> dict[str, dict[str, Any]]:
    """The reminders of ``rids`` that are not deleted, by id (the occurrences being acted on need theirs), without
    their schedule: dicts of plain values, which the garbage collector does not track (a first start holds thousands,
    each scanned by every full collection with its nested schedule)."""
    out = {}
    for i in range(0, len(rids), 500):
        chunk = rids[i:i + 500]
        marks = ",".join("?" * len(chunk))
        for row in c.execute(f"SELECT {COLUMNS} FROM reminders WHERE deleted_at IS NULL AND id IN ({marks})", chunk):
            out[row[0]] = {k: v for k, v in record(row, zones).items() if k != "schedule"}
    return out


def listed(c: sqlite3.Connection, resident: str | None, zones: dict[str, str], now: float) -> list[dict[str, Any]]:
    """Every reminder (of ``resident``) in the order they were created, each with its next due time after
    ``now``."""
    where, args = "deleted_at IS NULL", [now]
    if resident is not None:
        where, args = where + " AND resident_id = ?", [now, resident]
    rows = c.execute(f"SELECT {COLUMNS}, {NEXT} FROM reminders WHERE {where} ORDER BY rowid", args)
    return [{**record(r, zones), "next_due": iso(r[8])} for r in rows.fetchall()]


def of_resident(c: sqlite3.Connection, resident: str) -> list[str]:
    rows = c.execute("SELECT id FROM reminders WHERE resident_id = ? AND deleted_at IS NULL ORDER BY id", (resident,))
    return [r[0] for r in rows.fetchall()]


def by_source(c: sqlite3.Connection, source: str) -> str | None:
    row = c.execute("SELECT id FROM reminders WHERE source = ? AND deleted_at IS NULL", (source,)).fetchone()
    return None if row is None else row[0]


def count(c: sqlite3.Connection) -> int:
    return c.execute("SELECT COUNT(*) FROM reminders WHERE deleted_at IS NULL").fetchone()[0]


def update(
    c: sqlite3.Connection, rid: str, resident: str, body: str, cursor: float, now: str, by: str
) -> None:
    """A changed body: expanded afresh from ``cursor`` (its next due time to be worked out)."""
    with c:
        c.execute(
            "UPDATE reminders SET body = ?, resident_id = ?, cursor = ?, next_due = NULL, updated_at = ?,"
            " changed_by = ? WHERE id = ?",
            (body, resident, cursor, now, by, rid),
        )


def delete(c: sqlite3.Connection, rid: str, now: str, by: str) -> str | None:
    """Mark deleted (the row stays: its occurrences' history); returns its import key."""
    with c:
        row = c.execute("SELECT source FROM reminders WHERE id = ?", (rid,)).fetchone()
        c.execute("UPDATE reminders SET deleted_at = ?, changed_by = ? WHERE id = ?", (now, by, rid))
    return None if row is None else row[0]


def first_due(c: sqlite3.Connection) -> float | None:
    """The earliest next due time of any reminder, or None; NULL (not worked out yet) counts as due now."""
    if c.execute("SELECT 1 FROM reminders WHERE deleted_at IS NULL AND next_due IS NULL LIMIT 1").fetchone():
        return -1.0
    return c.execute("SELECT MIN(next_due) FROM reminders WHERE deleted_at IS NULL").fetchone()[0]
