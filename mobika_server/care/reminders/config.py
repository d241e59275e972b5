"""The [reminders] section: scheduler period, delivery priority, search and snooze timings."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ...config_base import Section

Level = Literal["none", "info", "warning", "critical"]


class DeclinedAlerts(Section):
    """The alert a declined reminder raises, by reminder kind ('none': the decline is only stored)."""

    medication: Level = Field("warning", description="severity of a declined medication (a dose not taken)")
    appointment: Level = Field("info", description="severity of a declined appointment (staff may rearrange it)")
    drink: Level = Field("none", description="severity of a declined drink")
    custom: Level = Field("none", description="severity of a declined custom reminder")


class RemindersConfig(Section):
    enabled: bool = Field(True, description="false turns reminders off (no tables, no routes, no task type)")
    tick: float = Field(1.0, ge=0.1, le=60, description="[s] period at which due occurrences are looked at")
    horizon: float = Field(
        86400.0, ge=600, le=7 * 86400, description="[s] occurrences are stored (as 'scheduled') this far ahead"
    )
    expand_batch: int = Field(
        200, ge=1, le=10000, description="reminders expanded into occurrences per store transaction (a batch runs "
        "in the store's thread; the loop goes on between batches)"
    )
    priority: int = Field(
        40, ge=0, le=100, description="task priority of a delivery: below the default 50, so an emergency preempts it"
    )
    search_retry: float = Field(
        600.0, ge=10, le=7200, description="[s] a resident not found is searched for again after this (within the late window)"
    )
    look_around_speed: float = Field(0.6, ge=0.1, le=1.5, description="[rad/s] turning on the spot at each place searched")
    reapproach: int = Field(2, ge=0, le=10, description="times the person is searched again when lost while approaching")
    axis_wait: float = Field(
        15.0, ge=0, le=60, description="[s] at the resident, the reminder is shown once the tablet axis reports its "
        "move done, or after this long at most"
    )
    snooze: float = Field(600.0, ge=60, le=7200, description="[s] 'later' asks again after this")
    max_reminders: int = Field(20000, ge=1, le=1_000_000, description="reminders at most")
    import_budget: float = Field(
        10.0, ge=1, le=120, description="[s] wall time an .ics import may take to parse and expand (then it is killed)"
    )
    import_max_events: int = Field(
        500, ge=1, le=5000, description="events (instances of recurring ones counted) an .ics import may hold at most"
    )
    list_limit: int = Field(2000, ge=1, le=100000, description="occurrences GET /reminders/occurrences returns at most")
    declined: DeclinedAlerts = Field(
        default_factory=DeclinedAlerts, description="alert kind 'reminder_declined' per reminder kind ([reminders.declined])"
    )
