"""A reminders scheduler step's saved states, stored together when the step flushes them (one transaction)."""

from __future__ import annotations

import contextvars
from typing import Any

from .store import Occurrence

SAVE_BATCH = 500  # occurrence states a scheduler step stores per transaction at most
Saved = tuple[Occurrence, str, str, "dict[str, str] | None"]


class StepBatch:
    """The states saved by a scheduler step and not stored yet; ``live`` until the step's last flush."""

    def __init__(self) -> None:
        self.items: list[Saved] = []
        self.views: list[dict[str, Any]] = []  # each occurrence as it was saved, for its 'state' event
        self.live = True


# The batch of the scheduler step running in this task (None: outside a step). A context variable, so a save by
# another task during the step (a delete, an answer waiting for the lock) is stored at once; a task started inside
# the step inherits it, but finds it no longer live after the step and stores at once too.
BATCH: contextvars.ContextVar[StepBatch | None] = contextvars.ContextVar("reminders_batch", default=None)
