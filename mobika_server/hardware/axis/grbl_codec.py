"""The GRBL 1.1 serial protocol: command lines, realtime bytes, and the lines GRBL sends back (no I/O here).

Facts from the GRBL 1.1 interface docs: a command is a line ended by ``\\n`` answered by ``ok`` or ``error:N``;
realtime commands are single bytes picked out of the stream at once (``?`` status, ``!`` feed hold, ``~`` cycle
start, 0x85 jog cancel, 0x18 soft reset); pushed lines are ``<...>`` status reports, ``ALARM:N``, ``[MSG:...]``
feedback and the ``Grbl 1.1h ['$' for help]`` welcome after every reset. Positions are in mm unless $13=1.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

from ...errors import DeviceError

STATUS_QUERY = b"?"
FEED_HOLD = b"!"
CYCLE_START = b"~"
JOG_CANCEL = b"\x85"
SOFT_RESET = b"\x18"
STATES = frozenset({"Idle", "Run", "Hold", "Jog", "Alarm", "Door", "Check", "Home", "Sleep"})
MOVING_STATES = frozenset({"Run", "Jog", "Home"})

_NUM = r"-?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)"
_VECTOR = re.compile(rf"{_NUM}(?:,{_NUM}){{0,5}}")
_STATE = re.compile(r"([A-Z][a-z]+)(?::([0-9]{1,2}))?")
_CODE = re.compile(r"(error|ALARM):([0-9]{1,3})")
_BANNER = re.compile(r"Grbl ([0-9]+\.[0-9]+[a-z]?) \['\$' for help\]")
_FEEDBACK = re.compile(r"\[([A-Za-z0-9]+):(.*)\]")
_SETTING = re.compile(r"\$([0-9]{1,3})=(-?[0-9]+(?:\.[0-9]*)?)")


class GrblParseError(DeviceError):
    """A line that claims to be a status report, error or alarm but is malformed."""


@dataclass(frozen=True)
class Ok:
    """``ok``: the oldest outstanding command line was executed."""


@dataclass(frozen=True)
class GrblError:
    """``error:N``: the oldest outstanding command line was rejected."""

    code: int


@dataclass(frozen=True)
class GrblAlarm:
    """``ALARM:N``: GRBL entered the alarm state."""

    code: int


@dataclass(frozen=True)
class Banner:
    """The welcome message after power-up or reset."""

    version: str


@dataclass(frozen=True)
class Feedback:
    """A bracketed message such as ``[MSG:Caution: Unlocked]`` (kind ``MSG``)."""

    kind: str
    text: str


@dataclass(frozen=True)
class Other:
    """Any other line (settings, startup lines, blank lines)."""

    text: str


@dataclass(frozen=True)
class Status:
    """A realtime status report; positions [mm] as GRBL sent them (MPos or WPos, WCO when included)."""

    state: str
    substate: int | None
    mpos: tuple[float, ...] | None = None
    wpos: tuple[float, ...] | None = None
    wco: tuple[float, ...] | None = None
    feed: float | None = None  # [mm/min]
    spindle: float | None = None  # [rpm]
    pins: frozenset[str] = frozenset()
    fields: dict[str, str] = field(default_factory=dict, compare=False)

    @property
    def moving(self) -> bool:
        return self.state in MOVING_STATES

    def machine_z(self, wco: tuple[float, ...] | None = None) -> float | None:
        """Machine Z [mm]: MPos.Z, or WPos.Z + WCO.Z (this report's WCO, else ``wco``)."""
        if self.mpos is not None and len(self.mpos) >= 3:
            return self.mpos[2]
        offset = self.wco or wco
        if self.wpos is not None and offset is not None and len(self.wpos) >= 3 and len(offset) >= 3:
            return self.wpos[2] + offset[2]
        return None


GrblMessage = Ok | GrblError | GrblAlarm | Banner | Feedback | Other | Status


def _number(value: float, name: str) -> str:
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite")
    text = f"{value:.3f}"
    return "0.000" if text == "-0.000" else text


def _feed(feed: float) -> str:
    if not (math.isfinite(feed) and feed > 0):
        raise ValueError("feed rate must be positive")
    return f"{feed:.0f}"


def encode_view_settings() -> bytes:
    """``$$``: GRBL prints every setting as ``$N=value`` lines, then ``ok`` (allowed in the alarm state too)."""
    return b"$$\n"


def parse_setting(text: str) -> tuple[int, float] | None:
    """``$25=500.000`` → (25, 500.0); None for any other line."""
    m = _SETTING.fullmatch(text.strip())
    return None if m is None else (int(m.group(1)), float(m.group(2)))


def encode_home() -> bytes:
    """``$H``: run the homing cycle (``ok`` only once it finished)."""
    return b"$H\n"


def encode_unlock() -> bytes:
    """``$X``: clear the alarm lock without homing (the position may be wrong)."""
    return b"$X\n"


def encode_jog_absolute(z_mm: float, feed: float) -> bytes:
    """Jog to machine Z [mm] at ``feed`` [mm/min]; a jog can be cancelled without a reset."""
    return f"$J=G53 G90 G21 Z{_number(z_mm, 'Z')} F{_feed(feed)}\n".encode("ascii")


def encode_jog_relative(dz_mm: float, feed: float) -> bytes:
    """Jog by ``dz_mm`` [mm] at ``feed`` [mm/min]."""
    return f"$J=G91 G21 Z{_number(dz_mm, 'Z')} F{_feed(feed)}\n".encode("ascii")


def encode_linear_move(z_mm: float, feed: float) -> bytes:
    """A G1 feed move to machine Z [mm] (stopping it needs feed hold and a reset; prefer jogging)."""
    return f"G53 G90 G21 G1 Z{_number(z_mm, 'Z')} F{_feed(feed)}\n".encode("ascii")


def _vector(text: str) -> tuple[float, ...]:
    if _VECTOR.fullmatch(text) is None:
        raise GrblParseError(f"bad position {text[:40]!r}")
    return tuple(float(v) for v in text.split(","))


def parse_status(text: str) -> Status:
    """A report such as ``<Idle|MPos:0.000,0.000,12.500|FS:0,0|Pn:Z>``."""
    if not (text.startswith("<") and text.endswith(">")):
        raise GrblParseError(f"status report not in <>: {text[:40]!r}")
    first, *rest = text[1:-1].split("|")
    m = _STATE.fullmatch(first)
    if m is None:
        raise GrblParseError(f"bad machine state {first[:20]!r}")
    values: dict[str, object] = {}
    extra: dict[str, str] = {}
    for item in rest:
        name, sep, value = item.partition(":")
        if not sep:
            raise GrblParseError(f"bad status field {item[:20]!r}")
        if name in ("MPos", "WPos", "WCO"):
            values[name] = _vector(value)
        elif name in ("FS", "F"):
            nums = _vector(value)
            values["feed"] = nums[0]
            values["spindle"] = nums[1] if len(nums) > 1 else None
        elif name == "Pn":
            if not value.isascii() or not value.isalpha():
                raise GrblParseError(f"bad pin list {value[:20]!r}")
            values["Pn"] = frozenset(value)
        else:
            extra[name] = value
    if "MPos" not in values and "WPos" not in values:
        raise GrblParseError("status report without MPos or WPos")
    return Status(
        state=m.group(1),
        substate=int(m.group(2)) if m.group(2) else None,
        mpos=values.get("MPos"),  # type: ignore[arg-type]
        wpos=values.get("WPos"),  # type: ignore[arg-type]
        wco=values.get("WCO"),  # type: ignore[arg-type]
        feed=values.get("feed"),  # type: ignore[arg-type]
        spindle=values.get("spindle"),  # type: ignore[arg-type]
        pins=values.get("Pn", frozenset()),  # type: ignore[arg-type]
        fields=extra,
    )


def parse_line(line: bytes) -> GrblMessage:
    """Classify one received line (``\\r\\n`` stripped or not); GrblParseError for a malformed report or code."""
    text = line.rstrip(b"\r\n").decode("latin-1").strip()
    if text == "ok":
        return Ok()
    if text.startswith("<"):
        if not text.isascii():
            raise GrblParseError("non-ASCII status report")
        return parse_status(text)
    if text.startswith(("error:", "ALARM:")):
        m = _CODE.fullmatch(text)
        if m is None:
            raise GrblParseError(f"bad code line {text[:40]!r}")
        code = int(m.group(2))
        return GrblError(code) if m.group(1) == "error" else GrblAlarm(code)
    m = _BANNER.fullmatch(text)
    if m is not None:
        return Banner(m.group(1))
    m = _FEEDBACK.fullmatch(text)
    if m is not None:
        return Feedback(m.group(1), m.group(2))
    return Other(text)


def height_from_z(z_mm: float, z_at_min: float, min_height: float) -> float:
    """Carriage height [m] from machine Z [mm]; ``z_at_min`` [mm] is machine Z at ``min_height`` [m]."""
    return min_height + (z_mm - z_at_min) / 1000.0


def z_from_height(height: float, z_at_min: float, min_height: float) -> float:
    """Machine Z [mm] for a carriage height [m] (inverse of :func:`height_from_z`)."""
    return z_at_min + (height - min_height) * 1000.0
