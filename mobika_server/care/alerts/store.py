"""The alerts' tables and the queries on them (run in the store's thread via ``core.store.call``)."""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Callable
from datetime import UTC, datetime
from typing import Any

from ...wording.phrases import LANGUAGES, PHRASES

MIGRATIONS = (
    """
    CREATE TABLE alerts (
        id INTEGER PRIMARY KEY AUTOINCREMENT,
        kind TEXT NOT NULL, severity TEXT NOT NULL, message TEXT NOT NULL,
        resident_id TEXT, place TEXT, source TEXT, dedupe_key TEXT,
        state TEXT NOT NULL DEFAULT 'open',
        created REAL NOT NULL,
        acknowledged_at REAL, acknowledged_by TEXT,
        resolved_at REAL, resolved_by TEXT
    );
    CREATE INDEX alerts_state ON alerts(state);
    CREATE INDEX alerts_dedupe ON alerts(dedupe_key, state);
    CREATE TABLE alert_steps (
        id INTEGER PRIMARY KEY AUTOINCREMENT,
        alert_id INTEGER NOT NULL REFERENCES alerts(id),
        n INTEGER NOT NULL,
        step INTEGER NOT NULL,
        repeat INTEGER NOT NULL,
        due REAL NOT NULL,
        sent REAL NOT NULL,
        targets TEXT NOT NULL,
        UNIQUE (alert_id, n)
    );
    CREATE TABLE alert_deliveries (
        id INTEGER PRIMARY KEY AUTOINCREMENT,
        alert_id INTEGER NOT NULL REFERENCES alerts(id),
        step_id INTEGER REFERENCES alert_steps(id),
        target TEXT NOT NULL, type TEXT NOT NULL,
        state TEXT NOT NULL DEFAULT 'pending',
        attempts INTEGER NOT NULL DEFAULT 0,
        created REAL NOT NULL, updated REAL NOT NULL,
        next_attempt REAL,
        msg_id TEXT, payload TEXT,
        detail TEXT
    );
    CREATE INDEX alert_deliveries_state ON alert_deliveries(state);
    CREATE TABLE webhook_attempts (
        id INTEGER PRIMARY KEY AUTOINCREMENT,
        delivery_id INTEGER NOT NULL REFERENCES alert_deliveries(id),
        at REAL NOT NULL,
        status INTEGER, response TEXT, error TEXT,
        latency REAL
    );
    CREATE TABLE webhook_endpoints (
        name TEXT PRIMARY KEY,
        disabled_at REAL, reason TEXT
    );
    """,
    # what a delivery tells: a ladder step ('escalated'), or that the alert was acknowledged or resolved
    "ALTER TABLE alert_deliveries ADD COLUMN event TEXT NOT NULL DEFAULT 'escalated';",
    # the words for people, {lang: {"title": .., "body": ..}} (mobika_server.wording); NULL for older alerts
    "ALTER TABLE alerts ADD COLUMN texts TEXT;",
    # a year of alerts: every list query and every per-alert read searches an index (EXPLAIN QUERY PLAN: no SCAN)
    """
    DROP INDEX alerts_state;
    CREATE INDEX alerts_state_id ON alerts(state, id);
    CREATE INDEX alerts_kind_id ON alerts(kind, id);
    CREATE INDEX alerts_created ON alerts(created);
    CREATE INDEX alert_deliveries_alert ON alert_deliveries(alert_id);
    CREATE INDEX alert_deliveries_type ON alert_deliveries(type, id);
    CREATE INDEX alert_deliveries_target ON alert_deliveries(target, id);
    CREATE INDEX alert_deliveries_updated ON alert_deliveries(updated);
    CREATE INDEX webhook_attempts_delivery ON webhook_attempts(delivery_id);
    """,
)

ALERT_COLUMNS = (
    "id, kind, severity, message, resident_id, place, source, dedupe_key, state, created, "
    "acknowledged_at, acknowledged_by, resolved_at, resolved_by, texts"
)
DELIVERY_COLUMNS = (
    "id, alert_id, step_id, target, type, state, attempts, created, updated, next_attempt, msg_id, payload, detail, event"
)


