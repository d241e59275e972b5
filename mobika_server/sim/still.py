"""The last noise-free render of a sensor, reused while neither the robot nor anything the rays can hit has moved."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

import numpy as np

from ..messages import Pose2D

T = TypeVar("T")


class StillFrame:
    """One cached ideal render per sensor, keyed by the exact robot pose and the packed geometry's identity.

    A standing robot in a still room sees the same ideal ranges every frame; only the sensor noise drawn on top of
    them differs. Packed geometry is immutable and re-packed whenever the world changes, so identity is its version.
    """

    def __init__(self) -> None:
        self._pose: tuple[float, float, float] | None = None
        self._geometry: tuple[Any, ...] = ()
        self._value: np.ndarray | None = None

    def get(self, pose: Pose2D, geometry: tuple[Any, ...], render: Callable[[], np.ndarray]) -> np.ndarray:
        """The ideal render at ``pose`` with ``geometry``: the cached one when both are unchanged, else ``render()``.

        The array returned is shared: callers must not write into it.
        """
        if self.holds(pose, geometry):
            return self._value
        value = render()
        value.setflags(write=False)
        self._pose, self._geometry, self._value = (pose.x, pose.y, pose.theta), geometry, value
        return value

    def holds(self, pose: Pose2D, geometry: tuple[Any, ...]) -> bool:
        """True when the cached render is the one at ``pose`` with ``geometry`` (``get`` would not render)."""
        return (
            self._value is not None
            and (pose.x, pose.y, pose.theta) == self._pose
            and len(geometry) == len(self._geometry)
            and all(a is b for a, b in zip(geometry, self._geometry))
        )


@dataclass(frozen=True)
class RenderJob(Generic[T]):
    """A sensor's frame as a call that reads no world state (the geometry packed, the rays cast when called).
    ``still``: its ideal render is the cached one, so the call only draws the noise: too little work to hand to a
    worker thread."""

    call: Callable[[], T]
    still: bool

    def __call__(self) -> T:
        return self.call()
