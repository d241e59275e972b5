"""MCAP recordings of a drive (scans, wheel odometry, depth virtual scans), flushed as they go, and reading them back
(a killed recording up to its damage) for mapping."""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import numpy as np
from mcap.exceptions import McapError
from mcap.writer import Writer

from ..geometry import wrap_angles
from ..messages import LaserScan, Odometry
from .mcap_scan import ScanReport, scan_messages
from .recording_check import RecordingError
from .schemas import (
    LASER_SCAN_SCHEMA,
    POSE_IN_FRAME_SCHEMA,
    DecodeError,
    decode_odometry,
    decode_scan,
    encode_odometry,
    encode_scan,
)

TOPIC_SCAN, TOPIC_ODOM, TOPIC_VIRTUAL_SCAN = "/scan", "/odom", "/virtual_scan"


class McapRecorder:
    """Writes messages as JSON (with JSON schemas Foxglove knows) to an MCAP file; log time = message stamp.

    The chunk in progress is closed, written and fsync'd when ``flush_interval`` seconds of ``clock`` have passed
    since the last flush or it holds ``flush_bytes``: a recording killed mid-way keeps all but its last seconds.
    The file is created 0600 (a home's floor plan and its residents' movements)."""

    def __init__(
        self,
        path: str | os.PathLike[str],
        flush_interval: float = 2.0,
        flush_bytes: int = 256 * 1024,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.path = Path(path)
        try:
            fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
            os.fchmod(fd, 0o600)
            self._fh: IO[bytes] = os.fdopen(fd, "wb")
        except OSError as err:
            raise RecordingError(f"cannot create {self.path}: {err}") from err
        self._writer = Writer(self._fh, chunk_size=flush_bytes)
        self._writer.start(profile="", library="mobika-server")
        scan_schema = self._schema(LASER_SCAN_SCHEMA)
        pose_schema = self._schema(POSE_IN_FRAME_SCHEMA)
        self._channels = {
            TOPIC_SCAN: self._writer.register_channel(TOPIC_SCAN, "json", scan_schema),
            TOPIC_ODOM: self._writer.register_channel(TOPIC_ODOM, "json", pose_schema),
            TOPIC_VIRTUAL_SCAN: self._writer.register_channel(TOPIC_VIRTUAL_SCAN, "json", scan_schema),
        }
        self.counts = dict.fromkeys(self._channels, 0)
        self.first_stamp: float | None = None
        self.last_stamp: float | None = None
        self.closed = False
        self.flushes = 0
        self._interval, self._clock = flush_interval, clock
        self._flushed_at = clock()
        self._synced_bytes = 0
        self._sync()

    def _schema(self, schema: dict) -> int:
        return self._writer.register_schema(schema["title"], "jsonschema", json.dumps(schema).encode())

    def _write(self, topic: str, stamp: float, payload: dict) -> None:
        ns = max(0, round(stamp * 1e9))
        data = json.dumps(payload, separators=(",", ":")).encode()
        self._writer.add_message(self._channels[topic], ns, data, ns, self.counts[topic])
        self.counts[topic] += 1
        self.first_stamp = stamp if self.first_stamp is None else self.first_stamp
        self.last_stamp = stamp
        if self._clock() - self._flushed_at >= self._interval:
            self._writer.flush()  # closes the chunk in progress
            self._sync()
        elif self._fh.tell() > self._synced_bytes:  # the writer closed a full chunk by itself
            self._sync()

    def _sync(self) -> None:
        """Hand everything written to the disk (flush + fsync)."""
        try:
            self._fh.flush()
            os.fsync(self._fh.fileno())
        except OSError as err:
            raise RecordingError(f"cannot write {self.path}: {err}") from err
        self._synced_bytes = self._fh.tell()
        self._flushed_at = self._clock()
        self.flushes += 1

    def scan(self, scan: LaserScan) -> None:
        self._write(TOPIC_SCAN, scan.stamp, encode_scan(scan))

    def virtual_scan(self, scan: LaserScan) -> None:
        self._write(TOPIC_VIRTUAL_SCAN, scan.stamp, encode_scan(scan))

    def odometry(self, odom: Odometry) -> None:
        self._write(TOPIC_ODOM, odom.stamp, encode_odometry(odom))

    def close(self) -> None:
        """Write the summary and index; the file is complete only after this."""
        if self.closed:
            return
        self.closed = True
        try:
            self._writer.finish()
            self._sync()
        finally:
            self._fh.close()


@dataclass(frozen=True, slots=True)
class Recording:
    """The scans of a recording with the wheel odometry interpolated at each scan's stamp."""

    scans: list[LaserScan]
    odometry: np.ndarray  # (N, 3) [odom] x, y, θ at the scans' stamps
    virtual_scans: int
    report: ScanReport  # how much of the file was read (all, or up to the damage of an interrupted recording)


def read_recording(path: str | os.PathLike[str]) -> Recording:
    """Read /scan and /odom of an MCAP file, a truncated one up to its damage (``report`` says how much);
    scans outside the odometry's time span are dropped."""
    p = Path(path)
    scans: list[LaserScan] = []
    odoms: list[Odometry] = []
    virtual = 0
    report = ScanReport(str(p))
    try:
        for topic, message in scan_messages(p, report):
            if topic == TOPIC_VIRTUAL_SCAN:
                virtual += 1
            elif topic == TOPIC_SCAN:
                scans.append(decode_scan(json.loads(message.data)))
            elif topic == TOPIC_ODOM:
                odoms.append(decode_odometry(json.loads(message.data)))
    except DecodeError as err:
        raise RecordingError(f"{p}: {err}") from err
    except (OSError, McapError, ValueError) as err:
        raise RecordingError(f"cannot read recording {p}: {err}") from err
    if len(odoms) < 2 or not scans:
        damage = "" if report.damage is None else f"; {report.sentence()}"
        raise RecordingError(
            f"{p}: needs /odom and /scan messages (has {len(odoms)} odometry, {len(scans)} scans){damage}"
        )
    return _align(scans, odoms, virtual, report)


def _align(scans: list[LaserScan], odoms: list[Odometry], virtual: int, report: ScanReport) -> Recording:
    t = np.array([o.stamp for o in odoms])
    order = np.argsort(t, kind="stable")
    t = t[order]
    xyz = np.array([o.pose.as_tuple() for o in odoms])[order]
    th = np.unwrap(xyz[:, 2])
    kept = [s for s in scans if t[0] <= s.stamp <= t[-1]]
    ts = np.array([s.stamp for s in kept])
    odo = np.column_stack((np.interp(ts, t, xyz[:, 0]), np.interp(ts, t, xyz[:, 1]), np.interp(ts, t, th)))
    if len(odo):
        odo[:, 2] = wrap_angles(odo[:, 2])
    return Recording(kept, odo.reshape(-1, 3), virtual, report)
