"""Builds the serial lidar driver named by the ``[lidar]`` section (for the hardware factory)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ...clock import Clock
from ...errors import DeviceError
from ..interfaces import Publish
from .ld06 import Ld06Config, Ld06Device
from .rplidar import RplidarConfig, RplidarDevice
from .serial_lidar import SerialLidar

if TYPE_CHECKING:
    from ...config import LidarConfig


def build_lidar(
    lidar: LidarConfig, publish: Publish, clock: Clock, options: RplidarConfig | Ld06Config | None = None
) -> SerialLidar:
    """``[lidar] backend`` = "rplidar" or "ld06"; port, baudrate, scan_mode, beams, range_min/max and mount come
    from ``[lidar]``, the driver's other settings from ``options`` (defaults if None)."""
    if lidar.port is None:
        raise DeviceError(f"[lidar] backend = {lidar.backend!r} needs a port")
    shared = {"port": lidar.port, "beams": lidar.beams, "range_min": lidar.range_min, "range_max": lidar.range_max}
    if lidar.baudrate is not None:
        shared["baudrate"] = lidar.baudrate
    mount = lidar.mount.pose()
    if lidar.backend == "rplidar":
        base = options if isinstance(options, RplidarConfig) else RplidarConfig()
        shared["scan_mode"] = lidar.scan_mode
        return RplidarDevice(publish, RplidarConfig.model_validate({**base.model_dump(), **shared}), mount, clock)
    if lidar.backend == "ld06":
        if lidar.scan_mode != "standard":
            raise DeviceError(f"[lidar] scan_mode = {lidar.scan_mode!r}: the LD06 has a single mode ('standard')")
        base = options if isinstance(options, Ld06Config) else Ld06Config()
        return Ld06Device(publish, Ld06Config.model_validate({**base.model_dump(), **shared}), mount, clock)
    raise DeviceError(f"[lidar] backend = {lidar.backend!r} is not a serial lidar")
