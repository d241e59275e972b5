"""Rendering a phrase (pure): resident by name, place by its display name, time in 24 h on the resident's wall clock."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import datetime
from typing import Any
from zoneinfo import ZoneInfo

from .phrases import LANGUAGES, PHRASES


@dataclass(frozen=True)
class Say:
    """A phrase of the book and what fills its fields (text, numbers, or :class:`At`, :class:`Who`,
    :class:`Where`, :class:`Places`, :class:`Sentences` and other phrases, rendered in the same language)."""

    key: str
    args: Mapping[str, Any] = field(default_factory=dict)


def say(key: str, **args: Any) -> Say:
    if key not in PHRASES:
        raise KeyError(f"no phrase {key!r}")
    return Say(key, args)


@dataclass(frozen=True)
class At:
    """A moment, UNIX time [s]: hh:mm in the scene's zone, with the date when ``day``."""

    t: float
    day: bool = False


@dataclass(frozen=True)
class Who:
    """A resident, by id: shown by name ("Someone" when unknown, never the id)."""

    resident_id: str | None


@dataclass(frozen=True)
class Where:
    """A named location, or a point [m] shown as the nearest named location; never metres."""

    location: str | None = None
    x: float | None = None
    y: float | None = None

    @classmethod
    def of(cls, place: Mapping[str, Any] | None) -> Where:
        place = place or {}
        return cls(place.get("location"), place.get("x"), place.get("y"))


@dataclass(frozen=True)
class Places:
    """Named locations, listed by their display names."""

    names: tuple[str, ...]


@dataclass(frozen=True)
class Sentences:
    """Phrases one after the other."""

    parts: tuple[Any, ...]


Words = Say | Sentences


@dataclass(frozen=True)
class Scene:
    """What a rendering needs to know: the time zone, residents' names, the named locations and their labels."""

    zone: str = "UTC"
    residents: Mapping[str, str] = field(default_factory=dict)  # id -> name
    locations: Mapping[str, tuple[float, float]] = field(default_factory=dict)  # name -> (x, y) [m]
    labels: Mapping[str, Mapping[str, str]] = field(default_factory=dict)  # name -> {lang: display name}


def display_name(name: str, labels: Mapping[str, Mapping[str, str]], lang: str) -> str:
    """A location's name for people: its label in ``lang``, else its name with spaces for underscores."""
    return (labels.get(name) or {}).get(lang) or name.replace("_", " ")


def clock(t: float, zone: str, lang: str, day: bool = False) -> str:
    """UNIX time ``t`` [s] on the wall clock of ``zone``: "08:05", or with the date ("23.12.2026 um 08:05",
    "2026-12-23 at 08:05"), which reads after "am" / "on"."""
    local = datetime.fromtimestamp(t, ZoneInfo(zone))
    if not day:
        return local.strftime("%H:%M")
    return local.strftime("%d.%m.%Y um %H:%M" if lang == "de" else "%Y-%m-%d at %H:%M")


def nearest(locations: Mapping[str, tuple[float, float]], x: float, y: float) -> str | None:
    """The name of the location nearest (x, y), None when there is none."""
    if not locations:
        return None
    return min(locations, key=lambda n: math.hypot(locations[n][0] - x, locations[n][1] - y))


def _where(w: Where, lang: str, scene: Scene) -> str:
    if w.location:
        return render(say("place.at", name=display_name(w.location, scene.labels, lang)), lang, scene)
    if w.x is not None and w.y is not None and (name := nearest(scene.locations, w.x, w.y)) is not None:
        return render(say("place.near", name=display_name(name, scene.labels, lang)), lang, scene)
    return PHRASES["place.unknown"][lang]


def render(value: Any, lang: str, scene: Scene) -> str:
    """``value`` as words in ``lang``."""
    if isinstance(value, Say):
        template = PHRASES[value.key][lang]
        return template.format_map({k: render(v, lang, scene) for k, v in value.args.items()})
    if isinstance(value, At):
        return clock(value.t, scene.zone, lang, value.day)
    if isinstance(value, Who):
        name = scene.residents.get(value.resident_id or "")
        return name or PHRASES["someone"][lang]
    if isinstance(value, Where):
        return _where(value, lang, scene)
    if isinstance(value, Places):
        names = [display_name(n, scene.labels, lang) for n in value.names]
        return ", ".join(names) if names else PHRASES["nowhere"][lang]
    if isinstance(value, Sentences):
        return " ".join(render(p, lang, scene) for p in value.parts)
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def in_every_language(value: Any, scene: Scene) -> dict[str, str]:
    """``{lang: words}`` for every language the server speaks."""
    return {lang: render(value, lang, scene) for lang in LANGUAGES}
