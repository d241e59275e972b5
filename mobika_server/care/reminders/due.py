"""What the reminders scheduler holds: the occurrences being acted on, and two wake-up times for all the rest.

Everything else stays in the store: each reminder's next due time (expanded into occurrences in background
batches once it comes within the horizon) and the waiting occurrences (scheduled, snoozed), read in a batch when
their time comes. Memory and start-up do not grow with the number of reminders.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Iterable
from typing import Any

from . import rows
from .expand import expand_due
from .model import State
from .store import Occurrence, cancel_waiting, due_waiting, first_waiting

log = logging.getLogger(__name__)
TAKE = 500  # waiting occurrences taken from the store per scheduler tick at most
PUBLISH_CHUNK = 25  # 'state' events published between two yields to the loop (each subscriber takes them up)
ACT_CHUNK = 20  # occurrences a scheduler step acts on between two yields to the loop (~150 us each)


async def publish_states(core: Any, views: Iterable[dict[str, Any]]) -> None:
    """One 'state' event per occurrence view (made as it is published), yielding every PUBLISH_CHUNK events."""
    for i, view in enumerate(views):
        core.publish("reminders", {"event": "state", "occurrence": view})
        if i % PUBLISH_CHUNK == PUBLISH_CHUNK - 1:
            await asyncio.sleep(0)


def _expansion(
    c: Any, until: float, limit: int, zones: dict[str, str], at: float, only: str | None, held: list[int]
) -> tuple[list[Occurrence], int, float | None, float | None]:
    occs, n = expand_due(c, until, limit, zones, at, only)
    return occs, n, rows.first_due(c), first_waiting(c, held)


def _take(c: Any, t: float, limit: int, held: list[int]) -> tuple[list[Occurrence], float | None]:
    return due_waiting(c, t, limit, held), first_waiting(c, held)


class Due:
    """The lazy state of the reminders component (mixed into :class:`Reminders`)."""

    core: Any
    cfg: Any
    residents: Any
    _open: dict[int, Occurrence]
    _reminders: dict[str, dict[str, Any]]
    _save: Any

    def _init_due(self) -> None:
        self._next_expand: float | None = None  # the earliest next due time of a reminder [UNIX s] (-1: unknown)
        self._next_waiting: float | None = None  # the earliest next_at of a waiting occurrence not held [UNIX s]
        self._expanding = asyncio.Lock()  # one writer of reminders' cursors at a time (expansion, create, edit)

    def _zones(self) -> dict[str, str]:
        return {r["id"]: r["timezone"] for r in self.residents.all()}

    async def _load_wakes(self) -> None:
        self._next_expand = await self.core.store.call(rows.first_due)
        self._next_waiting = await self.core.store.call(first_waiting, list(self._open))

    def _waiting_at(self, t: float) -> None:
        self._next_waiting = t if self._next_waiting is None else min(self._next_waiting, t)

    async def _run_expansion(self) -> None:
        """The background job: expand the reminders coming within the horizon, a batch at a time, from when every
        component has started (before, the store's thread is the start-up's)."""
        await self.core.started()
        while True:
            await self._expand()
            await self.core.sleep(self.cfg.tick)

    async def _expand(self, only: str | None = None) -> None:
        """Store every occurrence up to now + horizon (of reminder ``only``, else of all due), batch by batch."""
        while True:
            t = self.core.epoch_now()
            until = t + self.cfg.horizon
            if only is None and (self._next_expand is None or self._next_expand > until):
                return
            async with self._expanding:
                occs, n, self._next_expand, self._next_waiting = await self.core.store.call(
                    _expansion, until, 1 if only else self.cfg.expand_batch, self._zones(), t, only, list(self._open)
                )
            await publish_states(self.core, (occ.view() for occ in occs))
            if only is not None or n < self.cfg.expand_batch:
                return

    async def _take_due(self, t: float) -> None:
        """Waiting occurrences whose time came by ``t`` are taken from the store to be acted on (with their
        reminders); one whose reminder is gone is canceled."""
        if self._next_waiting is None or self._next_waiting > t:
            return
        occs, self._next_waiting = await self.core.store.call(_take, t, TAKE, list(self._open))
        await self._hold_reminders({o.reminder_id for o in occs})
        for occ in occs:
            if occ.reminder_id in self._reminders:
                self._open[occ.id] = occ
            else:  # its reminder was deleted by a run that stopped before it canceled this one
                occ.state = State.CANCELED
                await self._save(occ, t, "scheduler", "its reminder was deleted")

    async def _hold_reminders(self, rids: set[str]) -> None:
        missing = sorted(r for r in rids if r not in self._reminders)
        if missing:
            self._reminders.update(await self.core.store.call(rows.many, missing, self._zones()))

    def _trim_reminders(self) -> None:
        """Keep only the reminders of the occurrences held (plus a few), so the cache does not grow."""
        if len(self._reminders) > 4 * len(self._open) + 64:
            held = {o.reminder_id for o in self._open.values()}
            self._reminders = {rid: r for rid, r in self._reminders.items() if rid in held}

    async def _cancel_stored(self, rid: str, after: float | None, why: str, by: str) -> None:
        """Cancel the reminder's waiting occurrences in the store that are not held (see ``cancel_waiting``)."""
        t = self.core.epoch_now()
        canceled = await self.core.store.call(cancel_waiting, rid, after, list(self._open), t, by, why)
        await publish_states(self.core, (occ.view() for occ in canceled))
