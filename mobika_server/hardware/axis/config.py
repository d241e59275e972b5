"""``[grbl]``: the GRBL 1.1 board moving the tablet carriage on its Z axis."""

from __future__ import annotations

from pydantic import Field, model_validator

from ...config_base import Section

DEFAULT_HOMING_TIMEOUT = 120.0  # [s] when the board's settings cannot be read
HOMING_SEARCH_SCALAR = 1.5  # GRBL's HOMING_AXIS_SEARCH_SCALAR: the seek covers 1.5 x the axis' max travel
HOMING_LOCATE_SCALAR = 5.0  # GRBL's HOMING_AXIS_LOCATE_SCALAR: a locate pass covers 5 x the pull-off
HOMING_LOCATE_PASSES = 2  # GRBL's N_HOMING_LOCATE_CYCLE = 1: pull-off and re-approach
HOMING_MARGIN = 1.25


def homing_time_bound(settings: dict[int, float]) -> float | None:
    """[s] 1.25 x the longest a Z homing cycle can take before GRBL itself gives up (ALARM:8/9), from its
    settings: $25 seek rate and $24 locate feed rate [mm/min], $27 pull-off and $132 Z max travel [mm].

    None without $25 and $132. Example: $25=500, $132=800: seek 1.5 x 800 mm at 500 mm/min = 144 s.
    """
    seek, travel = settings.get(25, 0.0), settings.get(132, 0.0)
    if seek <= 0 or travel <= 0:
        return None
    t = HOMING_SEARCH_SCALAR * travel / seek * 60.0
    feed, pulloff = settings.get(24, 0.0), settings.get(27, 0.0)
    if feed > 0 and pulloff > 0:
        t += HOMING_LOCATE_PASSES * HOMING_LOCATE_SCALAR * pulloff / feed * 60.0 + pulloff / seek * 60.0
    return HOMING_MARGIN * t


class GrblConfig(Section):
    """Heights map to machine Z as ``height = min_height + (MPos.Z - z_at_min) / 1000`` (Z up = tablet up).

    Home to Z min: set the Z bit of ``$23`` (``$23=4``), ``$22=1``. Stock GRBL then keeps machine space
    negative, MPos.Z = ``-$132 + $27`` after homing, so set ``z_at_min = -$132`` (e.g. -850.0). Built with
    HOMING_FORCE_SET_ORIGIN the homed position is MPos.Z = 0: keep ``z_at_min = 0``.
    """

    port: str = Field("/dev/mobika-axis", description="serial device (a udev symlink)")
    baudrate: int = Field(115200, gt=0, description="[baud]")
    status_rate: float = Field(5.0, ge=1, le=20, description="[Hz] '?' status polling (GRBL advises <= 5 Hz)")
    max_feed: float = Field(4800.0, gt=0, le=100000, description="[mm/min] jog feed rate (GRBL clamps to $112)")
    z_at_min: float = Field(0.0, ge=-10000, le=10000, description="[mm] machine Z at the carriage's min_height")
    homing_timeout: float | None = Field(
        None, gt=1, le=3600,
        description="[s] longest wait for '$H' to finish; default: derived from the board's $25, $24, $27 and $132 "
        "(read with '$$' at connect) as 1.25 x GRBL's own worst case, 120 s if they cannot be read",
    )
    reply_timeout: float = Field(1.0, gt=0, le=10, description="[s] longest wait for 'ok'/'error' to a line")
    banner_timeout: float = Field(3.0, gt=0, le=20, description="[s] wait for the welcome after open or reset")
    status_timeout: float = Field(1.5, gt=0, le=30, description="[s] no status report this long = link lost")
    cancel_timeout: float = Field(3.0, gt=0, le=30, description="[s] longest deceleration after a jog cancel")

    @model_validator(mode="after")
    def _timeouts(self) -> GrblConfig:
        if self.status_timeout < 2.0 / self.status_rate:
            raise ValueError("status_timeout must cover at least two status periods")
        return self
