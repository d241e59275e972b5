"""An RPLIDAR A1 on a pseudo-terminal: answers requests byte-exactly and streams the simulator's world as nodes."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ...clock import Clock
from ...messages import LaserScan
from ..serial.pty import PtyEmulator
from . import rplidar_codec as rp
from .scan_builder import ranges_at

if TYPE_CHECKING:
    from ...sim.simulator import Simulator

DEFAULT_INFO = rp.DeviceInfo(model=0x18, firmware=(1, 29), hardware=7, serial=bytes(range(0x10, 0x20)))
BITS_PER_BYTE = 10  # 8N1
MAX_BURST = 0.2  # [s] of samples sent at most in one tick after a stall; older ones are skipped


class RplidarEmulator(PtyEmulator):
    """Legacy SCAN at ``sample_rate`` [samples/s] while turning at ``rpm`` [1/min] (A1: 2000 samples/s, 5.5-10 Hz).

    Any request ends a scan (as on the device). RESET reboots for ``reset_time`` [s], prints a boot banner and,
    unless the health state was set ``persistent``, clears it. In protection stop (health error) SCAN is ignored.

    Like a real A1 the sample angles drift from turn to turn (samples per turn are not a whole number) and the
    motor speed may wobble by ``rpm_wobble`` (relative amplitude of a ``wobble_period`` [s] sine). Line noise:
    with ``garbage_every`` = n > 0, ``garbage_bytes`` random bytes precede the start node of every n-th turn.
    """

    def __init__(
        self,
        sim: Simulator,
        clock: Clock,
        rpm: float = 330.0,
        sample_rate: float = 2000.0,
        baudrate: int = 115200,
        info: rp.DeviceInfo = DEFAULT_INFO,
        reset_time: float = 0.02,
        quality: int = 47,
        link_dir: str | Path | None = None,
        rpm_wobble: float = 0.0,
        wobble_period: float = 1.7,
        garbage_every: int = 0,
        garbage_bytes: int = 13,
    ) -> None:
        if sample_rate * rp.NODE_SIZE * BITS_PER_BYTE > baudrate:
            raise ValueError(f"{sample_rate:.0f} samples/s do not fit into {baudrate} bit/s")
        if not 60.0 <= rpm <= 1200.0:
            raise ValueError("rpm must lie in [60, 1200]")
        super().__init__(clock, "rplidar", link_dir)
        self.sim, self.rpm, self.sample_rate, self.baudrate = sim, rpm, sample_rate, baudrate
        self.info, self.reset_time, self.quality = info, reset_time, quality
        if not 0.0 <= rpm_wobble < 0.5:
            raise ValueError("rpm_wobble must lie in [0, 0.5)")
        self.rpm_wobble, self.wobble_period = rpm_wobble, wobble_period
        self.garbage_every, self.garbage_bytes = garbage_every, garbage_bytes
        self._noise = np.random.default_rng(7)
        self.garbage_sent = 0  # [bytes] of line noise injected
        self.health = rp.Health(rp.HEALTH_GOOD)
        self.persistent = False
        self.requests: list[int] = []
        self.resets = 0
        self.boot()

    def boot(self) -> None:
        self._parser = rp.RequestParser()
        self.scanning = False
        self._reset_until: float | None = None
        self._t0 = 0.0
        self._emitted = 0
        self._rev = -1
        self._scan_rev = -1
        self._ranges_scan: LaserScan | None = None

    def set_health(self, status: int, error_code: int = 0, persistent: bool = False) -> None:
        """Report ``status`` (0 good, 1 warning, 2 error = protection stop); a RESET clears it unless persistent."""
        self.health = rp.Health(status, error_code)
        self.persistent = persistent
        if status == rp.HEALTH_ERROR:
            self.scanning = False

    def receive(self, data: bytes) -> None:
        for req in self._parser.feed(data):
            self._handle(req)

    def _handle(self, req: rp.Request) -> None:
        now = self.clock.now()
        self.requests.append(req.cmd)
        if self._reset_until is not None:
            return
        self.scanning = False
        if req.cmd == rp.CMD_RESET:
            self.resets += 1
            self._reset_until = now + self.reset_time
            if not self.persistent:
                self.health = rp.Health(rp.HEALTH_GOOD)
        elif req.cmd in (rp.CMD_SCAN, rp.CMD_FORCE_SCAN):
            if self.health.status != rp.HEALTH_ERROR:
                self.send(rp.encode_descriptor(rp.DESC_SCAN))
                self.scanning, self._t0, self._emitted, self._rev = True, now, 0, -1
        elif req.cmd == rp.CMD_GET_INFO:
            self.send(rp.encode_descriptor(rp.DESC_INFO) + rp.encode_info(self.info))
        elif req.cmd == rp.CMD_GET_HEALTH:
            self.send(rp.encode_descriptor(rp.DESC_HEALTH) + rp.encode_health(self.health))
        elif req.cmd == rp.CMD_GET_SAMPLERATE:
            us = round(1e6 / self.sample_rate)
            self.send(rp.encode_descriptor(rp.DESC_SAMPLERATE) + rp.encode_samplerate(rp.SampleRate(us, us // 2)))

    def _banner(self) -> bytes:
        i = self.info
        return f"RP LIDAR System.\r\nFirmware Ver {i.firmware_str}, HW Ver {i.hardware}\r\n".encode()

    def tick(self) -> None:
        if self.present:  # an unplugged lidar has no power
            self.send(self.emit(self.clock.now()))

    def emit(self, now: float) -> bytes:
        out = b""
        if self._reset_until is not None and now >= self._reset_until:
            self._reset_until = None
            out += self._banner()
        if self.scanning:
            out += self._nodes(now)
        return out

    def _nodes(self, now: float) -> bytes:
        due = int((now - self._t0) * self.sample_rate) - self._emitted
        if due <= 0:
            return b""
        cap = int(self.sample_rate * MAX_BURST)
        if due > cap:
            self._emitted += due - cap
            due = cap
        k = np.arange(self._emitted, self._emitted + due)
        self._emitted += due
        phase = self._phase(k / self.sample_rate)  # [revolutions]
        rev = np.floor(phase).astype(np.int64)
        angle = (phase - rev) * 360.0
        start = rev != np.concatenate(([self._rev], rev[:-1]))
        self._rev = int(rev[-1])
        ranges = np.empty(due)
        for r in np.unique(rev):
            sel = rev == r
            ranges[sel] = ranges_at(self._scan_for(int(r)), angle[sel])
        finite = np.isfinite(ranges)
        q2 = np.where(finite, np.clip(np.round(np.where(finite, ranges, 0.0) * 4000.0), 1, 0xFFFF), 0)
        quality = np.where(finite, self.quality, 0)
        q6 = np.round(angle * 64.0).astype(np.int64) % rp.ANGLE_Q6_FULL
        wire = rp.encode_nodes(start, quality, q6, q2)
        if self.garbage_every <= 0:
            return wire
        noisy = np.flatnonzero(start & (rev % self.garbage_every == 0))
        parts, lo = [], 0
        for i in noisy:
            parts += [wire[lo : i * rp.NODE_SIZE], self._noise.integers(0, 256, self.garbage_bytes, np.uint8).tobytes()]
            lo = i * rp.NODE_SIZE
            self.garbage_sent += self.garbage_bytes
        return b"".join(parts) + wire[lo:]

    def _phase(self, t: np.ndarray) -> np.ndarray:
        """Turns made [revolutions] t [s] after SCAN: rpm/60 · t, plus the integral of the speed wobble."""
        f = self.rpm / 60.0
        if not self.rpm_wobble:
            return t * f
        w = 2.0 * np.pi / self.wobble_period
        return f * (t + self.rpm_wobble * (1.0 - np.cos(w * t)) / w)

    def _scan_for(self, rev: int) -> LaserScan:
        """The simulated scan this revolution samples (one ray cast per turn)."""
        if rev != self._scan_rev or self._ranges_scan is None:
            self._ranges_scan = self.sim.scan()
            self._scan_rev = rev
        return self._ranges_scan
