"""A lying person's position as the mean of their recent detections (they stay put; the detector jitters)."""

from __future__ import annotations

import math
from collections import deque

from ..geometry import wrap_angle
from ..perception.persons import Detection

# a lying person does not move; a seated one may lean, turn or get up, and averaging them moved the lab's side
# approaches to the sector's edge, from where the next person was out of view: both are used as detected
STILL_POSTURES = ("lying",)


class StillEstimate:
    """The mean of one person's detections of the last ``window`` [s] since they last moved.

    A detection farther than ``radius`` [m] from the mean (the person moved), or one of a person not lying (who may
    walk, lean or get up), starts the mean afresh; ``window`` 0 turns the mean off. The mean is taken as offsets from the latest
    detection (x, y and the wrapped heading), so identical detections give the latest one exactly. ``update`` is fed
    the track's latest detection at every step; a detection already counted (same stamp) is not counted again.
    """

    def __init__(self, radius: float, window: float) -> None:
        self.radius, self.window = radius, window
        self._kept: deque[Detection] = deque()
        self._mean: Detection | None = None

    def update(self, d: Detection) -> Detection:
        """The estimate after detection ``d``: the mean of the kept detections (``d`` itself if there is none)."""
        if self._kept and d.stamp <= self._kept[-1].stamp and self._mean is not None:
            return self._mean
        if self.window <= 0.0 or d.posture not in STILL_POSTURES:
            self._kept.clear()
            self._mean = d
            return d
        if self._mean is not None and math.hypot(d.x - self._mean.x, d.y - self._mean.y) > self.radius:
            self._kept.clear()
        self._kept.append(d)
        while self._kept[0].stamp < d.stamp - self.window:
            self._kept.popleft()
        n = len(self._kept)
        dx = sum(k.x - d.x for k in self._kept) / n
        dy = sum(k.y - d.y for k in self._kept) / n
        dth = sum(wrap_angle(k.theta - d.theta) for k in self._kept) / n
        theta = d.theta if dth == 0.0 else wrap_angle(d.theta + dth)
        self._mean = Detection(d.id, d.x + dx, d.y + dy, theta, d.posture, d.confidence, d.stamp)
        return self._mean

    @property
    def count(self) -> int:
        """Detections in the mean now."""
        return len(self._kept)
