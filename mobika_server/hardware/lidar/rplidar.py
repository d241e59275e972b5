"""Slamtec RPLIDAR A1 driver: motor via DTR, STOP, health check with RESET, GET_INFO, SCAN, then scan nodes."""

from __future__ import annotations

import asyncio
import logging
from typing import Any, Literal

from pydantic import Field

from ...clock import Clock
from ...errors import DeviceError
from ...messages import MountPose
from ..interfaces import Publish
from . import rplidar_codec as rp
from .serial_lidar import Samples, SerialLidar, SerialLidarConfig

log = logging.getLogger(__name__)

LEGACY_SAMPLE_US = 476  # [us] per sample of firmware without GET_SAMPLERATE (the SDK's default)
STOP_SETTLE = 0.01  # [s] after STOP (the protocol asks >= 1 ms) so that nodes in flight arrive and are dropped
COMMAND_NAMES = {
    rp.CMD_STOP: "STOP", rp.CMD_RESET: "RESET", rp.CMD_SCAN: "SCAN", rp.CMD_FORCE_SCAN: "FORCE_SCAN",
    rp.CMD_GET_INFO: "GET_INFO", rp.CMD_GET_HEALTH: "GET_HEALTH", rp.CMD_GET_SAMPLERATE: "GET_SAMPLERATE",
}


class RplidarConfig(SerialLidarConfig):
    baudrate: int = Field(115200, gt=0, description="[bit/s] A1, A2M8: 115200; A2M12, A3: 256000")
    scan_mode: Literal["standard", "force"] = Field(
        "standard", description="legacy SCAN, or FORCE_SCAN (streams even before the rotation speed is stable)"
    )
    motor_dtr: bool = Field(True, description="switch the motor with DTR (A1 USB adapter: DTR low = motor on)")
    spin_up: float = Field(0.5, ge=0, le=5, description="[s] after motor on, before the first request")
    response_timeout: float = Field(1.0, gt=0, le=10, description="[s] for the answer to a request")
    reset_wait: float = Field(2.0, ge=0.002, le=10, description="[s] after RESET, while the core reboots")
    health_retries: int = Field(2, ge=0, le=10, description="RESETs before a health error is fatal")
    health_interval: float = Field(
        0.0, ge=0, le=3600, description="[s] re-check health while scanning (costs a turn); 0 = at connect only"
    )


