"""Safety state that outlives the process: the e-stop latch (reason, who, when) and whether the last run ended cleanly."""

from __future__ import annotations

import asyncio
import logging
import os
import sqlite3
from dataclasses import dataclass
from typing import Any

from ..errors import MobikaError
from ..store.db import Store, utc_now
from .motion_gate import MotionGate

log = logging.getLogger(__name__)

NAME = "safety"
MIGRATIONS = (
    """
    CREATE TABLE safety_latch (
        id INTEGER PRIMARY KEY CHECK (id = 1),
        latched INTEGER NOT NULL,
        reason TEXT,
        who TEXT,
        at TEXT NOT NULL
    );
    CREATE TABLE safety_log (
        id INTEGER PRIMARY KEY AUTOINCREMENT,
        at TEXT NOT NULL,
        event TEXT NOT NULL,
        reason TEXT,
        who TEXT
    );
    CREATE TABLE run_state (
        id INTEGER PRIMARY KEY CHECK (id = 1),
        pid INTEGER NOT NULL,
        started_at TEXT NOT NULL,
        stopped_at TEXT
    );
    """,
)
LOG_KEEP = 1000  # latch/release records kept


@dataclass(frozen=True)
class Latch:
    """The e-stop latch as last written: latched or released, why, by whom, when (UTC ISO-8601)."""

    latched: bool
    reason: str | None
    by: str | None
    at: str


@dataclass(frozen=True)
class LastRun:
    """The previous process: when it started and when it stopped cleanly (None: killed, crashed or lost power)."""

    pid: int
    started_at: str
    stopped_at: str | None

    @property
    def clean(self) -> bool:
        return self.stopped_at is not None


def _synced(conn: sqlite3.Connection, statements: list[tuple[str, tuple[Any, ...]]]) -> None:
    """Run ``statements`` in one transaction that is on the disk (WAL fsync'd) when this returns."""
    conn.execute("PRAGMA synchronous=FULL")
    try:
        conn.execute("BEGIN IMMEDIATE")
        try:
            for sql, args in statements:
                conn.execute(sql, args)
            conn.execute("COMMIT")
        except BaseException:
            conn.execute("ROLLBACK")
            raise
    finally:
        conn.execute("PRAGMA synchronous=NORMAL")


def write_latch(conn: sqlite3.Connection, latch: Latch) -> None:
    _synced(conn, [
        (
            "INSERT INTO safety_latch(id, latched, reason, who, at) VALUES (1, ?, ?, ?, ?) "
            "ON CONFLICT(id) DO UPDATE SET latched=excluded.latched, reason=excluded.reason, "
            "who=excluded.who, at=excluded.at",
            (int(latch.latched), latch.reason, latch.by, latch.at),
        ),
        (
            "INSERT INTO safety_log(at, event, reason, who) VALUES (?, ?, ?, ?)",
            (latch.at, "latch" if latch.latched else "release", latch.reason, latch.by),
        ),
        ("DELETE FROM safety_log WHERE id <= (SELECT MAX(id) FROM safety_log) - ?", (LOG_KEEP,)),
    ])


def read_latch(conn: sqlite3.Connection) -> Latch | None:
    row = conn.execute("SELECT latched, reason, who, at FROM safety_latch WHERE id = 1").fetchone()
    return None if row is None else Latch(bool(row[0]), row[1], row[2], row[3])


def begin_run(conn: sqlite3.Connection, pid: int, at: str) -> LastRun | None:
    """Record this process as running (not yet stopped); returns the previous run, if any."""
    row = conn.execute("SELECT pid, started_at, stopped_at FROM run_state WHERE id = 1").fetchone()
    _synced(conn, [(
        "INSERT INTO run_state(id, pid, started_at, stopped_at) VALUES (1, ?, ?, NULL) "
        "ON CONFLICT(id) DO UPDATE SET pid=excluded.pid, started_at=excluded.started_at, stopped_at=NULL",
        (pid, at),
    )])
    return None if row is None else LastRun(row[0], row[1], row[2])


def end_run(conn: sqlite3.Connection, at: str) -> None:
    _synced(conn, [("UPDATE run_state SET stopped_at = ? WHERE id = 1", (at,))])


UNCLEAN_REASON = (
    "restarted after an unclean stop (killed, crashed or power lost): check the robot and its surroundings, "
    "then release"
)
ALWAYS_REASON = "started latched ([safety] start_latched = 'always'): release when it is safe to move"


