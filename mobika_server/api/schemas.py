"""Request bodies of API v1: strict (unknown fields, wrong types and NaN/inf are rejected)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..text_checked import TextChecked


class Strict(BaseModel, metaclass=TextChecked):
    """A request body: unknown fields, NaN/inf, coercion (bool or string to number) and control characters in
    any string (see :mod:`mobika_server.text`; LF only in :data:`~mobika_server.text.Lines` fields) are rejected."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)


class TeleopRequest(Strict):
    linear: float = Field(..., description="[m/s] forward > 0", allow_inf_nan=False)
    angular: float = Field(..., description="[rad/s] CCW > 0", allow_inf_nan=False)


class StopRequest(Strict):
    reason: str = Field("api", max_length=200)
    by: str | None = Field(None, min_length=1, max_length=100, description="who latched it, e.g. a staff member")


class ReleaseRequest(Strict):
    by: str | None = Field(None, min_length=1, max_length=100, description="who released it, e.g. a staff member")


def exactly_one_of(*names: str) -> dict[str, Any]:
    """The JSON-schema form of "give exactly one of these fields" (the validator below each model enforces it)."""
    return {
        "oneOf": [
            {"required": [n], "properties": {n: {"not": {"type": "null"}}}, "not": {"anyOf": [{"required": [o]} for o in names if o != n]}}
            for n in names
        ]
    }


class AxisRequest(Strict):
    model_config = ConfigDict(json_schema_extra=exactly_one_of("height", "preset"))

    height: float | None = Field(None, description="[m] carriage height", allow_inf_nan=False)
    preset: Literal["lying", "sitting", "standing"] | None = None

    @model_validator(mode="after")
    def _one_of(self) -> AxisRequest:
        if (self.height is None) == (self.preset is None):
            raise ValueError("give exactly one of 'height' or 'preset'")
        return self


class PoseBody(Strict):
    x: float = Field(..., description="[m] map frame", allow_inf_nan=False)
    y: float = Field(..., description="[m] map frame", allow_inf_nan=False)
    theta: float = Field(0.0, ge=-10.0, le=10.0, description="[rad] yaw, CCW from +x", allow_inf_nan=False)


class LocationBody(PoseBody):
    labels: dict[Literal["en", "de"], Annotated[str, Field(min_length=1, max_length=64)]] | None = Field(
        None, description='display name per language, e.g. {"de": "Speisesaal", "en": "Dining room"}; '
        "left out: the labels stay as they are; {}: none (the name is shown)",
    )


class NavigateRequest(Strict):
    model_config = ConfigDict(json_schema_extra=exactly_one_of("goal", "location"))

    type: Literal["navigate"]
    goal: PoseBody | None = None
    location: str | None = Field(None, min_length=1, max_length=64)
    priority: int = Field(50, ge=0, le=100, description="higher preempts lower")

    @model_validator(mode="after")
    def _one_of(self) -> NavigateRequest:
        if (self.goal is None) == (self.location is None):
            raise ValueError("give exactly one of 'goal' or 'location'")
        return self


class ApproachRequest(Strict):
    type: Literal["approach"]
    person_id: str = Field(..., min_length=1, max_length=64)
    mode: Literal["auto", "front", "sides"] = Field(
        "auto", description="auto: by posture (standing → front, sitting → sides, lying → beside the upper body)"
    )
    preferred_distance: float | None = Field(None, ge=0.3, le=2.0, description="[m] this person's preferred distance")
    priority: int = Field(50, ge=0, le=100, description="higher preempts lower")


TaskRequest = Annotated[NavigateRequest | ApproachRequest, Field(discriminator="type")]


LOCATION_NAME = r"^[A-Za-z0-9][A-Za-z0-9 _.\-]{0,63}$"


class PersonIn(Strict):
    id: str = Field(..., min_length=1, max_length=64)
    x: float = Field(..., description="[m] in the batch's frame", allow_inf_nan=False)
    y: float = Field(..., description="[m] in the batch's frame", allow_inf_nan=False)
    theta: float = Field(0.0, ge=-10.0, le=10.0, description="[rad] facing direction", allow_inf_nan=False)
    posture: Literal["standing", "sitting", "lying"]
    confidence: float = Field(1.0, ge=0.0, le=1.0, allow_inf_nan=False)


class PersonsBatch(Strict):
    stamp: float = Field(..., description="[s] UNIX time of the observation", allow_inf_nan=False)
    frame: Literal["map", "base_link"] = "map"
    persons: list[PersonIn] = Field(..., max_length=200)
