"""Owns every background task: restarts a crashed one with exponential backoff and reports it."""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field

log = logging.getLogger(__name__)


@dataclass
class TaskRecord:
    """Diagnostics of one supervised task."""

    name: str
    factory: Callable[[], Awaitable[None]]
    restart: bool
    state: str = "starting"
    stopping: bool = False
    restarts: int = 0
    last_error: str | None = None
    last_error_at: float | None = None
    task: asyncio.Task[None] | None = field(default=None, repr=False)

    def as_dict(self) -> dict[str, object]:
        return {
            "state": self.state,
            "restarts": self.restarts,
            "last_error": self.last_error,
            "last_error_at": self.last_error_at,
        }


class Supervisor:
    """Starts named tasks, restarts them on failure (backoff ``min_backoff``..``max_backoff`` [s]), stops them in reverse."""

    def __init__(self, min_backoff: float = 0.2, max_backoff: float = 10.0, healthy_after: float = 30.0) -> None:
        self.min_backoff, self.max_backoff, self.healthy_after = min_backoff, max_backoff, healthy_after
        self._records: dict[str, TaskRecord] = {}

    def spawn(self, name: str, factory: Callable[[], Awaitable[None]], restart: bool = True) -> None:
        """Run ``factory()`` as task ``name``; if it raises (or returns, when ``restart``), run it again. The name of
        a task that has ended (a one-shot job done or failed) may be used again."""
        old = self._records.get(name)
        if old is not None and (old.task is None or not old.task.done()):
            raise ValueError(f"task {name!r} already supervised")
        self._records.pop(name, None)  # a new run goes last: stop_all stops newest first
        rec = TaskRecord(name, factory, restart)
        self._records[name] = rec
        rec.task = asyncio.get_running_loop().create_task(self._guard(rec), name=name)

    async def _guard(self, rec: TaskRecord) -> None:
        loop = asyncio.get_running_loop()
        backoff = self.min_backoff
        while not rec.stopping:
            started = loop.time()
            rec.state = "running"
            try:
                await rec.factory()
                if not rec.restart:
                    rec.state = "done"
                    return
                rec.last_error = "task returned unexpectedly"
            except asyncio.CancelledError:
                rec.state = "stopped"
                raise
            except Exception as err:  # noqa: BLE001 - a supervisor must survive any task failure
                rec.last_error = f"{type(err).__name__}: {err}"
                log.warning("task %s failed: %s", rec.name, rec.last_error, exc_info=err)
                if not rec.restart:
                    rec.state = "failed"
                    rec.last_error_at = time.time()
                    return
            rec.last_error_at = time.time()
            if rec.stopping:
                rec.state = "stopped"
                return
            if loop.time() - started > self.healthy_after:
                backoff = self.min_backoff
            rec.state = "restarting"
            rec.restarts += 1
            await asyncio.sleep(backoff)
            backoff = min(self.max_backoff, backoff * 2.0)

    async def stop(self, name: str, timeout: float = 0.5) -> None:
        """Cancel one task and wait for it at most ``timeout`` [s]."""
        rec = self._records.get(name)
        if rec is None or rec.task is None or rec.task.done():
            return
        rec.stopping = True
        rec.task.cancel()
        done, _ = await asyncio.wait({rec.task}, timeout=timeout)
        if not done:
            rec.state = "abandoned"
            log.error("task %s did not stop within %.2f s", name, timeout)

    async def stop_all(self, timeout: float = 0.5) -> None:
        """Stop every task, newest first."""
        for name in reversed(list(self._records)):
            await self.stop(name, timeout)

    def report(self) -> dict[str, dict[str, object]]:
        return {name: rec.as_dict() for name, rec in self._records.items()}

    def names(self) -> list[str]:
        return list(self._records)
