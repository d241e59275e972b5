"""The moods answered on the tablet, one row each, in the app's own SQLite file."""

from __future__ import annotations

import sqlite3
import threading
from pathlib import Path
from typing import Any

MOODS = {1: "very bad", 2: "bad", 3: "so-so", 4: "good", 5: "very good"}


class MoodStore:
    """Thread-safe: the robot link writes, the staff page reads."""

    def __init__(self, path: Path) -> None:
        self._lock = threading.Lock()
        self._conn = sqlite3.connect(path, check_same_thread=False)
        self._conn.execute("CREATE TABLE IF NOT EXISTS moods (id INTEGER PRIMARY KEY, at TEXT NOT NULL, "
                           "day TEXT NOT NULL, resident_id TEXT, mood INTEGER NOT NULL)")
        self._conn.commit()

    def add(self, at: str, resident_id: str | None, mood: int) -> dict[str, Any]:
        with self._lock:
            cur = self._conn.execute("INSERT INTO moods (at, day, resident_id, mood) VALUES (?, ?, ?, ?)",
                                     (at, at[:10], resident_id, mood))
            self._conn.commit()
        return {"id": cur.lastrowid, "at": at, "resident_id": resident_id, "mood": mood, "label": MOODS[mood]}

    def results(self, days: int = 14) -> list[dict[str, Any]]:
        """Per day and resident: answers, the mean mood and the last answer, newest day first."""
        with self._lock:
            rows = self._conn.execute(
                "SELECT day, resident_id, COUNT(*), AVG(mood), MAX(at), "
                "(SELECT mood FROM moods m2 WHERE m2.day = m.day AND m2.resident_id IS m.resident_id "
                "ORDER BY m2.at DESC, m2.id DESC LIMIT 1) "
                "FROM moods m GROUP BY day, resident_id ORDER BY day DESC, resident_id LIMIT ?", (days * 100,),
            ).fetchall()
        return [{"day": r[0], "resident_id": r[1], "answers": r[2], "mean": round(r[3], 2), "last_at": r[4],
                 "last": r[5], "last_label": MOODS[r[5]]} for r in rows]

    def close(self) -> None:
        self._conn.close()
