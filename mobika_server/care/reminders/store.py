"""The reminders' tables and their queries (each function runs in the store's thread with its connection)."""

from __future__ import annotations

import json
import math
import sqlite3
import time
from dataclasses import dataclass, field
from typing import Any

from .model import State

MIGRATIONS = (
    """
    CREATE TABLE reminders (
        id TEXT PRIMARY KEY,
        resident_id TEXT NOT NULL,
        body TEXT NOT NULL,
        cursor REAL NOT NULL,
        created_at TEXT NOT NULL,
        updated_at TEXT NOT NULL,
        deleted_at TEXT
    );
    CREATE TABLE occurrences (
        id INTEGER PRIMARY KEY,
        reminder_id TEXT NOT NULL,
        resident_id TEXT NOT NULL,
        kind TEXT NOT NULL,
        title TEXT NOT NULL,
        due REAL NOT NULL,
        state TEXT NOT NULL,
        next_at REAL NOT NULL,
        attempts INTEGER NOT NULL DEFAULT 0,
        asks INTEGER NOT NULL DEFAULT 0,
        alert_id TEXT,
        shown_at REAL,
        answered_at REAL,
        updated_at REAL NOT NULL,
        UNIQUE (reminder_id, due)
    );
    CREATE INDEX occurrences_due ON occurrences (due);
    CREATE INDEX occurrences_state ON occurrences (state);
    CREATE TABLE occurrence_history (
        occurrence_id INTEGER NOT NULL,
        at REAL NOT NULL,
        state TEXT NOT NULL,
        by TEXT NOT NULL,
        detail TEXT NOT NULL
    );
    CREATE INDEX occurrence_history_id ON occurrence_history (occurrence_id);
    """,
    """
    ALTER TABLE reminders ADD COLUMN source TEXT;
    CREATE UNIQUE INDEX reminders_source ON reminders (source) WHERE source IS NOT NULL AND deleted_at IS NULL;
    """,
    # who last created, changed or deleted it: the staff member's name (or the role of a token)
    "ALTER TABLE reminders ADD COLUMN changed_by TEXT;",
    # lazy recurrence state: a reminder's first occurrence after its cursor (NULL: not worked out yet, e.g. stored
    # by an older version; +inf: none), so start-up reads no rule; and the indexes the list queries use
    """
    ALTER TABLE reminders ADD COLUMN next_due REAL;
    CREATE INDEX reminders_next_due ON reminders (next_due) WHERE deleted_at IS NULL;
    CREATE INDEX reminders_resident ON reminders (resident_id) WHERE deleted_at IS NULL;
    DROP INDEX occurrences_state;
    CREATE INDEX occurrences_state_due ON occurrences (state, due);
    CREATE INDEX occurrences_resident_due ON occurrences (resident_id, due);
    CREATE INDEX occurrences_waiting ON occurrences (next_at) WHERE state IN ('scheduled', 'snoozed');
    """,
    # a history line's words for people in every language ({"en": …, "de": …}), e.g. "given by Schwester Maria"
    "ALTER TABLE occurrence_history ADD COLUMN texts TEXT;",
)
WAITING = "state IN ('scheduled', 'snoozed')"  # stored, not being acted on: the scheduler looks at them at next_at

OCC_COLUMNS = (
    "id, reminder_id, resident_id, kind, title, due, state, next_at, attempts, asks, alert_id, shown_at, "
    "answered_at, updated_at"
)


def iso(t: float | None) -> str | None:
    """UNIX time [s] as UTC ISO 8601 with a Z (None for None and for +inf, "never")."""
    if t is None or t == math.inf:
        return None
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(t))  # as datetime's isoformat, in half the time


@dataclass
class Occurrence:
    """One due instance of a reminder, as stored; ``next_at`` [UNIX s] is when the scheduler looks at it next."""

    id: int
    reminder_id: str
    resident_id: str
    kind: str
    title: str
    due: float
    state: State
    next_at: float
    attempts: int = 0
    asks: int = 0
    alert_id: str | None = None
    shown_at: float | None = None
    answered_at: float | None = None
    updated_at: float = 0.0
    task_id: str | None = field(default=None, compare=False)

    @classmethod
    def from_row(cls, row: tuple[Any, ...]) -> Occurrence:
        values = list(row)
        values[6] = State(values[6])
        return cls(*values)

    def view(self, history: list[dict[str, Any]] | None = None) -> dict[str, Any]:
        out = {
            "id": self.id, "reminder_id": self.reminder_id, "resident_id": self.resident_id, "kind": self.kind,
            "title": self.title, "due": iso(self.due), "state": self.state.value, "attempts": self.attempts,
            "asks": self.asks, "alert_id": self.alert_id, "shown_at": iso(self.shown_at),
            "answered_at": iso(self.answered_at), "updated_at": iso(self.updated_at),
            "ask_again_at": iso(self.next_at) if self.state is State.SNOOZED else None,  # when a "later" asks again
        }
        if history is not None:
            out["history"] = history
        return out