class RplidarDevice(SerialLidar):
    """An RPLIDAR A1 (legacy SCAN mode) on a serial port; publishes LaserScan on ``scan``."""

    kind = "rplidar"

    def __init__(
        self,
        publish: Publish,
        cfg: RplidarConfig | None = None,
        mount: MountPose | None = None,
        clock: Clock | None = None,
    ) -> None:
        self.cfg: RplidarConfig = cfg or RplidarConfig()
        super().__init__(publish, self.cfg, mount or MountPose(), clock)
        self.parser = rp.NodeStreamParser()
        self.info: rp.DeviceInfo | None = None
        self.device_health: rp.Health | None = None
        self.samplerate: rp.SampleRate | None = None
        self.resets = 0
        self._dtr_warned = False
        self._next_check = 0.0

    async def _probe(self) -> None:
        cfg = self.cfg
        self._motor(True)
        await asyncio.sleep(cfg.spin_up)
        await self._stop_scan()
        await self._ensure_healthy()
        self.info = rp.parse_info(await self._exchange(rp.CMD_GET_INFO, rp.DESC_INFO))
        self.samplerate = None
        if self.info.firmware >= (1, 17):
            self.samplerate = rp.parse_samplerate(await self._exchange(rp.CMD_GET_SAMPLERATE, rp.DESC_SAMPLERATE))
        log.info(
            "rplidar on %s: model %#04x, firmware %s, hardware %d, serial %s",
            cfg.port, self.info.model, self.info.firmware_str, self.info.hardware, self.info.serial_hex,
        )
        await self._start_scan()

    def sample_period(self) -> float:
        us = self.samplerate.standard_us if self.samplerate else LEGACY_SAMPLE_US
        return us * 1e-6 * self.clock.scale

    def _decode(self, chunk: bytes) -> Samples:
        batch = self.parser.feed(chunk)
        return batch.angle_deg, batch.ranges_m(), batch.start

    def _motor(self, on: bool) -> None:
        if not self.cfg.motor_dtr:
            return
        if not self.link.set_dtr(not on) and not self._dtr_warned:
            self._dtr_warned = True
            log.info("rplidar: %s has no DTR line (a pseudo-terminal?): motor control skipped", self.cfg.port)

    async def _exchange(self, cmd: int, desc: rp.Descriptor) -> bytes:
        """Send a request and return the payload of its single response."""
        async with self.link.lock:
            self.link.discard_input()
            self.link.write_nowait(rp.encode_request(cmd))
            payload, _ = await self._response(cmd, desc)
            return payload

    async def _response(self, cmd: int, desc: rp.Descriptor) -> tuple[bytes, bytes]:
        """Wait for ``desc`` and the payload of a single response; returns (payload, the bytes after it)."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + self.cfg.response_timeout
        expected = rp.encode_descriptor(desc)
        size = desc.length if desc.mode == rp.MODE_SINGLE else 0
        buf = b""
        while True:
            i = buf.find(expected)
            if i >= 0 and len(buf) >= i + rp.DESCRIPTOR_SIZE + size:
                body = i + rp.DESCRIPTOR_SIZE
                return buf[body : body + size], buf[body + size :]
            left = deadline - loop.time()
            if left <= 0:
                raise DeviceError(
                    f"rplidar: no answer to {COMMAND_NAMES.get(cmd, hex(cmd))} within "
                    f"{self.cfg.response_timeout:.2f} s on {self.cfg.port} ({len(buf)} bytes of something else)"
                )
            buf += await self.link.read(left)

    async def _send(self, cmd: int) -> None:
        async with self.link.lock:
            self.link.write_nowait(rp.encode_request(cmd))

    async def _stop_scan(self) -> None:
        await self._send(rp.CMD_STOP)
        await asyncio.sleep(STOP_SETTLE)
        self.link.discard_input()
        self.parser.reset()
        self.assembler.reset()

    async def _reset(self) -> None:
        self.resets += 1
        await self._send(rp.CMD_RESET)
        await asyncio.sleep(self.cfg.reset_wait)
        self.link.discard_input()

    async def _ensure_healthy(self) -> None:
        """GET_HEALTH; on warning or error RESET and ask again; an error that survives every RESET is fatal."""
        retries = self.cfg.health_retries
        for attempt in range(retries + 1):
            health = rp.parse_health(await self._exchange(rp.CMD_GET_HEALTH, rp.DESC_HEALTH))
            self.device_health = health
            if health.status == rp.HEALTH_GOOD:
                self.error = None
                return
            log.warning("rplidar: health %s (code %#06x), attempt %d", health.name, health.error_code, attempt + 1)
            if attempt < retries:
                await self._reset()
        note = f"rplidar: health {health.name} (code {health.error_code:#06x}) after {retries} resets"
        if health.status != rp.HEALTH_WARNING:
            raise DeviceError(note)
        self.error = note

    async def _start_scan(self) -> None:
        cmd = rp.CMD_FORCE_SCAN if self.cfg.scan_mode == "force" else rp.CMD_SCAN
        async with self.link.lock:
            self.link.discard_input()
            self.link.write_nowait(rp.encode_request(cmd))
            _, rest = await self._response(cmd, rp.DESC_SCAN)
        self.parser.reset()
        self.assembler.reset()
        self._next_check = asyncio.get_running_loop().time() + self.cfg.health_interval
        if rest:
            self.feed(rest, self.clock.now())

    async def _periodic(self) -> bool:
        if not self.cfg.health_interval or asyncio.get_running_loop().time() < self._next_check:
            return False
        await self._stop_scan()
        await self._ensure_healthy()
        await self._start_scan()
        return True

    async def _shutdown(self) -> None:
        await self._send(rp.CMD_STOP)
        await asyncio.sleep(STOP_SETTLE)
        self._motor(False)

    def health(self) -> dict[str, Any]:
        info, h, sr = self.info, self.device_health, self.samplerate
        return {
            **super().health(),
            "model": None if info is None else info.model,
            "firmware": None if info is None else info.firmware_str,
            "hardware": None if info is None else info.hardware,
            "serial": None if info is None else info.serial_hex,
            "device_health": None if h is None else h.name,
            "device_error_code": None if h is None else h.error_code,
            "sample_us": None if sr is None else sr.standard_us,
            "resets": self.resets,
            "nodes": self.parser.nodes,
            "parse_errors": self.parser.errors,
            "skipped_bytes": self.parser.skipped,
        }
