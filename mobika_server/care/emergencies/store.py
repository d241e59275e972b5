"""The emergencies' tables: one row per emergency, one per timeline entry (run in the store's thread)."""

from __future__ import annotations

import json
import sqlite3
from typing import Any

from .model import CLOSED, Emergency, State

MIGRATIONS = (
    """
    CREATE TABLE emergencies (
        id TEXT PRIMARY KEY,
        kind TEXT NOT NULL, source TEXT NOT NULL, resident_id TEXT, place TEXT,
        x REAL, y REAL,
        created REAL NOT NULL,
        state TEXT NOT NULL,
        alert_id TEXT, task_id TEXT, dialogue TEXT,
        updated REAL NOT NULL
    );
    CREATE INDEX emergencies_state ON emergencies(state);
    CREATE TABLE emergency_timeline (
        id INTEGER PRIMARY KEY AUTOINCREMENT,
        emergency_id TEXT NOT NULL REFERENCES emergencies(id),
        t REAL NOT NULL,
        event TEXT NOT NULL,
        detail TEXT NOT NULL
    );
    CREATE INDEX emergency_timeline_by ON emergency_timeline(emergency_id, id);
    """,
)

_COLUMNS = "id, kind, source, resident_id, place, x, y, created, state, alert_id, task_id, dialogue"


def save(conn: sqlite3.Connection, e: Emergency, entries: list[dict[str, Any]], t: float) -> None:
    """Write the emergency's row and its new timeline entries, in one transaction."""
    x, y = e.xy if e.xy is not None else (None, None)
    conn.execute(
        f"INSERT OR REPLACE INTO emergencies ({_COLUMNS}, updated) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
        (e.id, e.kind, e.source, e.resident_id, json.dumps(e.place), x, y, e.created, e.state.value, e.alert_id,
         e.task_id, json.dumps(e.dialogue), t),
    )
    conn.executemany(
        "INSERT INTO emergency_timeline (emergency_id, t, event, detail) VALUES (?, ?, ?, ?)",
        [(e.id, en["t"], en["event"], json.dumps(en["detail"])) for en in entries],
    )
    conn.commit()


def _timelines(conn: sqlite3.Connection, ids: list[str]) -> dict[str, list[dict[str, Any]]]:
    out: dict[str, list[dict[str, Any]]] = {i: [] for i in ids}
    for chunk in range(0, len(ids), 500):
        part = ids[chunk:chunk + 500]
        marks = ",".join("?" * len(part))
        for eid, t, event, detail in conn.execute(
            f"SELECT emergency_id, t, event, detail FROM emergency_timeline WHERE emergency_id IN ({marks}) ORDER BY id",
            part,
        ):
            out[eid].append({"t": t, "event": event, "detail": json.loads(detail)})
    return out


def _rows(conn: sqlite3.Connection, where: str, args: tuple[Any, ...], limit: int) -> list[Emergency]:
    rows = conn.execute(
        f"SELECT {_COLUMNS} FROM emergencies {where} ORDER BY created DESC, id LIMIT ?", (*args, limit)
    ).fetchall()
    timelines = _timelines(conn, [r[0] for r in rows])
    out = []
    for eid, kind, source, resident, place, x, y, created, state, alert_id, task_id, dialogue in rows:
        out.append(Emergency(
            eid, kind, source, resident, json.loads(place), created, State(state),
            None if x is None else (x, y), alert_id, task_id, json.loads(dialogue), timelines[eid],
        ))
    return out


def load_open(conn: sqlite3.Connection) -> list[Emergency]:
    marks = ",".join("?" * len(CLOSED))
    return _rows(conn, f"WHERE state NOT IN ({marks})", tuple(s.value for s in CLOSED), 1_000_000)


def query(conn: sqlite3.Connection, closed: bool | None, limit: int) -> list[Emergency]:
    if closed is None:
        return _rows(conn, "", (), limit)
    marks = ",".join("?" * len(CLOSED))
    where = f"WHERE state {'' if closed else 'NOT '}IN ({marks})"
    return _rows(conn, where, tuple(s.value for s in CLOSED), limit)


def get(conn: sqlite3.Connection, eid: str) -> Emergency | None:
    found = _rows(conn, "WHERE id = ?", (eid,), 1)
    return found[0] if found else None