def load_reminders(
    c: sqlite3.Connection,
) -> list[tuple[str, dict[str, Any], float, str, str, str | None, str | None]]:
    rows = c.execute(
        "SELECT id, body, cursor, created_at, updated_at, source, changed_by FROM reminders WHERE deleted_at IS NULL"
        " ORDER BY id"
    ).fetchall()
    return [(r[0], json.loads(r[1]), r[2], r[3], r[4], r[5], r[6]) for r in rows]


def insert_reminder(
    c: sqlite3.Connection, rid: str, resident: str, body: str, cursor: float, now: str, source: str | None,
    by: str | None = None,
) -> None:
    with c:
        c.execute(
            "INSERT INTO reminders (id, resident_id, body, cursor, created_at, updated_at, source, changed_by)"
            " VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
            (rid, resident, body, cursor, now, now, source, by),
        )


def active(c: sqlite3.Connection) -> list[Occurrence]:
    """Occurrences a delivery was under way for (delivering, shown): a restart finds them here."""
    rows = c.execute(f"SELECT {OCC_COLUMNS} FROM occurrences WHERE state IN ('delivering', 'shown') ORDER BY due")
    return [Occurrence.from_row(r) for r in rows.fetchall()]


def _not_held(held: list[int]) -> str:
    """SQL excluding the occurrences the scheduler holds already (ids from the component, never from a request)."""
    return f" AND id NOT IN ({','.join(str(int(i)) for i in held)})" if held else ""


def due_waiting(c: sqlite3.Connection, t: float, limit: int, held: list[int]) -> list[Occurrence]:
    """Waiting occurrences (scheduled, snoozed) not ``held`` whose time to be looked at came by ``t``, earliest
    first."""
    rows = c.execute(
        f"SELECT {OCC_COLUMNS} FROM occurrences INDEXED BY occurrences_waiting WHERE {WAITING} AND next_at <= ?"
        f"{_not_held(held)}"
        " ORDER BY next_at LIMIT ?",
        (t, limit),
    )
    return [Occurrence.from_row(r) for r in rows.fetchall()]


def first_waiting(c: sqlite3.Connection, held: list[int]) -> float | None:
    """When the scheduler must next look at a waiting occurrence not ``held`` [UNIX s], or None."""
    return c.execute(
        f"SELECT MIN(next_at) FROM occurrences INDEXED BY occurrences_waiting WHERE {WAITING}{_not_held(held)}"
    ).fetchone()[0]


def cancel_waiting(
    c: sqlite3.Connection, rid: str, after: float | None, skip: list[int], at: float, by: str, why: str
) -> list[Occurrence]:
    """Cancel a reminder's waiting occurrences (only the scheduled ones due after ``after`` unless it is None) that
    are not in ``skip`` (those the scheduler holds); their history says ``why``; returns them as canceled."""
    where, args = f"reminder_id = ? AND {WAITING}", [rid]
    if after is not None:
        where, args = "reminder_id = ? AND state = 'scheduled' AND due > ?", [rid, after]
    held = set(skip)
    with c:
        rows = [r for r in c.execute(f"SELECT {OCC_COLUMNS} FROM occurrences WHERE {where}", args) if r[0] not in held]
        out = []
        for row in rows:
            occ = Occurrence.from_row(row)
            occ.state, occ.updated_at = State.CANCELED, at
            _write(c, occ, by, why)
            out.append(occ)
    return out