def iso(t: float | None) -> str | None:
    """UNIX time [s] as UTC ISO-8601 with milliseconds, or None."""
    if t is None:
        return None
    return datetime.fromtimestamp(t, UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


def _texts(kind: str, message: str, stored: str | None) -> dict[str, dict[str, str]]:
    """The stored words, or for an alert from before them: the kind's title and the message in every language."""
    if stored is not None:
        return json.loads(stored)
    return {lang: {"title": PHRASES[f"kind.{kind}"][lang], "body": message, "resident": None, "place": None,
                   "raised": None} for lang in LANGUAGES}


def alert_view(row: tuple[Any, ...]) -> dict[str, Any]:
    (aid, kind, severity, message, resident, place, source, dedupe, state, created, ack_at, ack_by, res_at, res_by,
     texts) = row
    return {
        "id": aid, "kind": kind, "severity": severity, "message": message, "resident_id": resident,
        "place": None if place is None else json.loads(place), "source": source, "dedupe_key": dedupe,
        "state": state, "created_at": iso(created), "created": created,
        "acknowledged_at": iso(ack_at), "acknowledged_by": ack_by, "resolved_at": iso(res_at), "resolved_by": res_by,
        "texts": _texts(kind, message, texts),
    }


def insert_alert(conn: sqlite3.Connection, a: dict[str, Any]) -> dict[str, Any]:
    """Insert an alert unless one with its dedupe key is not resolved yet; returns (the alert, whether it is new)."""
    if a["dedupe_key"] is not None:
        row = conn.execute(
            f"SELECT {ALERT_COLUMNS} FROM alerts WHERE dedupe_key = ? AND state != 'resolved' ORDER BY id LIMIT 1",
            (a["dedupe_key"],),
        ).fetchone()
        if row is not None:
            return {"alert": alert_view(row), "new": False}
    place = None if a["place"] is None else json.dumps(a["place"], separators=(",", ":"))
    aid = conn.execute(
        "INSERT INTO alerts(kind, severity, message, resident_id, place, source, dedupe_key, created, texts) "
        "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
        (a["kind"], a["severity"], a["message"], a["resident_id"], place, a["source"], a["dedupe_key"], a["created"],
         json.dumps(a["texts"], ensure_ascii=False, separators=(",", ":"))),
    ).lastrowid
    return {"alert": get_alert(conn, aid), "new": True}


def get_alert(conn: sqlite3.Connection, alert_id: int) -> dict[str, Any] | None:
    row = conn.execute(f"SELECT {ALERT_COLUMNS} FROM alerts WHERE id = ?", (alert_id,)).fetchone()
    return None if row is None else alert_view(row)


def set_state(conn: sqlite3.Connection, alert_id: int, state: str, at: float, by: str) -> dict[str, Any]:
    column = "acknowledged" if state == "acknowledged" else "resolved"
    conn.execute(f"UPDATE alerts SET state = ?, {column}_at = ?, {column}_by = ? WHERE id = ?", (state, at, by, alert_id))
    return get_alert(conn, alert_id)


def _joined(first: str, then: str, limit: int, sentences: bool = False) -> str:
    text = f"{first} {then}" if sentences and first.endswith((".", "!", "?")) else f"{first}; {then}"
    return text if len(text) <= limit else text[: limit - 1] + "…"


def append_message(
    conn: sqlite3.Connection, alert_id: int, text: str, limit: int, words: dict[str, str] | None = None
) -> dict[str, Any] | None:
    """Add ``text`` to an alert's message ("…; nobody found at Room 2") and ``words`` ({lang: text}, else ``text``)
    to its body in each language, each cut to ``limit`` characters."""
    row = conn.execute("SELECT kind, message, texts FROM alerts WHERE id = ?", (alert_id,)).fetchone()
    if row is None:
        return None
    message = _joined(row[1], text, limit)
    texts = _texts(row[0], row[1], row[2])
    for lang, t in texts.items():
        t["body"] = _joined(t["body"], (words or {}).get(lang, text), limit, sentences=True)
    conn.execute("UPDATE alerts SET message = ?, texts = ? WHERE id = ?",
                 (message, json.dumps(texts, ensure_ascii=False, separators=(",", ":")), alert_id))
    return get_alert(conn, alert_id)


def list_alerts(
    conn: sqlite3.Connection, states: list[str], kinds: list[str], since: float | None, limit: int
) -> list[dict[str, Any]]:
    where, args = [], []
    if states:
        where.append(f"state IN ({','.join('?' * len(states))})")
        args += states
    if kinds:
        where.append(f"kind IN ({','.join('?' * len(kinds))})")
        args += kinds
    if since is not None:  # the id bound (implied by the first) lets SQLite search from there, not scan all
        where.append("created >= ? AND id >= (SELECT MIN(id) FROM alerts WHERE created >= ?)")
        args += [since, since]
    sql = f"SELECT {ALERT_COLUMNS} FROM alerts"
    if where:
        sql += " WHERE " + " AND ".join(where)
    rows = conn.execute(sql + " ORDER BY id DESC LIMIT ?", (*args, limit)).fetchall()
    return [alert_view(r) for r in rows]


def open_alerts(conn: sqlite3.Connection) -> list[tuple[dict[str, Any], int]]:
    """Every open (not acknowledged, not resolved) alert with the number of ladder steps it has sent."""
    rows = conn.execute(
        f"SELECT {ALERT_COLUMNS}, (SELECT COALESCE(MAX(n) + 1, 0) FROM alert_steps s WHERE s.alert_id = alerts.id) "
        "FROM alerts WHERE state = 'open' ORDER BY id"
    ).fetchall()
    return [(alert_view(r[:-1]), r[-1]) for r in rows]


def insert_steps(
    conn: sqlite3.Connection,
    steps: list[tuple[int, int, int, int, float, float, list[tuple[str, str]]]],
    message: Callable[[str, dict[str, Any], dict[str, Any], float], tuple[str, str] | None] | None = None,
) -> list[tuple[dict[str, Any], dict[str, Any], list[dict[str, Any]]]]:
    """Record ladder steps (alert, n, step, repeat, due, sent, [(target, type)]) and one pending delivery per target,
    all in one transaction (UNIQUE(alert, n): no step twice); returns (alert, step, deliveries) of each, as the
    senders need them. ``message(target, alert, step, sent)`` gives the (message id, payload) a target fixes with
    the delivery, or None (a webhook's: so its first attempt need not store them before it POSTs)."""
    out = []
    conn.execute("BEGIN IMMEDIATE")
    try:
        for alert_id, n, step, repeat, due, sent, targets in steps:
            names = [t for t, _ in targets]
            step_id = conn.execute(
                "INSERT INTO alert_steps(alert_id, n, step, repeat, due, sent, targets) VALUES (?, ?, ?, ?, ?, ?, ?)",
                (alert_id, n, step, repeat, due, sent, json.dumps(names)),
            ).lastrowid
            alert = get_alert(conn, alert_id)
            view = {"id": step_id, "n": n, "step": step, "repeat": repeat, "due_at": iso(due), "sent_at": iso(sent),
                    "targets": names}
            ids = []
            for target, kind in targets:
                fixed = None if message is None or alert is None else message(target, alert, view, sent)
                msg_id, body = fixed or (None, None)
                ids.append(conn.execute(
                    "INSERT INTO alert_deliveries(alert_id, step_id, target, type, created, updated, msg_id, payload)"
                    " VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                    (alert_id, step_id, target, kind, sent, sent, msg_id, body),
                ).lastrowid)
            out.append((alert, view, [get_delivery(conn, i) for i in ids]))
        conn.execute("COMMIT")
    except BaseException:
        conn.execute("ROLLBACK")
        raise
    return out


def insert_notices(conn: sqlite3.Connection, alert_id: int, event: str, at: float) -> list[int]:
    """A delivery of ``event`` to every webhook and mail (apprise) target the alert's ladder reached; their ids."""
    targets = conn.execute(
        "SELECT DISTINCT target, type FROM alert_deliveries WHERE alert_id = ? AND type IN ('webhook', 'apprise') "
        "AND event = 'escalated' ORDER BY target", (alert_id,),
    ).fetchall()
    return [
        conn.execute(
            "INSERT INTO alert_deliveries(alert_id, target, type, event, created, updated) VALUES (?, ?, ?, ?, ?, ?)",
            (alert_id, target, kind, event, at, at),
        ).lastrowid
        for target, kind in targets
    ]


def steps_of(conn: sqlite3.Connection, alert_id: int) -> list[dict[str, Any]]:
    rows = conn.execute(
        "SELECT id, n, step, repeat, due, sent, targets FROM alert_steps WHERE alert_id = ? ORDER BY n", (alert_id,)
    ).fetchall()
    return [
        {"id": r[0], "n": r[1], "step": r[2], "repeat": r[3], "due_at": iso(r[4]), "sent_at": iso(r[5]),
         "targets": json.loads(r[6])}
        for r in rows
    ]


def delivery_row(conn: sqlite3.Connection, delivery_id: int) -> dict[str, Any] | None:
    """A delivery as stored (times as UNIX seconds), for the senders."""
    row = conn.execute(f"SELECT {DELIVERY_COLUMNS} FROM alert_deliveries WHERE id = ?", (delivery_id,)).fetchone()
    return None if row is None else dict(zip(DELIVERY_COLUMNS.split(", "), row, strict=True))


def delivery_view(row: tuple[Any, ...]) -> dict[str, Any]:
    (did, aid, sid, target, kind, state, attempts, created, updated, next_attempt, msg_id, payload, detail, event) = row
    return {
        "id": did, "alert_id": aid, "step_id": sid, "target": target, "type": kind, "event": event, "state": state,
        "attempts": attempts, "created_at": iso(created), "updated_at": iso(updated),
        "next_attempt_at": iso(next_attempt), "msg_id": msg_id, "payload": payload, "detail": detail,
    }


def deliveries(
    conn: sqlite3.Connection, *, alert_id: int | None = None, kind: str | None = None, state: str | None = None,
    target: str | None = None, limit: int = 200,
) -> list[dict[str, Any]]:
    where, args = [], []
    for column, value in (("alert_id", alert_id), ("type", kind), ("state", state), ("target", target)):
        if value is not None:
            where.append(f"{column} = ?")
            args.append(value)
    sql = f"SELECT {DELIVERY_COLUMNS} FROM alert_deliveries"
    if where:
        sql += " WHERE " + " AND ".join(where)
    return [delivery_view(r) for r in conn.execute(sql + " ORDER BY id DESC LIMIT ?", (*args, limit)).fetchall()]


def get_delivery(conn: sqlite3.Connection, delivery_id: int) -> dict[str, Any] | None:
    row = conn.execute(f"SELECT {DELIVERY_COLUMNS} FROM alert_deliveries WHERE id = ?", (delivery_id,)).fetchone()
    return None if row is None else delivery_view(row)


def update_delivery(conn: sqlite3.Connection, delivery_id: int, fields: dict[str, Any]) -> None:
    cols = ", ".join(f"{k} = ?" for k in fields)
    conn.execute(f"UPDATE alert_deliveries SET {cols} WHERE id = ?", (*fields.values(), delivery_id))


def add_attempt(
    conn: sqlite3.Connection, delivery_id: int, at: float, status: int | None, response: str | None,
    error: str | None, latency: float | None,
) -> None:
    conn.execute(
        "INSERT INTO webhook_attempts(delivery_id, at, status, response, error, latency) VALUES (?, ?, ?, ?, ?, ?)",
        (delivery_id, at, status, response, error, latency),
    )


def record_attempt(conn: sqlite3.Connection, attempt: tuple[Any, ...], fields: dict[str, Any]) -> None:
    """An attempt (delivery id, at, status, response, error, latency) and the delivery's new fields, together."""
    add_attempt(conn, *attempt)
    update_delivery(conn, attempt[0], fields)


def attempts_of(conn: sqlite3.Connection, delivery_id: int) -> list[dict[str, Any]]:
    rows = conn.execute(
        "SELECT at, status, response, error, latency FROM webhook_attempts WHERE delivery_id = ? ORDER BY id",
        (delivery_id,),
    ).fetchall()
    return [{"at": iso(r[0]), "status": r[1], "response": r[2], "error": r[3], "latency_s": r[4]} for r in rows]


def disabled_endpoints(conn: sqlite3.Connection) -> dict[str, dict[str, Any]]:
    rows = conn.execute("SELECT name, disabled_at, reason FROM webhook_endpoints WHERE disabled_at IS NOT NULL")
    return {r[0]: {"disabled_at": iso(r[1]), "reason": r[2]} for r in rows}


def disable_endpoint(conn: sqlite3.Connection, name: str, at: float, reason: str) -> None:
    conn.execute(
        "INSERT INTO webhook_endpoints(name, disabled_at, reason) VALUES (?, ?, ?) "
        "ON CONFLICT(name) DO UPDATE SET disabled_at=excluded.disabled_at, reason=excluded.reason",
        (name, at, reason),
    )


def enable_endpoint(conn: sqlite3.Connection, name: str) -> None:
    conn.execute("DELETE FROM webhook_endpoints WHERE name = ?", (name,))
