"""The activation log table (activities played on the kiosk) and its queries, run in the store's thread."""

from __future__ import annotations

import json
import sqlite3
from typing import Any

MIGRATIONS = (
    """
    CREATE TABLE activation_log (
        id INTEGER PRIMARY KEY,
        resident_id TEXT,
        activity TEXT NOT NULL,
        started REAL NOT NULL,
        duration REAL NOT NULL,
        score INTEGER NOT NULL,
        max_score INTEGER NOT NULL,
        level TEXT NOT NULL,
        detail TEXT NOT NULL,
        device TEXT NOT NULL,
        created REAL NOT NULL
    );
    CREATE INDEX activation_log_resident ON activation_log (resident_id, created);
    """,
)

COLUMNS = "id, resident_id, activity, started, duration, score, max_score, level, detail, device, created"


def insert_activity(conn: sqlite3.Connection, row: dict[str, Any]) -> int:
    cur = conn.execute(
        f"INSERT INTO activation_log ({COLUMNS}) VALUES (NULL, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
        (row["resident_id"], row["activity"], row["started"], row["duration"], row["score"], row["max_score"],
         row["level"], json.dumps(row["detail"]), row["device"], row["created"]),
    )
    conn.commit()
    return int(cur.lastrowid)


def query_activities(
    conn: sqlite3.Connection, resident_id: str | None, since: float | None, limit: int
) -> list[dict[str, Any]]:
    """Newest first; ``resident_id`` "" means entries played without a known resident."""
    where, args = [], []
    if resident_id == "":
        where.append("resident_id IS NULL")
    elif resident_id is not None:
        where.append("resident_id = ?")
        args.append(resident_id)
    if since is not None:
        where.append("created >= ?")
        args.append(since)
    sql = f"SELECT {COLUMNS} FROM activation_log"
    if where:
        sql += " WHERE " + " AND ".join(where)
    rows = conn.execute(sql + " ORDER BY created DESC, id DESC LIMIT ?", (*args, limit)).fetchall()
    keys = COLUMNS.split(", ")
    out = []
    for row in rows:
        entry = dict(zip(keys, row, strict=True))
        entry["detail"] = json.loads(entry["detail"])
        out.append(entry)
    return out
