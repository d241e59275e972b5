"""Retention of alert deliveries: finished ones (and their webhook attempts) older than the configured days go."""

from __future__ import annotations

import sqlite3

FINISHED = ("delivered", "failed", "skipped")  # a pending delivery is never pruned: it may still be sent
CHUNK = 2000  # deliveries deleted per store call at most (the store's thread serves others between chunks)


def prune_deliveries(conn: sqlite3.Connection, before: float, limit: int = CHUNK) -> int:
    """Delete up to ``limit`` finished deliveries last updated before ``before`` [UNIX s] with their webhook
    attempts, in one transaction; the alerts and their ladder steps stay (the alert's history). How many went."""
    marks = ",".join("?" * len(FINISHED))
    with conn:
        ids = [r[0] for r in conn.execute(
            f"SELECT id FROM alert_deliveries WHERE updated < ? AND state IN ({marks}) ORDER BY updated LIMIT ?",
            (before, *FINISHED, limit),
        )]
        if ids:
            chunk = ",".join("?" * len(ids))
            conn.execute(f"DELETE FROM webhook_attempts WHERE delivery_id IN ({chunk})", ids)
            conn.execute(f"DELETE FROM alert_deliveries WHERE id IN ({chunk})", ids)
    return len(ids)
