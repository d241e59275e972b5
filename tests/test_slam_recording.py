"""MCAP recordings: Foxglove schemas, every message back as written, odometry interpolated at scans, bad files."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from mobika_server.messages import LaserScan, MountPose, Odometry, Pose2D, Twist
from mobika_server.slam.recording import McapRecorder, RecordingError, read_recording


def _scan(stamp: float) -> LaserScan:
    ranges = np.linspace(0.5, 4.0, 36)
    ranges[3], ranges[7] = np.inf, np.nan
    return LaserScan(stamp, -math.pi, 2 * math.pi / 36, 0.1, 8.0, ranges, MountPose(0.1, 0.0, 0.2, yaw=0.3))


def test_round_trip_with_foxglove_schemas(tmp_path: Path) -> None:
    path = tmp_path / "drive.mcap"
    rec = McapRecorder(path)
    for k in range(11):
        rec.odometry(Odometry(k * 0.1, Pose2D(k * 0.05, 0.0, math.pi - 0.01 + 0.002 * k), Twist(0.5, 0.02)))
    rec.scan(_scan(0.25))
    rec.scan(_scan(0.55))
    rec.scan(_scan(2.0))  # after the last odometry: dropped
    rec.virtual_scan(_scan(0.3))
    rec.close()
    rec.close()  # idempotent

    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        schemas = {s.name: json.loads(s.data) for s in summary.schemas.values()}
        topics = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        counts = summary.statistics.channel_message_counts
        first = next(m for _, c, m in reader.iter_messages(topics=["/scan"]))
    assert topics == {"/scan": "foxglove.LaserScan", "/odom": "foxglove.PoseInFrame", "/virtual_scan": "foxglove.LaserScan"}
    assert {"timestamp", "frame_id", "pose", "start_angle", "end_angle", "ranges", "intensities"} <= set(
        schemas["foxglove.LaserScan"]["properties"]
    )
    assert sorted(counts.values()) == [1, 3, 11]
    msg = json.loads(first.data)
    assert msg["timestamp"] == {"sec": 0, "nsec": 250_000_000} and msg["frame_id"] == "base_link"
    assert msg["ranges"][3] > msg["range_max"] and msg["ranges"][7] == 0.0  # no return, invalid

    got = read_recording(path)
    assert len(got.scans) == 2 and got.virtual_scans == 1
    s = got.scans[0]
    assert np.isinf(s.ranges[3]) and np.isnan(s.ranges[7])
    assert np.allclose(s.ranges[~np.isin(np.arange(36), [3, 7])], _scan(0).ranges[~np.isin(np.arange(36), [3, 7])])
    assert math.isclose(s.mount.yaw, 0.3, abs_tol=1e-9) and math.isclose(s.angle_min, -math.pi)
    assert math.isclose(got.odometry[0, 0], 0.125, abs_tol=1e-9)  # halfway between 0.2 s and 0.3 s
    # heading interpolated across ±π, not through 0
    assert math.isclose(abs(got.odometry[1, 2]), math.pi, abs_tol=0.02)


def test_bad_recordings_are_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(RecordingError, match="cannot read"):
        read_recording(tmp_path / "missing.mcap")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    with pytest.raises(RecordingError, match="junk.mcap"):
        read_recording(junk)
    empty = tmp_path / "empty.mcap"
    McapRecorder(empty).close()
    with pytest.raises(RecordingError, match="needs /odom and /scan"):
        read_recording(empty)
    with pytest.raises(RecordingError, match="cannot create"):
        McapRecorder(tmp_path / "no" / "dir.mcap")
