"""Reminders after a restart: a delivery the old process was making is asked again, now."""

from __future__ import annotations

from typing import Any

from . import rows
from .model import State
from .store import active


async def recover(comp: Any) -> None:
    """Take up the occurrences whose delivery ended with the old process (delivering, or shown and waiting for an
    answer): each is scheduled again at once (snoozed if it had been asked), its history saying so. The waiting ones
    (scheduled, snoozed) stay in the store until their time comes; nothing else is read."""
    occs = await comp.core.store.call(active)
    ids = sorted({o.reminder_id for o in occs})
    comp._reminders.update(await comp.core.store.call(rows.many, ids, comp._zones()))
    now = comp.core.epoch_now()
    taken = []
    for occ in occs:
        reminder = comp._reminders.get(occ.reminder_id)
        if reminder is None or (occ.state is State.SHOWN and not reminder["needs_confirmation"]):
            continue  # shown without a confirmation to wait for is where it ended
        detail = "delivery interrupted by a restart" if occ.state is State.DELIVERING else (
            f"shown (ask {occ.asks}) and unanswered when a restart interrupted it: asked again")
        occ.state = State.SCHEDULED if occ.asks == 0 else State.SNOOZED
        taken.append((occ, detail, None))
    comp.stats["recovered"] += len(taken)
    await comp._save_all(taken, now, "restart", next_at=now)
