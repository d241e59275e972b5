"""The fleet config: the ``mobika`` section of the fleet adapter's YAML (beside EasyFullControl's ``rmf_fleet``):
robots with their base URL and token, and each RMF map's level and frame transform."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Annotated, Any

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .errors import FleetConfigError
from .transform import IDENTITY, Similarity, estimate, mean_squared_error

Name = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")]
XY = Annotated[list[float], Field(min_length=2, max_length=2)]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class RobotEntry(Strict):
    base_url: str = Field(
        ..., pattern=r"^https?://", max_length=300, description="the robot's API, e.g. http://mobika-1:8080")
    token: str | None = Field(None, min_length=8, max_length=200, pattern=r"^[\x21-\x7e]+$",
                              description="the robot's app token for the adapter (README: Several robots)")
    token_env: str | None = Field(None, min_length=1, max_length=100, pattern=r"^[A-Za-z_][A-Za-z0-9_]*$",
                                  description="or: the environment variable that holds it")
    charger_dock: str | None = Field(
        None, max_length=64, description="the nav graph's dock name of this robot's charger: a navigate there docks")

    @model_validator(mode="after")
    def _one_token(self) -> RobotEntry:
        if (self.token is None) == (self.token_env is None):
            raise ValueError("give exactly one of token and token_env")
        return self

    def resolved_token(self, environ: dict[str, str] | os._Environ[str] = os.environ) -> str:
        """The token, from the config or from its environment variable (FleetConfigError if that is unset)."""
        if self.token is not None:
            return self.token
        value = environ.get(self.token_env or "")
        if not value:
            raise FleetConfigError(f"token_env: the variable {self.token_env} is not set")
        return value


class References(Strict):
    rmf: list[XY] = Field(..., min_length=2, description="[m] points in RMF's map (the building map)")
    robot: list[XY] = Field(..., min_length=2, description="[m] the same points in the robot's map")
    max_error: float = Field(0.1, gt=0.0, le=5.0, description="[m] RMS misfit of the points allowed")

    @model_validator(mode="after")
    def _fits(self) -> References:
        if len(self.rmf) != len(self.robot):
            raise ValueError(f"rmf has {len(self.rmf)} points, robot {len(self.robot)}: they are pairs")
        tf = estimate(self.rmf, self.robot)
        rms = math.sqrt(mean_squared_error(tf, self.rmf, self.robot))
        if rms > self.max_error:
            raise ValueError(f"the points fit no rotation, scale and shift: RMS misfit {rms:.2f} m > max_error "
                             f"{self.max_error} m (mirrored axes, or a pair swapped?)")
        return self


class MapEntry(Strict):
    level: Name | None = Field(None, description="the robots' [map] level this RMF map covers; default: its name")
    robot_map: Name | None = Field(None, description="the robot map name expected (status map.name); any if unset")
    reference_coordinates: References | None = Field(None, description="unset: RMF's frame is the robot's")

    def transform(self) -> Similarity:
        if self.reference_coordinates is None:
            return IDENTITY
        return estimate(self.reference_coordinates.rmf, self.reference_coordinates.robot)


class FleetConfig(Strict):
    update_period: float = Field(0.5, ge=0.05, le=10.0, description="[s] between status polls of each robot")
    priority: int = Field(50, ge=0, le=100, description="the robot's task priority of RMF's commands")
    timeout: float = Field(5.0, gt=0.0, le=60.0, description="[s] per API request")
    robots: dict[Name, RobotEntry] = Field(..., min_length=1)
    maps: dict[Name, MapEntry] = Field(..., min_length=1, description="keyed by RMF's map (level) name")


def _field(loc: tuple[Any, ...]) -> str:
    return ".".join(str(p) for p in loc)


def parse_fleet_config(data: Any) -> FleetConfig:
    """The ``mobika`` section of a parsed YAML document; FleetConfigError naming the field."""
    if not isinstance(data, dict) or not isinstance(data.get("mobika"), dict):
        raise FleetConfigError("mobika: the fleet config needs a 'mobika' mapping (robots, maps)")
    try:
        return FleetConfig.model_validate(data["mobika"])
    except ValidationError as err:
        e = err.errors()[0]
        message = e["msg"].removeprefix("Value error, ")
        raise FleetConfigError(f"mobika.{_field(e['loc'])}: {message}") from err


def load_fleet_config(path: str | os.PathLike[str]) -> FleetConfig:
    """Read and validate the fleet config file."""
    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as err:
        raise FleetConfigError(f"{path}: {err}") from err
    return parse_fleet_config(data)
