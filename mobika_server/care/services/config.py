"""The [services] section: the guide's gap band, speeds and patience; transport and drinks-round timeouts."""

from __future__ import annotations

from pydantic import Field, model_validator

from ...config_base import Section


class GuideConfig(Section):
    """[services.guide]: how the robot leads a person at their pace (the person walks behind it)."""

    gap_min: float = Field(1.0, ge=0.5, le=3.0, description="[m] nearer than this the robot draws ahead faster")
    gap_max: float = Field(1.8, ge=0.8, le=5.0, description="[m] farther than this the robot stops and waits")
    max_speed: float = Field(0.5, gt=0.05, le=1.0, description="[m/s] the robot never leads faster than this")
    min_speed: float = Field(
        0.05, ge=0.0, le=0.3, description="[m/s] crawl speed through a door or narrow hall (it does not wait inside)"
    )
    gain: float = Field(
        1.5, gt=0.0, le=5.0, description="[1/s] speed added per metre the gap is below its middle (1.5: a follower "
        "held back at 1.2 m lets the robot go 0.3 m/s faster than they walk now, so it reaches their pace quickly)"
    )
    speed_window: float = Field(
        1.5, ge=0.2, le=10, description="[s] the follower's speed is their displacement over this long"
    )
    speed_smoothing: float = Field(
        0.2, gt=0.0, le=1.0, description="weight of a new observation in the person's speed estimate (EMA)"
    )
    pace_memory: float = Field(
        10.0, ge=0, le=60, description="[s] the fastest the follower walked this long ago still counts as their pace "
        "while they keep up (gap at most the band's middle): a turn on the spot, where they stand too, does not make "
        "the robot start again from their standing speed; 0: only their current speed counts"
    )
    cruise: float | None = Field(
        0.5, gt=0.05, le=1.5, description="[m/s] navigation's cruise while leading (where the path is clear; the "
        "pace cap and navigation's slowdowns near walls and on curves still apply), at most [robot] max_linear; "
        "unset: navigation's [controller] desired_linear"
    )
    lost_grace: float = Field(
        3.0, ge=0.5, le=30, description="[s] the person unseen this long counts as lost: the robot stops and turns "
        "to look where they were last seen"
    )
    reask_interval: float = Field(10.0, ge=2, le=120, description="[s] while lost, 'Please follow me' again this often")
    lost_timeout: float = Field(
        60.0, ge=5, le=900, description="[s] lost this long in one go: the guide fails 'person lost' (staff alerted "
        "when the person was last seen elsewhere than the destination or their room)"
    )
    expected_radius: float = Field(
        2.0, ge=0.3, le=10, description="[m] a follower lost this near the destination or their room is where they "
        "were going or live: no 'resident_left' alert; lost anywhere else, staff are alerted"
    )
    ask_wait: float = Field(3.0, ge=0, le=30, description="[s] after 'Please follow me', before the robot sets off")
    narrow_cost: int = Field(
        120, ge=1, le=252, description="costmap cost at the robot's centre from which it counts as inside a door or "
        "narrow hall: there it goes on at min_speed rather than waiting, and waits beyond"
    )
    face_tolerance_deg: float = Field(10.0, gt=0, le=90, description="[deg] on arrival, turned to face the person")
    face_timeout: float = Field(8.0, gt=0, le=60, description="[s] on arrival, turning to face them at most this long")
    turn_speed: float = Field(0.8, gt=0.05, le=1.5, description="[rad/s] largest turn rate while looking for them")
    priority: int = Field(50, ge=0, le=100, description="task priority (an emergency's response, 200, preempts it)")

    @model_validator(mode="after")
    def _band(self) -> GuideConfig:
        if self.gap_min >= self.gap_max:
            raise ValueError(f"gap_min ({self.gap_min} m) must be below gap_max ({self.gap_max} m)")
        return self


class TransportConfig(Section):
    """[services.transport]: fetch and carry, and the drinks round."""

    load_timeout: float = Field(120.0, ge=10, le=1800, description="[s] at the pickup, waiting for 'loaded'")
    take_timeout: float = Field(90.0, ge=10, le=1800, description="[s] at the recipient, waiting for 'taken'")
    reask_interval: float = Field(30.0, ge=5, le=600, description="[s] the kiosk asks again this often while waiting")
    offer_timeout: float = Field(45.0, ge=5, le=600, description="[s] drinks round: one resident's answer at most")
    look_around_speed: float = Field(0.6, ge=0.1, le=1.5, description="[rad/s] turning at each place searched")
    return_to: str = Field(
        "", max_length=64, description="named location the robot goes back to afterwards ('' stays where it is)"
    )
    priority: int = Field(45, ge=0, le=100, description="task priority of a transport or drinks round")


class ServicesConfig(Section):
    """[services]: the guide, transport and drinks-round task types (off: those types are refused)."""

    enabled: bool = Field(True, description="false: no guide, transport or drinks_round task types")
    kiosk_radius: float = Field(
        2.0, gt=0.3, le=5.0, description="[m] 'Take me to…' on the kiosk guides the tracked person nearest the robot "
        "within this distance (the resident in front of the tablet)"
    )
    guide: GuideConfig = Field(default_factory=GuideConfig, description="[services.guide]")
    transport: TransportConfig = Field(default_factory=TransportConfig, description="[services.transport]")
