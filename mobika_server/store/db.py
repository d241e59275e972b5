"""SQLite (WAL) store; every call runs in one worker thread so the event loop never blocks on disk."""

from __future__ import annotations

import asyncio
import json
import logging
import sqlite3
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from ..errors import StoreError
from ..messages import Pose2D
from .batch import Batcher
from .files import BACKUPS, backup_path, private_dir, private_file, rotate_backup

log = logging.getLogger(__name__)
BACKUP_EVERY = 3600.0  # [s] at start, a new backup unless the newest is younger than this

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS last_pose (
    id INTEGER PRIMARY KEY CHECK (id = 1),
    x REAL NOT NULL, y REAL NOT NULL, theta REAL NOT NULL,
    saved_at TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS component_schema (name TEXT PRIMARY KEY, version INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS locations (
    name TEXT PRIMARY KEY,
    x REAL NOT NULL, y REAL NOT NULL, theta REAL NOT NULL,
    updated_at TEXT NOT NULL
);
"""
SCHEMA_VERSION = "1"
CORE_TABLES = ("meta", "last_pose", "component_schema", "locations")
INIT_HINT = "start once with --init-store to begin with an empty store"


def _explain(path: Path, err: sqlite3.DatabaseError) -> str:
    """One line for the operator: what is wrong with the database file and what to do."""
    text = str(err)
    if "readonly" in text or "unable to open" in text or "disk I/O" in text:
        return f"{path}: cannot write ({text}): the data folder and file must be writable by the robot's user"
    return (
        f"{path}: not a usable database ({text}): move it aside and copy the newest backup "
        f"{backup_path(path, 1).name} in its place (README: 'Recovering the store')"
    )


def _new_store(path: Path, init: bool) -> bool:
    """Whether ``_open`` makes a new store: for a missing file only on a first run (no backups beside it) or with
    ``init``; a 0-byte file (without a write-ahead log) only with ``init`` (StoreError naming the file and what to
    do otherwise)."""
    restore = f"copy the newest backup {backup_path(path, 1).name} in its place (README: 'Recovering the store')"
    if not path.exists():
        backups = [backup_path(path, n).name for n in range(1, BACKUPS + 1) if backup_path(path, n).exists()]
        if backups and not init:
            raise StoreError(
                f"{path}: missing, but its backups {', '.join(backups)} are there: {restore}, or {INIT_HINT}"
            )
        return True
    wal = path.with_name(path.name + "-wal")
    if path.stat().st_size == 0 and not (wal.exists() and wal.stat().st_size > 0):  # SQLite may rebuild it from a WAL
        if not init:
            raise StoreError(f"{path}: the file is empty (0 bytes: truncated by a crash or a full disk?): {restore}, "
                             f"or {INIT_HINT}")
        return True
    return False


def _missing_tables(conn: sqlite3.Connection) -> list[str]:
    have = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    return [t for t in CORE_TABLES if t not in have]


def _statements(script: str) -> list[str]:
    """Split an SQL script into complete statements (so a migration runs inside one transaction)."""
    out, buf = [], ""
    for line in script.splitlines(keepends=True):
        buf += line
        if sqlite3.complete_statement(buf):
            out.append(buf.strip())
            buf = ""
    if buf.strip():
        raise sqlite3.ProgrammingError(f"incomplete SQL statement in migration: {buf.strip()[:80]!r}")
    return out


def utc_now() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


class Store:
    """The robot's database. ``open()`` creates (see :func:`_new_store`) or migrates it; ``close()`` is idempotent.
    ``init``: make an empty store in a 0-byte or table-less file, or in place of a lost one (--init-store)."""

    def __init__(self, path: Path, init: bool = False) -> None:
        self.path = path
        self.init = init
        self._conn: sqlite3.Connection | None = None
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="store")
        # a thread and connection of their own for the e-stop latch: it never queues behind the components' work
        self._urgent_pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="store-urgent")
        self._urgent_conn: sqlite3.Connection | None = None
        self._batcher = Batcher(self._run, self._db, self._error)

    def _error(self, err: sqlite3.Error) -> StoreError:
        return StoreError(f"{self.path}: {err}")

    async def _run(self, fn: Any, *args: Any) -> Any:
        loop = asyncio.get_running_loop()
        try:
            return await loop.run_in_executor(self._pool, fn, *args)
        except sqlite3.Error as err:
            raise self._error(err) from err

    async def call(self, fn: Any, *args: Any) -> Any:
        """Run ``fn(conn, *args)`` in the store's thread (a component's own queries); sqlite errors become StoreError."""
        return await self._run(lambda: fn(self._db(), *args))

    def _urgent_db(self) -> sqlite3.Connection:
        if self._conn is None:
            raise sqlite3.ProgrammingError("store is not open")
        if self._urgent_conn is None:
            conn = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
            conn.execute("PRAGMA busy_timeout=2000")
            self._urgent_conn = conn
        return self._urgent_conn

    async def urgent(self, fn: Any, *args: Any) -> Any:
        """As :meth:`call`, in a thread and connection of their own (the same file): a few small writes that must
        not wait behind the queries queued for the store's thread (the e-stop latch). SQLite still takes one writer
        at a time: a transaction of the store's thread under way is waited for (``busy_timeout``, 2 s)."""
        loop = asyncio.get_running_loop()
        try:
            return await loop.run_in_executor(self._urgent_pool, lambda: fn(self._urgent_db(), *args))
        except sqlite3.Error as err:
            raise self._error(err) from err

    async def batch(self, fn: Any, *args: Any) -> Any:
        """As :meth:`call`, run together with the other batched calls made meanwhile, in one transaction (see
        :class:`~mobika_server.store.batch.Batcher`); for ``fn`` that do not manage transactions themselves."""
        return await self._batcher.call(fn, *args)

    def _migrate(self, name: str, scripts: Sequence[str]) -> int:
        conn = self._db()
        row = conn.execute("SELECT version FROM component_schema WHERE name = ?", (name,)).fetchone()
        done = 0 if row is None else row[0]
        if done > len(scripts):
            raise sqlite3.DatabaseError(f"tables of {name!r} are at version {done}, newer than this program ({len(scripts)})")
        for version, script in enumerate(scripts[done:], start=done + 1):
            conn.execute("BEGIN IMMEDIATE")
            try:
                for statement in _statements(script):
                    conn.execute(statement)
                conn.execute(
                    "INSERT INTO component_schema(name, version) VALUES (?, ?) "
                    "ON CONFLICT(name) DO UPDATE SET version=excluded.version",
                    (name, version),
                )
                conn.execute("COMMIT")
            except BaseException:
                conn.execute("ROLLBACK")
                raise
        return len(scripts)

    async def migrate(self, name: str, scripts: Sequence[str]) -> int:
        """Bring component ``name``'s tables to ``len(scripts)``: each script runs once, in order, in a transaction."""
        return await self._run(self._migrate, name, tuple(scripts))

    def _open(self) -> None:
        try:
            private_dir(self.path.parent)
            new = _new_store(self.path, self.init)
            private_file(self.path)
        except OSError as err:
            raise StoreError(f"{self.path}: cannot create the data folder or file ({err.strerror or err})") from err
        try:
            conn = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
        except sqlite3.Error as err:
            raise StoreError(f"{self.path}: cannot open ({err})") from err
        try:
            created = self._prepare(conn, new or self.init)
        except sqlite3.DatabaseError as err:
            conn.close()
            raise StoreError(_explain(self.path, err)) from err
        except StoreError:
            conn.close()
            raise
        if created:
            log.warning("%s: made a new, empty store%s", self.path, " (--init-store)" if self.init else "")
        self._conn = conn
        newest = backup_path(self.path, 1)
        if not newest.exists() or time.time() - newest.stat().st_mtime > BACKUP_EVERY:
            try:
                rotate_backup(conn, self.path)
            except (OSError, sqlite3.Error) as err:
                log.warning("%s: backup failed: %s", self.path, err)

    def _prepare(self, conn: sqlite3.Connection, create: bool) -> bool:
        """Check the file, set it up, make the store's tables where ``create`` allows: whether it made any."""
        check = conn.execute("PRAGMA quick_check").fetchone()
        if check is None or check[0] != "ok":
            raise sqlite3.DatabaseError(f"integrity check failed: {check[0] if check else 'no answer'}")
        missing = _missing_tables(conn)
        if missing and not create:
            raise StoreError(
                f"{self.path}: a database without the store's tables ({', '.join(missing)} missing): copy the newest "
                f"backup {backup_path(self.path, 1).name} in its place (README: 'Recovering the store'), or {INIT_HINT}"
            )
        conn.execute("PRAGMA journal_mode=WAL")
        conn.execute("PRAGMA synchronous=NORMAL")
        conn.execute("PRAGMA busy_timeout=2000")
        conn.executescript(SCHEMA)
        row = conn.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone()
        if row is None:
            conn.execute("INSERT INTO meta(key, value) VALUES ('schema_version', ?)", (SCHEMA_VERSION,))
        elif row[0] != SCHEMA_VERSION:
            raise sqlite3.DatabaseError(f"schema version {row[0]} is not supported (expected {SCHEMA_VERSION})")
        return bool(missing)

    @classmethod
    def check(cls, path: Path, init: bool = False) -> None:
        """Open and close the store in this thread (start-up preflight): StoreError names the file and the cause."""
        store = cls(path, init)
        try:
            store._open()
        finally:
            store._close()
            store._pool.shutdown(wait=False)
            store._urgent_pool.shutdown(wait=False)

    async def open(self) -> None:
        await self._run(self._open)

    def _db(self) -> sqlite3.Connection:
        if self._conn is None:
            raise sqlite3.ProgrammingError("store is not open")
        return self._conn

    def _save_pose(self, pose: Pose2D, saved_at: str) -> None:
        self._db().execute(
            "INSERT INTO last_pose(id, x, y, theta, saved_at) VALUES (1, ?, ?, ?, ?) "
            "ON CONFLICT(id) DO UPDATE SET x=excluded.x, y=excluded.y, theta=excluded.theta, saved_at=excluded.saved_at",
            (pose.x, pose.y, pose.theta, saved_at),
        )

    async def save_pose(self, pose: Pose2D) -> None:
        await self._run(self._save_pose, pose, utc_now())

    def _load_pose(self) -> tuple[Pose2D, str] | None:
        row = self._db().execute("SELECT x, y, theta, saved_at FROM last_pose WHERE id = 1").fetchone()
        return None if row is None else (Pose2D(row[0], row[1], row[2]), row[3])

    async def load_pose(self) -> tuple[Pose2D, str] | None:
        """The last saved pose and when it was saved (UTC ISO-8601), or None."""
        return await self._run(self._load_pose)

    def _put_location(self, name: str, pose: Pose2D, updated_at: str) -> None:
        self._db().execute(
            "INSERT INTO locations(name, x, y, theta, updated_at) VALUES (?, ?, ?, ?, ?) "
            "ON CONFLICT(name) DO UPDATE SET x=excluded.x, y=excluded.y, theta=excluded.theta, "
            "updated_at=excluded.updated_at",
            (name, pose.x, pose.y, pose.theta, updated_at),
        )

    async def put_location(self, name: str, pose: Pose2D) -> str:
        """Create or replace a named location; returns its timestamp."""
        now = utc_now()
        await self._run(self._put_location, name, pose, now)
        return now

    def _locations(self) -> dict[str, tuple[Pose2D, str]]:
        rows = self._db().execute("SELECT name, x, y, theta, updated_at FROM locations ORDER BY name").fetchall()
        return {r[0]: (Pose2D(r[1], r[2], r[3]), r[4]) for r in rows}

    async def locations(self) -> dict[str, tuple[Pose2D, str]]:
        return await self._run(self._locations)

    def _delete_location(self, name: str) -> bool:
        return self._db().execute("DELETE FROM locations WHERE name = ?", (name,)).rowcount > 0

    async def delete_location(self, name: str) -> bool:
        return await self._run(self._delete_location, name)

    def _set_meta(self, key: str, value: Any) -> None:
        self._db().execute(
            "INSERT INTO meta(key, value) VALUES (?, ?) ON CONFLICT(key) DO UPDATE SET value=excluded.value",
            (key, json.dumps(value)),
        )

    async def set_meta(self, key: str, value: Any) -> None:
        await self._run(self._set_meta, key, value)

    def _close(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None

    def _close_urgent(self) -> None:
        if self._urgent_conn is not None:
            self._urgent_conn.close()
            self._urgent_conn = None

    async def close(self) -> None:
        if self._urgent_conn is not None:
            await asyncio.get_running_loop().run_in_executor(self._urgent_pool, self._close_urgent)
        self._urgent_pool.shutdown(wait=False)
        if self._conn is not None:
            await self._run(self._close)
        self._pool.shutdown(wait=False)
