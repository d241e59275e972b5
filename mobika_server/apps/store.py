"""The apps' audit log table (one row per request an app made, allowed or refused), run in the store's thread."""

from __future__ import annotations

import sqlite3
from typing import Any

MIGRATIONS = (
    """
    CREATE TABLE app_audit (
        id INTEGER PRIMARY KEY,
        app_id TEXT NOT NULL,
        at TEXT NOT NULL,
        operation TEXT NOT NULL,
        outcome TEXT NOT NULL,
        detail TEXT NOT NULL
    );
    CREATE INDEX app_audit_app ON app_audit (app_id, id);
    """,
)


def insert_rows(conn: sqlite3.Connection, rows: list[tuple[str, str, str, str, str]], keep: int) -> None:
    """Append audit rows (app_id, at, operation, outcome, detail); keep the newest ``keep`` rows of each app."""
    conn.executemany("INSERT INTO app_audit (app_id, at, operation, outcome, detail) VALUES (?, ?, ?, ?, ?)", rows)
    for app_id in {r[0] for r in rows}:
        conn.execute(
            "DELETE FROM app_audit WHERE app_id = ? AND id <= "
            "(SELECT id FROM app_audit WHERE app_id = ? ORDER BY id DESC LIMIT 1 OFFSET ?)",
            (app_id, app_id, keep),
        )
    conn.commit()


def query_rows(conn: sqlite3.Connection, app_id: str, limit: int) -> list[dict[str, Any]]:
    rows = conn.execute(
        "SELECT id, at, operation, outcome, detail FROM app_audit WHERE app_id = ? ORDER BY id DESC LIMIT ?",
        (app_id, limit),
    ).fetchall()
    return [{"id": r[0], "at": r[1], "operation": r[2], "outcome": r[3], "detail": r[4]} for r in rows]


def last_used(conn: sqlite3.Connection) -> dict[str, str]:
    """Each app's last allowed request (UTC ISO 8601)."""
    rows = conn.execute("SELECT app_id, MAX(at) FROM app_audit WHERE outcome = 'allowed' GROUP BY app_id").fetchall()
    return {r[0]: r[1] for r in rows}
