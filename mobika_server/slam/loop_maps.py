"""The loop search's local maps: one per window of keyframes, kept in its first keyframe's frame while it holds its shape."""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from ..localization.scan_matcher import ScanMatcher, ScanMatcherConfig
from .icp import PointToLine
from .se2 import between
from .submap import local_matcher

BYTES_PER_CELL = 40  # a map's likelihood field (distance, then distance and gradient) and score table, float64


@dataclass(slots=True)
class LocalMap:
    """A window's matcher and points in the frame of its first keyframe, with the window's poses in that frame."""

    shape: np.ndarray  # (K, 3) the window's keyframes in its first one's frame when the map was built
    matcher: ScanMatcher
    points: np.ndarray  # (P, 2) [first keyframe's frame]
    icp: PointToLine | None = None

    @property
    def nbytes(self) -> int:
        """[bytes] about what the map's grids take."""
        return BYTES_PER_CELL * self.matcher.field.width * self.matcher.field.height

    def point_to_line(self) -> PointToLine:
        """The window's ICP reference (its k-d tree and normals), built on first use."""
        if self.icp is None:
            self.icp = PointToLine(self.points)
        return self.icp


class LoopMaps:
    """Local maps around loop candidates, each window centred on a multiple of ``stride`` keyframes, so that the
    searches of neighbouring keyframes, and of later passes along the same corridor, share one map: built once,
    reused while no keyframe of the window moved (after an optimisation) by more than ``tolerance`` [m] at
    the matcher's range in its first keyframe's frame; the last used are kept, at most ``keep`` and ``budget``
    [bytes] (ACES's maps, 21 keyframes a metre apart seen 15 m around, take 40 MB each)."""

    def __init__(self, resolution: float, cfg: ScanMatcherConfig, stride: int = 4, keep: int = 12,
                 tolerance: float = 0.01, budget: int = 32 * 2**20) -> None:
        self.resolution, self.cfg, self.stride, self.keep, self.tolerance = resolution, cfg, stride, keep, tolerance
        self.budget = budget
        self._maps: OrderedDict[tuple[int, int], LocalMap] = OrderedDict()
        self.built = 0

    def window(self, i: int, j: int, half: int) -> tuple[int, int]:
        """Keyframes [lo, hi) of the map candidate j is matched in: ±``half`` around j's centre, none within
        ``half`` of keyframe i."""
        centre = self.stride * round(j / self.stride)
        return max(0, centre - half), min(centre + half + 1, i - half)

    def get(self, poses: np.ndarray, clouds: list[np.ndarray], lo: int, hi: int) -> LocalMap:
        """The map of keyframes [lo, hi) at ``poses`` (N, 3) [map]; its frame is keyframe lo's."""
        shape = between(poses[lo], poses[lo:hi])
        m = self._maps.get((lo, hi))
        if m is None or not self._holds(m.shape, shape):
            matcher, pts = local_matcher(shape, clouds[lo:hi], self.resolution, self.cfg)
            m = LocalMap(shape, matcher, pts)
            self._maps[(lo, hi)] = m
            self.built += 1
        self._maps.move_to_end((lo, hi))
        while len(self._maps) > 1 and (
            len(self._maps) > self.keep or sum(k.nbytes for k in self._maps.values()) > self.budget
        ):
            self._maps.popitem(last=False)
        return m

    def _holds(self, built: np.ndarray, now: np.ndarray) -> bool:
        d = between(built, now)
        moved = np.hypot(d[:, 0], d[:, 1]) + self.cfg.max_range * np.abs(d[:, 2])
        return bool(moved.max() <= self.tolerance)