def start_latch(stored: Latch | None, last: LastRun | None, mode: str, now: str) -> tuple[Latch | None, bool]:
    """The latch to start with, and whether it is new (to be written): a stored latch is kept whatever ``mode``
    says; else ``mode`` 'always' latches, and 'unclean' latches when the last run did not stop cleanly."""
    if stored is not None and stored.latched:
        return stored, False
    if mode == "always":
        return Latch(True, ALWAYS_REASON, "robot", now), True
    if mode == "unclean" and last is not None and not last.clean:
        return Latch(True, UNCLEAN_REASON, "robot", now), True
    return None, False


class SafetyJournal:
    """Writes the latch before the API answers (in the store's urgent lane: never behind other components' queries)
    and reads it back at start; knows whether the last run ended well.

    Every write goes through one lock and stores the latch as it is *at the time of writing*, so a latch and a
    release racing each other can never leave the disk disagreeing with the robot.
    """

    def __init__(self, store: Store) -> None:
        self.store = store
        self._lock = asyncio.Lock()

    async def open(self) -> tuple[Latch | None, LastRun | None]:
        """Bring the tables up to date; (the stored latch, the previous run). Marks this run as started."""
        await self.store.migrate(NAME, MIGRATIONS)
        latch = await self.store.call(read_latch)
        last = await self.store.call(begin_run, os.getpid(), utc_now())
        return latch, last

    async def write(self, current: Any) -> None:
        """Store the latch that ``current()`` returns now (a :class:`Latch`); StoreError if the disk refuses."""
        async with self._lock:
            await self.store.urgent(write_latch, current())

    async def clean_stop(self) -> None:
        await self.store.call(end_run, utc_now())


class DurableLatch:
    """The motion gate's e-stop latch with who and when, stored before each change is answered, restored at start.

    A refused write is put in ``faults['estop_store']`` (removed once a write succeeds): the latch holds in memory
    regardless.
    """

    def __init__(self, gate: MotionGate, store: Store, faults: dict[str, Any]) -> None:
        self.gate = gate
        self.journal = SafetyJournal(store)
        self.last: Latch | None = None  # the latch's last change
        self.faults = faults
        self.report: dict[str, Any] = {}

    async def restore(self, mode: str) -> LastRun | None:
        """At start, before anything moves: the stored latch, or a new one as ``mode`` ([safety] start_latched)
        asks after an unclean stop; returns the previous run."""
        stored, last = await self.journal.open()
        latch, new = start_latch(stored, last, mode, utc_now())
        self.last = latch or stored
        if latch is not None:
            self.gate.latch_estop(latch.reason or "latched")
            if new:
                await self.store()
        self.report = {
            "previous_run": None if last is None else {"started_at": last.started_at, "stopped_at": last.stopped_at},
            "unclean": last is not None and not last.clean,
            "estop_restored": stored is not None and stored.latched,
            "estop_latched_at_start": latch is not None and new,
        }
        return last

    def latch(self, reason: str, by: str | None) -> None:
        """Latch now, in memory (the gate commands zero from here on); :meth:`store` puts it on the disk."""
        self.gate.latch_estop(reason)
        self.last = Latch(True, reason, by, utc_now())

    def release(self, by: str | None) -> None:
        self.gate.release_estop()
        self.last = Latch(False, None, by, utc_now())

    async def store(self) -> bool:
        """Write the latch as it is now; True once it is on the disk, False if the disk refused."""
        try:
            await self.journal.write(lambda: self.last)
        except MobikaError as err:
            log.error("the e-stop latch could not be stored (it holds until this process ends): %s", err)
            self.faults["estop_store"] = {"time": utc_now(), "error": str(err)}
            return False
        self.faults.pop("estop_store", None)
        return True

    def view(self) -> dict[str, Any]:
        """The status fields: latched, why, by whom, since when."""
        on = self.gate.estop_latched and self.last is not None
        return {
            "estop": self.gate.estop_latched,
            "estop_reason": self.gate.estop_reason,
            "estop_by": self.last.by if on else None,
            "estop_since": self.last.at if on else None,
        }

    async def clean_stop(self) -> None:
        try:
            await self.journal.clean_stop()
        except MobikaError as err:
            log.error("shutdown: could not record the clean stop: %s", err)
