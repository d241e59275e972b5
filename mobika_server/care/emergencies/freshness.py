"""How fresh a track's lying is (pure): the emergency response acts only on a person seen lying recently."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

SAME_BODY = 1.0  # [m] a lying track this close to where the helped person lay is taken for them (an id switch)


def with_ages(tracks: Iterable[dict[str, Any]], now: float, cleared: Mapping[str, float]) -> list[dict[str, Any]]:
    """The tracks with ``age`` (since last seen) and ``lying_age`` (since last seen lying; None: not lying since it
    was tracked, or not since ``cleared[id]``, when staff resolved that person's emergency) [s] at ``now`` [s epoch]."""
    out = []
    for t in tracks:
        seen = t.get("lying_seen")
        if seen is not None and seen <= cleared.get(t["id"], float("-inf")):
            seen = None
        out.append({**t, "age": now - t["last_seen"], "lying_age": None if seen is None else now - seen})
    return out


def lying_now(track: Mapping[str, Any], fresh: float) -> bool:
    """Seen lying within ``fresh`` [s]."""
    age = track.get("lying_age")
    return age is not None and age <= fresh


def seen_up(track: Mapping[str, Any], fresh: float) -> bool:
    """Seen sitting or standing within ``fresh`` [s] and not lying for longer than that: helped up, or never down."""
    return track["posture"] != "lying" and track.get("age", 0.0) <= fresh and not lying_now(track, fresh)


def to_clear(tracks: Iterable[dict[str, Any]], person: str, spot: tuple[float, float] | None) -> list[str]:
    """The track ids whose lying ends when staff resolve ``person``'s emergency: theirs, and any lying within
    SAME_BODY of ``spot`` [m] (where the robot found them), a detector's id switch on the same body."""
    near = [] if spot is None else [
        t["id"] for t in tracks
        if t["posture"] == "lying" and math.hypot(t["x"] - spot[0], t["y"] - spot[1]) <= SAME_BODY
    ]
    return [person, *(i for i in near if i != person)]
