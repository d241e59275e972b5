"""A serial lidar driver fed its emulator's bytes in virtual time, without a pty: deterministic, as fast as the CPU."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ...messages import LaserScan
from . import rplidar_codec as rp
from .rplidar import RplidarDevice
from .serial_lidar import SerialLidar


class ManualClock:
    """Robot time [s] that moves only when told (``scale`` 1: one robot second per second)."""

    scale = 1.0

    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t


@dataclass
class LockstepLidar:
    """Feeds ``emu.emit(t)`` to ``driver.feed(chunk, t)`` every ``tick`` [s]; records scans with their arrival time.

    Both must share ``clock`` (a :class:`ManualClock`); an RPLIDAR emulator is put into SCAN mode first and the
    driver told its sample time, as the handshake would.
    """

    emu: object
    driver: SerialLidar
    clock: ManualClock
    tick: float = 0.01
    scans: list[tuple[float, LaserScan]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.driver.publish = lambda topic, msg: self.scans.append((self.clock.now(), msg))
        if isinstance(self.driver, RplidarDevice):
            rate = self.emu.sample_rate
            self.emu.receive(rp.encode_request(rp.CMD_SCAN))
            self.driver.samplerate = rp.SampleRate(round(1e6 / rate), round(5e5 / rate))

    def run(self, seconds: float, each_tick: Callable[[float], None] | None = None) -> None:
        """Advance ``seconds`` of robot time; ``each_tick(t)`` runs after the bytes of every tick were fed."""
        steps = round(seconds / self.tick)
        t0 = self.clock.now()
        for i in range(1, steps + 1):
            self.clock.t = t = t0 + i * self.tick
            chunk = self.emu.emit(t)
            if chunk:
                self.driver.feed(chunk, t)
            if each_tick is not None:
                each_tick(t)

    def null_fraction(self, skip: int = 1) -> float:
        """Share of beams that are nan (no measurement) over the scans after the first ``skip``."""
        ranges = [s.ranges for _, s in self.scans[skip:]]
        return float(np.mean(np.isnan(np.concatenate(ranges)))) if ranges else float("nan")

    def scan_rate(self) -> float:
        """[Hz] scans published per second between the first and the last arrival."""
        if len(self.scans) < 2:
            return 0.0
        return (len(self.scans) - 1) / (self.scans[-1][0] - self.scans[0][0])
