"""The [emergencies] section: merging reports, the dialogue's timing, fall detection, the response task."""

from __future__ import annotations

from pydantic import Field, model_validator

from ...config_base import Section


class Bed(Section):
    """A bed's footprint on the map (axis-aligned rectangle): lying there is sleeping, not a fall."""

    name: str = Field(..., min_length=1, max_length=64, description="what the timeline calls it")
    x_min: float = Field(..., ge=-1e4, le=1e4, description="[m] map frame")
    y_min: float = Field(..., ge=-1e4, le=1e4, description="[m] map frame")
    x_max: float = Field(..., ge=-1e4, le=1e4, description="[m] map frame")
    y_max: float = Field(..., ge=-1e4, le=1e4, description="[m] map frame")

    @model_validator(mode="after")
    def _ordered(self) -> Bed:
        if self.x_max <= self.x_min or self.y_max <= self.y_min:
            raise ValueError(f"bed {self.name!r}: x_max/y_max must exceed x_min/y_min")
        return self


class EmergenciesConfig(Section):
    enabled: bool = Field(True, description="false turns emergencies off (no tables, no routes, no task type)")
    answer_timeout: float = Field(30.0, ge=5, le=600, description="[s] 'Do you need help?' waits this long for an answer")
    confirm_timeout: float = Field(20.0, ge=5, le=600, description="[s] 'Are you sure you are fine?' waits this long")
    merge_window: float = Field(
        120.0, ge=0, le=3600, description="[s] reports this close in time (and place) are one event, merged into one emergency"
    )
    merge_distance: float = Field(
        5.0, ge=0, le=50, description="[m] reports this close in place (and time) are merged: a room's size, since a "
        "sensor names the room (its viewpoint) and the detector the spot"
    )
    priority: int = Field(
        200, ge=101, le=1000, description="task priority of the response: above every API task (0-100) and reminders"
    )
    tick: float = Field(0.5, ge=0.1, le=10, description="[s] period of the dialogue timeouts and the fall detector")
    detect_falls: bool = Field(
        False, description="raise a suspected fall for a tracked person lying outside every bed (configure beds first)"
    )
    lying_time: float = Field(
        10.0, ge=1, le=600, description="[s] a person lying outside a bed this long is a suspected fall"
    )
    bed_margin: float = Field(0.3, ge=0, le=2, description="[m] a bed's footprint grown by this (the head on its edge)")
    beds: list[Bed] = Field(default_factory=list, max_length=500, description="bed footprints [m]")
    search_adjacent: int = Field(
        2, ge=0, le=10, description="named locations nearest the place searched after it when nobody is found there"
    )
    search_radius: float = Field(
        4.0, ge=0.5, le=10, description="[m] a lying person (not in a bed) this close to the place or a searched place "
        "is the one to help, when no resident is named"
    )
    lying_fresh: float = Field(
        2.0, ge=0.2, le=60, description="[s] a person (not named by the report) is taken as the one to help only when "
        "seen lying this recently; seen sitting or standing for this long while approached, they are dropped and the "
        "search goes on; after staff resolve an emergency its person's earlier lying no longer counts"
    )
    look_around_speed: float = Field(0.6, ge=0.1, le=1.5, description="[rad/s] turning on the spot at each place searched")
    axis_wait: float = Field(
        15.0, ge=0, le=60, description="[s] beside the person, the dialogue is shown once the tablet axis reports its "
        "move done, or after this long at most"
    )
    reapproach: int = Field(2, ge=0, le=10, description="times the person is searched again when lost while approaching")
    relocalize_wait: float = Field(
        60.0, ge=0.0, le=600.0,
        description="[s] the drive home failed for a lost pose: turn on the spot this long at most, while the global "
        "search relocalizes, then drive home again (0: give the drive home up)",
    )
    home: str = Field("home", min_length=1, max_length=64, description="named location the robot returns to afterwards")
    not_searched: list[str] = Field(
        default_factory=lambda: ["home", "dock"], max_length=50,
        description="named locations that are not rooms (never searched)",
    )
    list_limit: int = Field(500, ge=1, le=100000, description="emergencies GET /emergencies returns at most")
