"""Which RMF map a robot's level is, and the frame transform of each: built from the fleet config's maps."""

from __future__ import annotations

from dataclasses import dataclass

from .config import MapEntry
from .transform import Similarity


class UnknownMap(ValueError):
    """A map or level the fleet config does not name."""


@dataclass(frozen=True)
class Frame:
    rmf_map: str
    level: str
    robot_map: str | None
    transform: Similarity


class Frames:
    """RMF map name <-> the robots' level, with the similarity taking RMF's coordinates to the robot's."""

    def __init__(self, maps: dict[str, MapEntry]) -> None:
        self._by_rmf = {name: Frame(name, m.level or name, m.robot_map, m.transform()) for name, m in maps.items()}

    def for_rmf(self, rmf_map: str) -> Frame:
        frame = self._by_rmf.get(rmf_map)
        if frame is None:
            raise UnknownMap(f"RMF map {rmf_map!r} is not in the fleet config's maps ({', '.join(self._by_rmf)})")
        return frame

    def for_level(self, level: str, robot_map: str) -> Frame:
        """The frame of the robot's status ``map`` {level, name}; UnknownMap when no RMF map covers it."""
        for frame in self._by_rmf.values():
            if frame.level == level:
                if frame.robot_map is not None and frame.robot_map != robot_map:
                    raise UnknownMap(f"the robot is on map {robot_map!r}; RMF map {frame.rmf_map!r} of level "
                                     f"{level!r} expects {frame.robot_map!r}")
                return frame
        raise UnknownMap(f"the robot is on level {level!r}, which no RMF map of the fleet config covers")
