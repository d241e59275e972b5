"""Person tracks from the external detector: latest pose per id, last seen (and last seen lying), dropped after a
timeout."""

from __future__ import annotations

from dataclasses import dataclass, field

from pydantic import Field

from ..config_base import Section

POSTURES = ("standing", "sitting", "lying")


class PersonsConfig(Section):
    """[persons]: how detections become tracks."""

    timeout: float = Field(3.0, gt=0, le=120, description="[s] a track not seen this long is dropped")
    max_age: float = Field(2.0, gt=0, le=60, description="[s] batches older than this are rejected as stale")
    max_future: float = Field(0.5, ge=0, le=10, description="[s] batches stamped this far ahead are rejected")
    min_confidence: float = Field(0.3, ge=0, le=1, description="detections below this confidence are ignored")
    max_batch: int = Field(50, ge=1, le=1000, description="persons per batch")


@dataclass(frozen=True, slots=True)
class Detection:
    """One person in the map frame: position [m], facing [rad], posture, confidence [0..1], stamp [s epoch]."""

    id: str
    x: float
    y: float
    theta: float
    posture: str
    confidence: float
    stamp: float


@dataclass
class Track:
    """A tracked person: the newest detection, when it was first and last seen and last seen lying [s epoch]
    (None: never lying while tracked), so that a posture can be told fresh from stale."""

    latest: Detection
    first_seen: float
    last_seen: float
    detections: int = 1
    preferred_distance: float | None = field(default=None)
    lying_seen: float | None = None

    def as_dict(self) -> dict[str, object]:
        d = self.latest
        return {
            "id": d.id,
            "x": d.x,
            "y": d.y,
            "theta": d.theta,
            "posture": d.posture,
            "confidence": d.confidence,
            "first_seen": self.first_seen,
            "last_seen": self.last_seen,
            "detections": self.detections,
            "lying_seen": self.lying_seen,
        }


class PersonTracker:
    """Keeps one track per detector id; pure and time-explicit (times are epoch seconds)."""

    def __init__(self, cfg: PersonsConfig) -> None:
        self.cfg = cfg
        self._tracks: dict[str, Track] = {}

    def update(self, detections: list[Detection]) -> None:
        for d in detections:
            if d.confidence < self.cfg.min_confidence:
                continue
            tr = self._tracks.get(d.id)
            if tr is None:
                tr = self._tracks[d.id] = Track(d, d.stamp, d.stamp)
            elif d.stamp >= tr.last_seen:
                tr.latest, tr.last_seen, tr.detections = d, d.stamp, tr.detections + 1
            else:
                continue
            if d.posture == "lying":
                tr.lying_seen = d.stamp

    def tracks(self, now: float) -> list[Track]:
        """Tracks seen within the timeout, by id (older ones are forgotten)."""
        cutoff = now - self.cfg.timeout
        self._tracks = {k: t for k, t in self._tracks.items() if t.last_seen >= cutoff}
        return [self._tracks[k] for k in sorted(self._tracks)]

    def get(self, person_id: str, now: float) -> Track | None:
        tr = self._tracks.get(person_id)
        if tr is None or tr.last_seen < now - self.cfg.timeout:
            return None
        return tr

    def positions(self, now: float) -> list[tuple[float, float]]:
        return [(t.latest.x, t.latest.y) for t in self.tracks(now)]
