"""Small store calls made at about the same time, run together: one trip to the store's thread, one transaction."""

from __future__ import annotations

import asyncio
import sqlite3
from collections.abc import Awaitable, Callable
from typing import Any

MAX_BATCH = 500  # calls in one transaction at most


class Batcher:
    """Queues ``fn(conn, *args)`` calls and runs every one queued by the time the store's thread is free in one
    transaction, each in a savepoint of its own (a failing call is undone alone and its caller gets the error).

    An idle store runs a call at once (the batch is the calls queued while the previous one ran), so a lone call
    waits no longer than through :meth:`Store.call`; under load, N calls cost one thread hop and one commit instead
    of N. For statements that do not manage transactions themselves (no ``with conn``, no BEGIN/COMMIT).
    """

    def __init__(
        self, run: Callable[[Callable[[], Any]], Awaitable[Any]], db: Callable[[], sqlite3.Connection],
        wrap: Callable[[sqlite3.Error], Exception],
    ) -> None:
        self._run, self._db, self._wrap = run, db, wrap
        self._queue: list[tuple[Any, tuple[Any, ...], asyncio.Future[Any]]] = []
        self._flushing: asyncio.Task[None] | None = None
        self.batches = 0
        self.calls = 0

    async def call(self, fn: Any, *args: Any) -> Any:
        fut: asyncio.Future[Any] = asyncio.get_running_loop().create_future()
        self._queue.append((fn, args, fut))
        if self._flushing is None or self._flushing.done():
            self._flushing = asyncio.ensure_future(self._flush())
        return await fut

    async def _flush(self) -> None:
        while self._queue:
            batch, self._queue = self._queue[:MAX_BATCH], self._queue[MAX_BATCH:]
            try:
                results = await self._run(lambda b=batch: self._execute(b))
            except BaseException as err:  # the store is closed or the commit failed: every caller learns it
                for _, _, fut in batch:
                    if not fut.done():
                        fut.set_exception(err)
                if isinstance(err, asyncio.CancelledError):
                    raise
                continue
            self.batches += 1
            self.calls += len(batch)
            for (_, _, fut), (ok, value) in zip(batch, results, strict=True):
                if fut.done():
                    continue
                if ok:
                    fut.set_result(value)
                else:
                    fut.set_exception(self._wrap(value) if isinstance(value, sqlite3.Error) else value)

    def _execute(self, batch: list[tuple[Any, tuple[Any, ...], Any]]) -> list[tuple[bool, Any]]:
        """In the store's thread: every call in one transaction, each in a savepoint."""
        conn = self._db()
        out: list[tuple[bool, Any]] = []
        conn.execute("BEGIN IMMEDIATE")
        try:
            for fn, args, _ in batch:
                conn.execute("SAVEPOINT call")
                try:
                    out.append((True, fn(conn, *args)))
                except Exception as err:  # noqa: BLE001 - handed to that caller, the others go on
                    conn.execute("ROLLBACK TO call")
                    out.append((False, err))
                conn.execute("RELEASE call")
            conn.execute("COMMIT")
        except BaseException:
            if conn.in_transaction:
                conn.execute("ROLLBACK")
            raise
        return out
