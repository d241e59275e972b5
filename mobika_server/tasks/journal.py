"""Unfinished motion tasks on disk, so that a task accepted before a crash is recorded as interrupted, never lost."""

from __future__ import annotations

import asyncio
import json
import logging
import sqlite3
from typing import Any

from ..store.db import Store
from .model import Reason, Task, TaskState

log = logging.getLogger(__name__)
NAME = "task_journal"
MIGRATIONS = ("CREATE TABLE open_tasks (id TEXT PRIMARY KEY, record TEXT NOT NULL);",)


def _record(task: Task) -> str:
    return json.dumps({
        "type": task.type, "params": task.params, "priority": task.priority, "state": task.state.value,
        "created_at": task.created_at, "started_at": task.started_at, "by": task.by,
    })


def _write(conn: sqlite3.Connection, task_id: str, record: str | None) -> None:
    if record is None:
        conn.execute("DELETE FROM open_tasks WHERE id = ?", (task_id,))
    else:
        conn.execute(
            "INSERT INTO open_tasks(id, record) VALUES (?, ?) ON CONFLICT(id) DO UPDATE SET record=excluded.record",
            (task_id, record),
        )


def _take_all(conn: sqlite3.Connection) -> list[tuple[str, str]]:
    rows = conn.execute("SELECT id, record FROM open_tasks ORDER BY rowid").fetchall()
    conn.execute("DELETE FROM open_tasks")
    return [(r[0], r[1]) for r in rows]


def interrupted(task_id: str, record: str) -> Task | None:
    """The task a stored record describes, ended as 'interrupted by restart' (None for an unreadable record)."""
    try:
        d = json.loads(record)
        was = TaskState(d["state"])
        task = Task(d["type"], dict(d["params"]), int(d["priority"]), task_id, was, created_at=d["created_at"],
                    started_at=d.get("started_at"), by=d.get("by"))
    except (ValueError, KeyError, TypeError) as err:
        log.error("task %s in the journal is unreadable (%s): dropped", task_id, err)
        return None
    task.finish(TaskState.CANCELED, Reason.INTERRUPTED, f"was {was.value} when the daemon stopped")
    return task


class TaskJournal:
    """Mirrors every task that is not final into the store, in the order the task events happen."""

    def __init__(self, store: Store) -> None:
        self.store = store
        self._pending: set[asyncio.Future[Any]] = set()
        self._loop: asyncio.AbstractEventLoop | None = None
        self.write_errors = 0

    async def open(self) -> list[Task]:
        """Bring the table up to date; the tasks the previous process left unfinished, ended as interrupted."""
        self._loop = asyncio.get_running_loop()
        await self.store.migrate(NAME, MIGRATIONS)
        rows = await self.store.call(_take_all)
        return [t for t in (interrupted(i, r) for i, r in rows) if t is not None]

    def record(self, task: Task) -> None:
        """Write (or, once final, delete) ``task``'s record; writes run in call order on the store's thread.

        Callable from outside the loop too (a lockstep runner submits between its steps): the write is a task of
        the robot's loop and runs when the loop does. Batched: a scheduler step that queues hundreds of deliveries
        makes one trip to the store's thread, not one each."""
        if self._loop is None:
            raise RuntimeError("the task journal is not open")
        fut = self._loop.create_task(self.store.batch(_write, task.id, None if task.state.final else _record(task)))
        self._pending.add(fut)
        fut.add_done_callback(self._done)

    def _done(self, fut: asyncio.Future[Any]) -> None:
        self._pending.discard(fut)
        err = None if fut.cancelled() else fut.exception()
        if err is not None:
            self.write_errors += 1
            log.error("the task journal could not be written: %s", err)

    async def flush(self) -> None:
        """Wait until every record written so far is in the store (a task is answered only once it is)."""
        if self._pending:
            await asyncio.gather(*list(self._pending), return_exceptions=True)
