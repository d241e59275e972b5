"""The [alerts] section: the escalation ladder, its targets by name, and the robot's own alert conditions."""

from __future__ import annotations

import re
from typing import Annotated, Literal
from zoneinfo import ZoneInfo, ZoneInfoNotFoundError

from pydantic import Field, field_validator, model_validator

from ...config_base import Section
from ...integrations.apprise_config import AppriseTarget
from ...integrations.espa444.config import EspaTarget
from ...integrations.webhooks.config import WebhookTarget

DASHBOARD = "dashboard"
TARGET_NAME = re.compile(r"^[a-z][a-z0-9_\-]{0,31}$")

Target = Annotated[WebhookTarget | AppriseTarget | EspaTarget, Field(discriminator="type")]


class LadderStep(Section):
    after: float = Field(..., ge=0, le=86400, description="[s] after the alert was raised")
    targets: list[str] = Field(..., min_length=1, max_length=16, description="target names ('dashboard' or [alerts.targets.*])")


class AlertsConfig(Section):
    enabled: bool = Field(True, description="false turns alerts off (no tables are touched, no routes served)")
    ladder: list[LadderStep] = Field(
        default_factory=lambda: [LadderStep(after=0, targets=[DASHBOARD])],
        min_length=1, max_length=16,
        description="escalation steps, 'after' increasing; acknowledging an alert stops its ladder",
    )
    repeat_interval: float = Field(
        300.0, ge=10, le=86400, description="[s] the last step repeats at this interval while nobody acknowledges"
    )
    repeat_max: int = Field(100, ge=0, le=10000, description="repetitions of the last step at most (0: never)")
    targets: dict[str, Target] = Field(default_factory=dict, description="named targets the ladder refers to")
    battery_critical: float = Field(0.10, ge=0, le=0.5, description="state of charge below which the battery is critical")
    battery_clear: float = Field(0.15, ge=0, le=0.6, description="state of charge at which a battery alert resolves")
    fault_after: float = Field(5.0, ge=0, le=600, description="[s] a device in error this long raises a device fault")
    clear_after: float = Field(10.0, ge=0, le=3600, description="[s] a condition gone this long resolves its alert")
    watch_interval: float = Field(1.0, ge=0.1, le=60, description="[s] period of the battery and device checks")
    delivery_retention: float = Field(
        90.0, ge=1, le=3650, description="[days] a finished delivery (delivered, failed, skipped) and its webhook "
        "attempts are deleted this long after their last update; alerts and their steps stay"
    )
    list_limit: int = Field(200, ge=1, le=10000, description="most alerts GET /alerts returns")
    language: Literal["en", "de"] = Field(
        "en", description="the home's language: what e-mail, webhook text and pager messages say"
    )
    timezone: str = Field(
        "Europe/Berlin", max_length=64,
        description="IANA zone of the home's wall clock: times in alerts without a resident (else the resident's zone)",
    )

    @field_validator("timezone")
    @classmethod
    def _zone(cls, v: str) -> str:
        try:
            ZoneInfo(v)
        except (ZoneInfoNotFoundError, ValueError) as err:
            raise ValueError(f"unknown IANA time zone {v!r}") from err
        return v

    @model_validator(mode="after")
    def _ladder(self) -> AlertsConfig:
        afters = [s.after for s in self.ladder]
        if afters != sorted(afters) or len(set(afters)) != len(afters):
            raise ValueError(f"ladder: 'after' must strictly increase from step to step (got {afters})")
        for name in self.targets:
            if name == DASHBOARD or not TARGET_NAME.match(name):
                raise ValueError(f"targets.{name}: a target name is [a-z][a-z0-9_-]{{0,31}} and not {DASHBOARD!r}")
        for i, step in enumerate(self.ladder):
            for name in step.targets:
                if name != DASHBOARD and name not in self.targets:
                    known = ", ".join([DASHBOARD, *self.targets])
                    raise ValueError(f"ladder[{i}].targets: unknown target {name!r} (known: {known})")
        if self.battery_clear <= self.battery_critical:
            raise ValueError("battery_clear must be above battery_critical")
        return self
