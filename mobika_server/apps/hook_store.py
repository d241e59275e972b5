"""The apps' webhook tables (endpoints, deliveries, attempts with the response each got), run in the store's thread."""

from __future__ import annotations

import json
import sqlite3
from typing import Any

MIGRATIONS = (
    """
    CREATE TABLE app_webhooks (
        id INTEGER PRIMARY KEY,
        app_id TEXT NOT NULL,
        url TEXT NOT NULL,
        secret TEXT NOT NULL,
        events TEXT NOT NULL,
        created TEXT NOT NULL,
        disabled_at TEXT,
        reason TEXT
    );
    CREATE INDEX app_webhooks_app ON app_webhooks (app_id);
    CREATE TABLE app_deliveries (
        id INTEGER PRIMARY KEY,
        hook_id INTEGER NOT NULL,
        event TEXT NOT NULL,
        msg_id TEXT NOT NULL,
        payload TEXT NOT NULL,
        state TEXT NOT NULL,
        attempts INTEGER NOT NULL DEFAULT 0,
        next_attempt REAL,
        detail TEXT NOT NULL DEFAULT '',
        created TEXT NOT NULL
    );
    CREATE INDEX app_deliveries_hook ON app_deliveries (hook_id, id);
    CREATE TABLE app_attempts (
        id INTEGER PRIMARY KEY,
        delivery_id INTEGER NOT NULL,
        at TEXT NOT NULL,
        status INTEGER,
        response TEXT,
        error TEXT,
        latency REAL
    );
    CREATE INDEX app_attempts_delivery ON app_attempts (delivery_id, id);
    """,
)
HOOK_COLS = "id, app_id, url, secret, events, created, disabled_at, reason"
DELIVERY_COLS = "id, hook_id, event, msg_id, payload, state, attempts, next_attempt, detail, created"


def _hook(r: tuple[Any, ...]) -> dict[str, Any]:
    return {"id": r[0], "app_id": r[1], "url": r[2], "secret": r[3], "events": json.loads(r[4]), "created": r[5],
            "disabled_at": r[6], "reason": r[7]}


def _delivery(r: tuple[Any, ...]) -> dict[str, Any]:
    return dict(zip(DELIVERY_COLS.split(", "), r, strict=True))


def hooks(conn: sqlite3.Connection) -> list[dict[str, Any]]:
    return [_hook(r) for r in conn.execute(f"SELECT {HOOK_COLS} FROM app_webhooks ORDER BY id").fetchall()]


def insert_hook(conn: sqlite3.Connection, app_id: str, url: str, secret: str, events: list[str], created: str) -> int:
    cur = conn.execute("INSERT INTO app_webhooks (app_id, url, secret, events, created) VALUES (?, ?, ?, ?, ?)",
                       (app_id, url, secret, json.dumps(events), created))
    conn.commit()
    return int(cur.lastrowid or 0)


def delete_hook(conn: sqlite3.Connection, hook_id: int) -> None:
    conn.execute("DELETE FROM app_attempts WHERE delivery_id IN (SELECT id FROM app_deliveries WHERE hook_id = ?)",
                 (hook_id,))
    conn.execute("DELETE FROM app_deliveries WHERE hook_id = ?", (hook_id,))
    conn.execute("DELETE FROM app_webhooks WHERE id = ?", (hook_id,))
    conn.commit()


def set_disabled(conn: sqlite3.Connection, hook_id: int, at: str | None, reason: str | None) -> None:
    conn.execute("UPDATE app_webhooks SET disabled_at = ?, reason = ? WHERE id = ?", (at, reason, hook_id))
    conn.commit()


def insert_delivery(conn: sqlite3.Connection, hook_id: int, event: str, msg_id: str, payload: str, created: str,
                    keep: int) -> int:
    """A pending delivery; the hook keeps its newest ``keep`` deliveries (and their attempts)."""
    cur = conn.execute(
        "INSERT INTO app_deliveries (hook_id, event, msg_id, payload, state, created) VALUES (?, ?, ?, ?, ?, ?)",
        (hook_id, event, msg_id, payload, "pending", created),
    )
    old = "SELECT id FROM app_deliveries WHERE hook_id = ? AND id <= (SELECT id FROM app_deliveries WHERE " \
          "hook_id = ? ORDER BY id DESC LIMIT 1 OFFSET ?)"
    conn.execute(f"DELETE FROM app_attempts WHERE delivery_id IN ({old})", (hook_id, hook_id, keep))
    conn.execute(f"DELETE FROM app_deliveries WHERE id IN ({old})", (hook_id, hook_id, keep))
    conn.commit()
    return int(cur.lastrowid or 0)


def update_delivery(conn: sqlite3.Connection, delivery_id: int, fields: dict[str, Any],
                    attempt: tuple[Any, ...] | None = None) -> None:
    """Write what became of a delivery, with the attempt (at, status, response, error, latency) that did it."""
    if attempt is not None:
        conn.execute("INSERT INTO app_attempts (delivery_id, at, status, response, error, latency) "
                     "VALUES (?, ?, ?, ?, ?, ?)", (delivery_id, *attempt))
    sets = ", ".join(f"{k} = ?" for k in fields)
    conn.execute(f"UPDATE app_deliveries SET {sets} WHERE id = ?", (*fields.values(), delivery_id))
    conn.commit()


def deliveries(conn: sqlite3.Connection, hook_id: int, limit: int) -> list[dict[str, Any]]:
    rows = conn.execute(f"SELECT {DELIVERY_COLS} FROM app_deliveries WHERE hook_id = ? ORDER BY id DESC LIMIT ?",
                        (hook_id, limit)).fetchall()
    return [_delivery(r) for r in rows]


def delivery(conn: sqlite3.Connection, delivery_id: int) -> dict[str, Any] | None:
    """A delivery with every attempt."""
    r = conn.execute(f"SELECT {DELIVERY_COLS} FROM app_deliveries WHERE id = ?", (delivery_id,)).fetchone()
    if r is None:
        return None
    attempts = conn.execute("SELECT at, status, response, error, latency FROM app_attempts WHERE delivery_id = ? "
                            "ORDER BY id", (delivery_id,)).fetchall()
    keys = ("at", "status", "response", "error", "latency_s")
    return {**_delivery(r), "attempts_log": [dict(zip(keys, a, strict=True)) for a in attempts]}


def pending(conn: sqlite3.Connection) -> list[dict[str, Any]]:
    """Deliveries still to be made (after a restart: resumed on their schedule)."""
    rows = conn.execute(f"SELECT {DELIVERY_COLS} FROM app_deliveries WHERE state = 'pending' ORDER BY id").fetchall()
    return [_delivery(r) for r in rows]