def insert_occurrence(
    c: sqlite3.Connection, rid: str, resident: str, kind: str, title: str, due: float, at: float
) -> Occurrence | None:
    """Store one new occurrence as scheduled (inside the caller's transaction); None if it is stored already.

    UNIQUE keeps a re-expanded occurrence from being stored twice. An occurrence an edit of its reminder canceled
    comes back, scheduled afresh with the new title, when the edited reminder is due at the same time again (else
    the edit would drop that dose: the row's (reminder, due) is taken).
    """
    cur = c.execute(
        "INSERT INTO occurrences (reminder_id, resident_id, kind, title, due, state, next_at, updated_at)"
        " VALUES (?, ?, ?, ?, ?, ?, ?, ?) ON CONFLICT (reminder_id, due) DO UPDATE SET"
        " resident_id = excluded.resident_id, kind = excluded.kind, title = excluded.title,"
        " state = excluded.state, next_at = excluded.next_at, updated_at = excluded.updated_at, attempts = 0,"
        " asks = 0, alert_id = NULL, shown_at = NULL, answered_at = NULL WHERE occurrences.state = 'canceled'"
        " RETURNING id",
        (rid, resident, kind, title, due, State.SCHEDULED.value, due, at),
    )
    row = cur.fetchone()
    if row is None:
        return None
    oid = row[0]
    c.execute("INSERT INTO occurrence_history (occurrence_id, at, state, by, detail) VALUES (?, ?, ?, 'scheduler', '')",
              (oid, at, State.SCHEDULED.value))
    return Occurrence(oid, rid, resident, kind, title, due, State.SCHEDULED, due, updated_at=at)


def save_states(c: sqlite3.Connection, items: list[tuple[Occurrence, str, str, dict[str, str] | None]]) -> None:
    """Each occurrence's state and its history line (by, detail, and that line's words for people by language),
    all in one transaction."""
    with c:
        for occ, by, detail, texts in items:
            _write(c, occ, by, detail, texts)


def _write(
    c: sqlite3.Connection, occ: Occurrence, by: str, detail: str, texts: dict[str, str] | None = None
) -> None:
    c.execute(
        "UPDATE occurrences SET state = ?, next_at = ?, attempts = ?, asks = ?, alert_id = ?, shown_at = ?,"
        " answered_at = ?, updated_at = ? WHERE id = ?",
        (occ.state.value, occ.next_at, occ.attempts, occ.asks, occ.alert_id, occ.shown_at, occ.answered_at,
         occ.updated_at, occ.id),
    )
    c.execute(
        "INSERT INTO occurrence_history (occurrence_id, at, state, by, detail, texts) VALUES (?, ?, ?, ?, ?, ?)",
        (occ.id, occ.updated_at, occ.state.value, by, detail,
         None if texts is None else json.dumps(texts, ensure_ascii=False)),
    )


def get_occurrence(c: sqlite3.Connection, oid: int) -> Occurrence | None:
    row = c.execute(f"SELECT {OCC_COLUMNS} FROM occurrences WHERE id = ?", (oid,)).fetchone()
    return None if row is None else Occurrence.from_row(row)


def occurrence_view(c: sqlite3.Connection, oid: int) -> dict[str, Any] | None:
    """The stored occurrence ``oid`` with its history, read together (None: no such occurrence): its state is the
    one its last history line put there, never a state still being written."""
    occ = get_occurrence(c, oid)
    return None if occ is None else occ.view(histories(c, [oid]).get(oid, []))


def query_occurrences(
    c: sqlite3.Connection, t0: float | None, t1: float | None, resident: str | None, state: str | None, limit: int
) -> list[dict[str, Any]]:
    where, args = [], []
    for clause, value in (("due >= ?", t0), ("due < ?", t1), ("resident_id = ?", resident), ("state = ?", state)):
        if value is not None:
            where.append(clause)
            args.append(value)
    sql = f"SELECT {OCC_COLUMNS} FROM occurrences"
    if where:
        sql += " WHERE " + " AND ".join(where)
    occs = [Occurrence.from_row(r) for r in c.execute(sql + " ORDER BY due, id LIMIT ?", (*args, limit)).fetchall()]
    history = histories(c, [o.id for o in occs])
    return [o.view(history.get(o.id, [])) for o in occs]


def histories(c: sqlite3.Connection, ids: list[int]) -> dict[int, list[dict[str, Any]]]:
    out: dict[int, list[dict[str, Any]]] = {}
    for i in range(0, len(ids), 500):
        chunk = ids[i:i + 500]
        marks = ",".join("?" * len(chunk))
        rows = c.execute(
            "SELECT occurrence_id, at, state, by, detail, texts FROM occurrence_history"
            f" WHERE occurrence_id IN ({marks}) ORDER BY rowid",
            chunk,
        ).fetchall()
        for oid, at, state, by, detail, texts in rows:
            entry = {"at": iso(at), "state": state, "by": by, "detail": detail}
            if texts is not None:
                entry["texts"] = json.loads(texts)
            out.setdefault(oid, []).append(entry)
    return out
