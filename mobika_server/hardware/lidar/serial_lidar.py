"""The common shape of a serial lidar driver: connect and probe, read revolutions, publish LaserScans, tear down."""

from __future__ import annotations

import asyncio
import logging
from abc import abstractmethod
from typing import Any

import numpy as np
from pydantic import Field

from ...clock import Clock
from ...config_base import Section
from ...errors import DeviceError
from ...messages import MountPose
from ..interfaces import TOPIC_SCAN, LidarDevice, Publish
from ..serial.link import SerialLink
from .revolution import RevolutionAssembler
from .scan_builder import bin_scan

log = logging.getLogger(__name__)

SHUTDOWN_TIMEOUT = 0.3  # [s] bound on the goodbye commands sent before closing the port


class SerialLidarConfig(Section):
    """Options every serial lidar shares."""

    port: str = Field("/dev/mobika-lidar", description="serial device, e.g. the udev symlink")
    baudrate: int = Field(115200, gt=0, description="[bit/s]")
    beams: int = Field(360, ge=16, le=4096, description="bins of the published scan over 360 deg")
    range_min: float = Field(0.15, ge=0, le=1.0, description="[m] closer returns are invalid (nan)")
    range_max: float = Field(12.0, gt=1, le=40, description="[m] farther returns count as none (+inf)")
    first_data_timeout: float = Field(3.0, gt=0, le=30, description="[s] from connect to the first valid sample")
    data_timeout: float = Field(1.0, gt=0, le=10, description="[s] without a valid sample: the device is lost")


Samples = tuple[np.ndarray, np.ndarray, np.ndarray | None]


class SerialLidar(LidarDevice):
    """run(): open the port, probe the device, then publish one LaserScan per revolution on ``scan``.

    Raises DeviceError when the port fails or vanishes, or no valid sample arrives for ``data_timeout``;
    the supervisor then calls run() again, which reopens the port.
    """

    kind = "lidar"

    def __init__(self, publish: Publish, cfg: SerialLidarConfig, mount: MountPose, clock: Clock | None) -> None:
        super().__init__(publish)
        self.cfg, self.mount = cfg, mount
        self.clock = clock or Clock()
        self.link = SerialLink(self.kind)
        self.assembler = RevolutionAssembler()
        self.scans = 0
        self.connects = 0
        self.last_scan_at: float | None = None

    @abstractmethod
    async def _probe(self) -> None:
        """Bring the freshly opened device into streaming state (handshake, start scanning)."""

    @abstractmethod
    def _decode(self, chunk: bytes) -> Samples:
        """Parse received bytes into (clockwise angles [deg], ranges [m], start flags or None)."""

    async def _shutdown(self) -> None:
        """Goodbye commands before the port closes (stop scanning, motor off); the port may be failing."""

    async def _periodic(self) -> bool:
        """Called between reads while streaming (e.g. a health re-check); True if it restarted the stream."""
        return False

    async def run(self) -> None:
        try:
            await self.connect()
            await self._stream()
        except DeviceError as err:
            self.status, self.error = "error", str(err)
            raise
        finally:
            await self._teardown()

    async def connect(self) -> None:
        """Open the port and probe the device; DeviceError if it does not answer."""
        self.status = "connecting"
        self.connects += 1
        self.assembler.reset()
        await self.link.open(self.cfg.port, self.cfg.baudrate)
        await self._probe()
        self.status = "ok"

    def sample_period(self) -> float:
        """Time between two samples [s of robot time], for stamping samples within a chunk."""
        return 0.0

    async def _stream(self) -> None:
        loop = asyncio.get_running_loop()
        timeout = self.cfg.first_data_timeout
        last_valid = loop.time()
        while True:
            chunk = await self.link.read(last_valid + timeout - loop.time())
            if chunk and self.feed(chunk, self.clock.now()):
                last_valid, timeout = loop.time(), self.cfg.data_timeout
            elif loop.time() - last_valid >= timeout:
                raise DeviceError(f"{self.kind}: no valid data for {timeout:.2f} s on {self.cfg.port}")
            if await self._periodic():
                last_valid, timeout = loop.time(), self.cfg.first_data_timeout

    def feed(self, chunk: bytes, t: float) -> int:
        """Decode ``chunk`` (arrived at robot time t [s]), publish completed revolutions; returns samples decoded."""
        angles, ranges, starts = self._decode(chunk)
        if len(angles) == 0:
            return 0
        self.assembler.sample_period = self.sample_period()
        for rev in self.assembler.feed(t, angles, ranges, starts):
            cfg = self.cfg
            scan = bin_scan(
                rev.angles_cw_deg, rev.ranges_m, cfg.beams, cfg.range_min, cfg.range_max,
                rev.stamp, rev.duration, self.mount,
            )
            self.scans += 1
            self.last_scan_at = t
            self.publish(TOPIC_SCAN, scan)
        return len(angles)

    async def _teardown(self) -> None:
        if self.link.is_open:
            try:
                async with asyncio.timeout(SHUTDOWN_TIMEOUT):
                    await self._shutdown()
            except (TimeoutError, DeviceError) as err:
                log.debug("%s: shutdown commands failed: %s", self.kind, err)
        await self.link.close()

    async def close(self) -> None:
        await self._teardown()
        await super().close()

    def health(self) -> dict[str, Any]:
        return {
            **super().health(),
            "port": self.cfg.port,
            "connects": self.connects,
            "scans": self.scans,
            "last_scan_at": self.last_scan_at,
            "bytes_in": self.link.bytes_in,
            "dropped_bytes": self.link.dropped,
            "lost_turns": self.assembler.lost_turns,
            "missed_starts": self.assembler.missed_starts,
        }
