"""A CARMEN laser's beam geometry from the log's PARAM lines, checked against each line's beam count."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import MobikaError

NO_RETURN = 80.0  # [m] CARMEN SICK readings at or beyond this (81.9 m) are "no return", unless PARAM says less
DEFAULT_FOV = math.pi  # [rad] the SICK LMS of the CARMEN FLASER logs, when no PARAM names the field of view
FOV_DEGREES_ABOVE = 2.0 * math.pi + 1e-3  # a laser_*_fov above this is in degrees (CARMEN's own), else radians


class LogError(MobikaError):
    """A CARMEN log is missing, malformed or ambiguous."""


@dataclass(frozen=True, slots=True)
class LaserParams:
    """What the PARAM lines read so far say of one laser (None: not said)."""

    fov: float | None = None  # [rad]
    resolution: float | None = None  # [rad] between beams
    max_range: float | None = None  # [m]
    offset: float = 0.0  # [m] forward of the robot's centre (rear laser: backward)


@dataclass(frozen=True, slots=True)
class BeamGeometry:
    """Angle of the first beam and between beams [rad], the max range [m] and where it came from."""

    angle_min: float
    increment: float
    max_range: float
    source: str

    def describe(self) -> str:
        step, first = math.degrees(self.increment), math.degrees(self.angle_min)
        return f"{step:.3g}° apart from {first:.2f}°, max {self.max_range:g} m ({self.source})"


PARAM_KEYS = {  # laser → (fov, resolution, max range, offset) PARAM names
    "front": ("laser_front_laser_fov", "laser_front_laser_resolution", "robot_front_laser_max",
              "robot_frontlaser_offset"),
    "rear": ("laser_rear_laser_fov", "laser_rear_laser_resolution", "robot_rear_laser_max", "robot_rearlaser_offset"),
}


def apply_param(params: LaserParams, laser: str, name: str, value: str, where: str) -> LaserParams:
    """``params`` updated by the line ``PARAM name value`` if it is one of ``laser``'s geometry keys."""
    keys = PARAM_KEYS[laser]
    if name not in keys:
        return params
    try:
        v = float(value)
    except ValueError as err:
        raise LogError(f"{where}: PARAM {name} is not a number: {value!r}") from err
    if not math.isfinite(v) or (name != keys[3] and v <= 0):
        raise LogError(f"{where}: PARAM {name} must be a positive number, not {value!r}")
    if name == keys[0]:
        return _replace(params, fov=v if v <= FOV_DEGREES_ABOVE else math.radians(v))
    if name == keys[1]:
        return _replace(params, resolution=math.radians(v))
    if name == keys[2]:
        return _replace(params, max_range=v)
    return _replace(params, offset=v)


def _replace(p: LaserParams, **kw: float) -> LaserParams:
    d = {"fov": p.fov, "resolution": p.resolution, "max_range": p.max_range, "offset": p.offset} | kw
    return LaserParams(**d)


def beam_geometry(params: LaserParams, n: int, where: str) -> BeamGeometry:
    """The geometry of an n-beam line as CARMEN reads it (``carmen_string_to_robot_laser_message_orig``): the first
    beam at -fov/2, then one every res, either edge to edge (n = fov/res + 1, e.g. 361 beams over 180° at 0.5°) or
    with the last edge beam left out (n = fov/res, e.g. 180 beams at 1°: -90°..+89°; 360 at 0.5°: -90°..+89.5°).
    Without a field of view PARAM it is 180°; without a resolution an odd count is edge to edge and an even one
    is one short. A count that fits neither with the PARAM resolution is an error naming the line."""
    fov = DEFAULT_FOV if params.fov is None else params.fov
    source = "PARAM" if params.fov is not None or params.resolution is not None else "no PARAM: 180° assumed"
    max_range = NO_RETURN if params.max_range is None else min(params.max_range, NO_RETURN)
    if params.resolution is None:
        edge_to_edge = n % 2 == 1
    else:
        sectors = fov / params.resolution
        if abs(sectors - round(sectors)) > 0.01 or n not in (round(sectors), round(sectors) + 1):
            raise LogError(
                f"{where}: {n} beams do not fit a {math.degrees(fov):.4g}° field of view at "
                f"{math.degrees(params.resolution):.3g}° resolution (expected {round(sectors)} or "
                f"{round(sectors) + 1} beams): say the laser's field of view and resolution in PARAM lines"
            )
        edge_to_edge = n == round(sectors) + 1
    inc = fov / (n - 1) if edge_to_edge else fov / n
    return BeamGeometry(-0.5 * fov, inc, max_range, source)


def line_geometry(start: float, fov: float, resolution: float, max_range: float, n: int, where: str) -> BeamGeometry:
    """The geometry a ROBOTLASER line states itself (start angle, field of view, resolution [rad]), checked: its
    n beams must cover the field of view at that resolution (n = fov/res or fov/res + 1)."""
    if not (resolution > 0 and fov > 0 and max_range > 0):
        raise LogError(f"{where}: the field of view, resolution and max range must be positive")
    sectors = fov / resolution
    if n not in (round(sectors), round(sectors) + 1) or abs(sectors - round(sectors)) > 0.01:
        raise LogError(
            f"{where}: {n} beams do not cover the line's {math.degrees(fov):.4g}° field of view at "
            f"{math.degrees(resolution):.3g}° (expected {round(sectors)} or {round(sectors) + 1})"
        )
    return BeamGeometry(start, resolution, min(max_range, NO_RETURN), "the line itself")
