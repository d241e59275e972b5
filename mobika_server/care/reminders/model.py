"""Reminder request bodies and the occurrence states."""

from __future__ import annotations

from enum import StrEnum
from typing import Literal

from pydantic import Field, model_validator

from ...api.schemas import Strict
from ...errors import MobikaError
from ...text import Lines

Kind = Literal["medication", "appointment", "drink", "custom"]
LATE_WINDOW = {"medication": 1800.0, "appointment": 900.0, "drink": 3600.0, "custom": 1800.0}  # [s] by kind


class NotFound(MobikaError):
    """No such reminder or occurrence (404)."""


class State(StrEnum):
    SCHEDULED = "scheduled"
    DELIVERING = "delivering"
    SHOWN = "shown"
    CONFIRMED = "confirmed"
    SNOOZED = "snoozed"
    DECLINED = "declined"
    MISSED = "missed"
    ESCALATED = "escalated"
    CANCELED = "canceled"


OPEN = (State.SCHEDULED, State.DELIVERING, State.SHOWN, State.SNOOZED)  # the scheduler still acts on these
ANSWERABLE = {
    "confirm": (State.SCHEDULED, State.DELIVERING, State.SHOWN, State.SNOOZED, State.ESCALATED, State.MISSED),
    "snooze": (State.DELIVERING, State.SHOWN),
    "decline": (State.DELIVERING, State.SHOWN, State.SNOOZED, State.ESCALATED),
    # staff gave the dose themselves: any open or escalated occurrence that is due (a future one is refused)
    "given": (State.SCHEDULED, State.DELIVERING, State.SHOWN, State.SNOOZED, State.ESCALATED, State.MISSED),
}
ANSWER_STATE = {
    "confirm": State.CONFIRMED, "snooze": State.SNOOZED, "decline": State.DECLINED, "given": State.CONFIRMED,
}


class ScheduleBody(Strict):
    start: str = Field(..., max_length=40, description="local date-time, ISO 8601 without offset: 2026-10-25T08:00")
    timezone: str | None = Field(None, max_length=64, description="IANA zone; default: the resident's")
    rrule: str | None = Field(None, max_length=500, description="RFC 5545 RRULE value, e.g. FREQ=DAILY")


class ReminderBody(Strict):
    resident_id: str = Field(..., min_length=1, max_length=64)
    kind: Kind
    title: str = Field(..., min_length=1, max_length=120)
    text: Lines = Field("", max_length=2000, description="what the tablet shows and reads aloud (may hold line feeds)")
    schedule: ScheduleBody
    late_window: float | None = Field(
        None, ge=0, le=86400, description="[s] how late delivery may still start (default by kind: medication 1800)"
    )
    reask_interval: float = Field(120.0, ge=10, le=3600, description="[s] between asks while unanswered")
    reask_count: int = Field(2, ge=0, le=10, description="asks after the first")
    escalate_after: float = Field(
        3600.0, ge=60, le=86400, description="[s] after the due time: not answered by then → escalated"
    )
    needs_confirmation: bool = True

    @model_validator(mode="after")
    def _windows(self) -> ReminderBody:
        if self.late_window is None:
            self.late_window = LATE_WINDOW[self.kind]
        if self.escalate_after < self.late_window:
            raise ValueError(f"escalate_after ({self.escalate_after} s) must not be below late_window ({self.late_window} s)")
        return self


class SnoozeBody(Strict):
    seconds: float | None = Field(None, ge=60, le=7200, description="[s] ask again after this (default [reminders] snooze)")


class GivenBody(Strict):
    at: str | None = Field(
        None, max_length=40,
        description="when it was given: hh:mm today or 2026-12-24T08:40 on the resident's wall clock, or ISO 8601 with"
        " an offset; default now; never in the future",
    )
    by: str | None = Field(
        None, min_length=1, max_length=80,
        description="who gave it, for a device token (a staff login is named by its account)",
    )
