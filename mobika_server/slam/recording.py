"""MCAP recordings of a drive (scans, wheel odometry, depth virtual scans) and reading them back for mapping."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.writer import Writer

from ..errors import MobikaError
from ..geometry import wrap_angles
from ..messages import LaserScan, Odometry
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


class RecordingError(MobikaError):
    """A recording cannot be written or read."""


class McapRecorder:
    """Writes messages as JSON (with JSON schemas Foxglove knows) to an MCAP file; log time = message stamp."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        try:
            self._fh: IO[bytes] = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        except OSError as err:
            raise RecordingError(f"cannot create {self.path}: {err}") from err
        self._writer = Writer(self._fh)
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

    def _schema(self, schema: dict) -> int:
        return self._writer.register_schema(schema["title"], "jsonschema", json.dumps(schema).encode())

    def _write(self, topic: str, stamp: float, payload: dict) -> None:
        ns = max(0, round(stamp * 1e9))
        data = json.dumps(payload, separators=(",", ":")).encode()
        self._writer.add_message(self._channels[topic], ns, data, ns, self.counts[topic])
        self.counts[topic] += 1
        self.first_stamp = stamp if self.first_stamp is None else self.first_stamp
        self.last_stamp = stamp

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
        finally:
            self._fh.close()


@dataclass(frozen=True, slots=True)
class Recording:
    """The scans of a recording with the wheel odometry interpolated at each scan's stamp."""

    scans: list[LaserScan]
    odometry: np.ndarray  # (N, 3) [odom] x, y, θ at the scans' stamps
    virtual_scans: int


def read_recording(path: str | os.PathLike[str]) -> Recording:
    """Read /scan and /odom of an MCAP file; scans outside the odometry's time span are dropped."""
    p = Path(path)
    scans: list[LaserScan] = []
    odoms: list[Odometry] = []
    virtual = 0
    try:
        with open(p, "rb") as fh:
            for _, channel, message in make_reader(fh).iter_messages():
                if channel.topic == TOPIC_VIRTUAL_SCAN:
                    virtual += 1
                    continue
                if channel.topic not in (TOPIC_SCAN, TOPIC_ODOM):
                    continue
                msg = json.loads(message.data)
                if channel.topic == TOPIC_SCAN:
                    scans.append(decode_scan(msg))
                else:
                    odoms.append(decode_odometry(msg))
    except (OSError, McapError, ValueError, EOFError) as err:
        raise RecordingError(f"cannot read recording {p}: {err}") from err
    except DecodeError as err:
        raise RecordingError(f"{p}: {err}") from err
    if len(odoms) < 2 or not scans:
        raise RecordingError(f"{p}: needs /odom and /scan messages (has {len(odoms)} odometry, {len(scans)} scans)")
    return _align(scans, odoms, virtual)


def _align(scans: list[LaserScan], odoms: list[Odometry], virtual: int) -> Recording:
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
    return Recording(kept, odo.reshape(-1, 3), virtual)
