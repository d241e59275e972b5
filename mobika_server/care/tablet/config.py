"""The [tablet] section: pairing, who counts as "with the robot", destinations, the kiosk's presence."""

from __future__ import annotations

import re

from pydantic import Field, field_validator

from ...api.schemas import LOCATION_NAME
from ...config_base import Section


class TabletConfig(Section):
    enabled: bool = Field(True, description="false turns the kiosk's pairing, home and activity routes off")
    code_ttl: float = Field(300.0, ge=30, le=3600, description="[s] a pairing code is valid this long")
    max_codes: int = Field(5, ge=1, le=50, description="pairing codes open at once; the oldest goes when one more is made")
    redeem_per_client: int = Field(
        5, ge=1, le=100, description="[attempts per rate_window] pairing attempts one client address may make"
    )
    redeem_total: int = Field(
        20, ge=1, le=1000, description="[attempts per rate_window] pairing attempts all clients together may make"
    )
    rate_window: float = Field(60.0, ge=1, le=3600, description="[s] the sliding window of the pairing rate limits")
    max_tablets: int = Field(20, ge=1, le=500, description="paired tablets at most (revoke one to pair another)")
    kiosk_url: str = Field(
        "", max_length=200, pattern=r"^$|^https?://[^\s#?]+$",
        description="base URL the pairing QR code points to (http://robot:8080); empty: the daemon's own address "
        "as the dashboard's connection reached it, its LAN address instead of loopback (never the Host header)",
    )
    near_distance: float = Field(
        2.0, ge=0.3, le=10, description="[m] a resident's tracked person this close counts as 'with the robot'"
    )
    shown_memory: float = Field(
        600.0, ge=0, le=7200, description="[s] after a reminder was shown to a resident, they count as with the robot"
    )
    destinations: list[str] = Field(
        default_factory=list, max_length=12,
        description="named locations the resident may ask to be taken to ('Take me to…'); empty hides the button",
    )
    language: str = Field("de", pattern=r"^(de|en)$", description="the kiosk's language when no resident is with it")
    activity_limit: int = Field(500, ge=1, le=10000, description="activation log entries GET returns at most")
    require_kiosk: bool = Field(
        True, description="a reminder counts as shown only when a kiosk acknowledges it; false: arriving counts "
        "(a robot run without the kiosk) and no 'tablet offline' alert is raised",
    )
    offline_alert_after: float = Field(
        60.0, ge=5, le=3600, description="[s] host time (the kiosk heartbeats in wall time, whatever [server] "
        "time_scale) no kiosk online this long: alert 'tablet offline' (device_fault), and "
        "reminders due meanwhile are escalated as 'tablet offline'",
    )
    ack_timeout: float = Field(
        10.0, ge=2, le=120, description="[s] a reminder sent to the kiosk and not acknowledged this long: escalated as "
        "'tablet offline' (never 'no answer')",
    )

    @field_validator("destinations")
    @classmethod
    def _names(cls, v: list[str]) -> list[str]:
        for name in v:
            if not re.match(LOCATION_NAME, name):
                raise ValueError(f"{name!r} is not a location name")
        return v
