"""The Open-RMF side as the adapter's logic sees it: small Protocols that rmf_adapter's EasyFullControl objects
satisfy (see ros.py), so the logic runs and is tested without ROS 2."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol


@dataclass(frozen=True)
class Destination:
    """Where RMF sends the robot (EasyFullControl.Destination): map name, position in RMF's frame, a dock name."""

    map: str
    x: float  # [m] RMF frame
    y: float
    yaw: float  # [rad]
    dock: str | None = None  # the waypoint's dock name, if RMF wants the robot to dock there
    speed_limit: float | None = None  # [m/s]


@dataclass(frozen=True)
class RobotState:
    """What the adapter tells RMF each update (EasyFullControl.RobotState): map, [x, y, yaw] in RMF's frame, SoC."""

    map: str
    position: tuple[float, float, float]
    battery_soc: float  # 0..1


class ActivityIdentifier(Protocol):
    def is_same(self, other: Any) -> bool: ...


class Execution(Protocol):
    """EasyFullControl.CommandExecution: the handle of one navigate or action command."""

    @property
    def identifier(self) -> ActivityIdentifier: ...

    def finished(self) -> None: ...

    def okay(self) -> bool: ...

    def override_schedule(self, map: str, path: Sequence[Sequence[float]], hold: float = 0.0) -> None: ...


class RmfRobot(Protocol):
    """One robot's handle on RMF: EasyRobotUpdateHandle.update, and its more() RobotUpdateHandle's calls."""

    def update(self, state: RobotState, activity: ActivityIdentifier | None) -> None: ...

    def override_status(self, status: str | None) -> None: ...

    def log_info(self, text: str) -> None: ...

    def log_error(self, text: str) -> None: ...

    def replan(self) -> None: ...
