"""An emergency as stored and shown: kinds, states, the report body, and which reports are one event (pure)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Literal

from pydantic import Field

from ...api.schemas import LOCATION_NAME, Strict


class State(StrEnum):
    REPORTED = "reported"
    DISPATCHED = "dispatched"
    SEARCHING = "searching"
    ARRIVED = "arrived"
    ASKING = "asking"
    HELP_CALLED = "help_called"
    STAFF_ON_SITE = "staff_on_site"
    RESOLVED = "resolved"
    NOBODY_FOUND = "nobody_found"
    CANCELED = "canceled"


CLOSED = frozenset({State.RESOLVED, State.NOBODY_FOUND, State.CANCELED})
LOOKING = frozenset({State.DISPATCHED, State.SEARCHING})  # the response on its way to the person or searching


class LocationPlace(Strict):
    location: str = Field(..., pattern=LOCATION_NAME, description="a named location")


class PointPlace(Strict):
    x: float = Field(..., ge=-1e4, le=1e4, description="[m] map frame")
    y: float = Field(..., ge=-1e4, le=1e4, description="[m] map frame")


class EmergencyBody(Strict):
    """A report: from a stationary sensor, the detector, the tablet's help button or an operator."""

    kind: Literal["fall", "help", "sensor"]
    source: str = Field(..., min_length=1, max_length=100, description="which sensor, detector or device reports")
    place: LocationPlace | PointPlace | None = Field(None, description='{"location": name} or {"x": m, "y": m}')
    resident_id: str | None = Field(None, min_length=1, max_length=64)
    stamp: float | None = Field(None, ge=0, le=1e11, description="[s] UNIX time of the event (default: now)")


class AnswerBody(Strict):
    answer: Literal["yes", "no"]


@dataclass
class Emergency:
    """One event, however many reports it got; ``xy`` is where it happened on the map [m], when known."""

    id: str
    kind: str
    source: str
    resident_id: str | None
    place: dict[str, Any] | None
    created: float
    state: State = State.REPORTED
    xy: tuple[float, float] | None = None
    alert_id: str | None = None
    task_id: str | None = None
    dialogue: dict[str, Any] | None = None
    timeline: list[dict[str, Any]] = field(default_factory=list)
    paged: bool = False  # staff were paged at the report (a stationary sensor): later findings add to that alert

    @property
    def closed(self) -> bool:
        return self.state in CLOSED

    def view(self, now: float) -> dict[str, Any]:
        dialogue = None
        if self.dialogue is not None:
            left = max(0.0, self.dialogue["deadline"] - now) if self.dialogue["state"] in ("asking", "confirming") else 0.0
            dialogue = {**self.dialogue, "seconds_left": round(left, 1)}
        return {
            "id": self.id, "kind": self.kind, "source": self.source, "resident_id": self.resident_id,
            "place": self.place, "created": self.created, "state": self.state.value, "dialogue": dialogue,
            "alert_id": self.alert_id, "task_id": self.task_id, "timeline": list(self.timeline),
        }


def same_event(
    e: Emergency, stamp: float, xy: tuple[float, float] | None, resident_id: str | None, window: float, distance: float
) -> bool:
    """Whether a report at ``stamp`` [s], ``xy`` [m] about ``resident_id`` is the open emergency ``e`` again: about
    the same resident or within ``distance`` [m] of it, and either while its robot is still on the way or searching
    (LOOKING: someone reported lying there is whom it looks for, however long the search takes) or within
    ``window`` [s] of its latest report or of the robot's arrival beside the person (a resident still lying while
    staff are on their way or with them is seen again and again)."""
    if e.closed or stamp < e.created - window:
        return False
    if e.state not in LOOKING and stamp > _latest_sign(e) + window:
        return False
    if resident_id is not None and e.resident_id is not None:
        return resident_id == e.resident_id
    return xy is not None and e.xy is not None and math.hypot(xy[0] - e.xy[0], xy[1] - e.xy[1]) <= distance


def _latest_sign(e: Emergency) -> float:
    """The latest report of ``e`` (its first or a merged one) or arrival of its robot beside the person [s]."""
    merged = (x["detail"].get("stamp", e.created) for x in e.timeline if x["event"] == "merged")
    arrived = (x["t"] for x in e.timeline if x["event"] == "arrived")
    return max([e.created, *merged, *arrived])
