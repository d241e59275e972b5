"""The CARMEN reader reads what each log says: beam spacing from PARAM lines checked against the beam count,
max range and laser offset, ROBOTLASER1 lines with their own geometry, ODOM lines, and errors naming the line."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mobika_server.slam.carmen import LogError, read_carmen

DATA = Path(__file__).parent / "data" / "datasets"


def test_csail_361_beams_over_180_degrees_are_half_a_degree_apart_edge_to_edge() -> None:
    log = read_carmen(DATA / "csail-excerpt.log")
    s = log.scans[1]
    assert len(log.scans) == 3 and len(s.ranges) == 361
    assert s.angle_increment == pytest.approx(math.radians(0.5), rel=1e-5)
    assert s.angle_min == pytest.approx(-math.pi / 2, rel=1e-5) and s.angle_max == pytest.approx(math.pi / 2, rel=1e-5)
    assert s.range_max == 50.0 and np.isinf(log.scans[0].ranges[:10]).all()  # 81.91 m ≥ robot_front_laser_max: no return
    assert s.ranges[0] == 6.08 and s.ranges[5] == 4.05
    assert log.poses[0] == pytest.approx([0.154, 0.068, 0.562729]) and log.odom.shape == (2, 4)
    assert log.odom[0].tolist() == [0.0, 0.154, 0.068, 0.562729]


def test_fr079_360_beams_at_half_a_degree_start_at_minus_90_and_the_lines_laser_pose_is_the_mount() -> None:
    """As CARMEN reads a FLASER line: the first beam at -90°, 360 beams to +89.5°; the corrected log writes one
    pose as the laser's and the robot's, so the laser is there (PARAM's -0.04 m offset is the raw log's)."""
    log = read_carmen(DATA / "freiburg-079-excerpt.log")
    s = log.scans[0]
    assert len(s.ranges) == 360 and s.angle_increment == pytest.approx(math.radians(0.5))
    assert s.angle_min == pytest.approx(math.radians(-90.0)) and s.angle_max == pytest.approx(math.radians(89.5))
    assert s.mount.x == 0.0 and s.mount.y == 0.0 and s.range_max == 80.0
    assert log.geometry == ["0.5° apart from -90.00°, max 80 m (PARAM)"]


def test_aces_without_geometry_params_is_180_beams_1_degree_apart_from_minus_90() -> None:
    log = read_carmen(DATA / "aces-excerpt.log")
    s = log.scans[0]
    assert len(s.ranges) == 180 and s.angle_increment == pytest.approx(math.radians(1.0))
    assert s.angle_min == pytest.approx(math.radians(-90.0)) and s.angle_max == pytest.approx(math.radians(89.0))
    assert "180° assumed" in log.geometry[0]


def test_the_laser_pose_of_a_raw_line_gives_the_mount_and_without_one_param_does(tmp_path: Path) -> None:
    ranges = " ".join(["2.0"] * 180)
    f = tmp_path / "raw.log"
    f.write_text(  # heading 90°: the laser 0.04 m behind the robot is 0.04 m below it in y
        "PARAM robot_frontlaser_offset 0.25 0 h 0\n"
        f"FLASER 180 {ranges} 1.0 1.96 1.5707963 1.0 2.0 1.5707963 1.0 h 1.0\n"
        f"FLASER 180 {ranges} 0 0 0 1.0 2.0 1.5707963 2.0 h 2.0\n"
    )
    log = read_carmen(f)
    mount = log.scans[0].mount
    assert mount.x == pytest.approx(-0.04, abs=1e-6) and mount.y == pytest.approx(0.0, abs=1e-6)
    assert log.scans[1].mount.x == 0.25  # no laser pose on the line: PARAM's offset
    assert log.poses[0] == pytest.approx([1.0, 2.0, 1.5707963])


def test_a_beam_count_that_fits_no_param_geometry_is_an_error_naming_the_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.log"
    ranges = " ".join(["1.0"] * 180)
    bad.write_text(
        "PARAM laser_front_laser_resolution 0.5 1.0 host 1.0\n"
        f"FLASER 180 {ranges} 0 0 0 0 0 0 2.0 host 2.0\n"
    )
    with pytest.raises(LogError, match=r"bad.log:2: 180 beams do not fit a 180° field of view at 0.5° resolution"):
        read_carmen(bad)


def test_fov_in_degrees_and_radians_both_read(tmp_path: Path) -> None:
    ranges = " ".join(["2.0"] * 201)
    for fov in ("100", "1.745329"):
        f = tmp_path / f"lms-{fov}.log"
        f.write_text(
            f"PARAM laser_front_laser_fov {fov} 0 h 0\nPARAM laser_front_laser_resolution 0.5 0 h 0\n"
            f"FLASER 201 {ranges} 1 2 0.5 1 2 0.5 3.0 h 3.0\n"
        )
        s = read_carmen(f).scans[0]
        assert s.angle_min == pytest.approx(math.radians(-50), rel=1e-5)
        assert s.angle_increment == pytest.approx(math.radians(0.5), rel=1e-5)


def _robotlaser(n: int, fov_deg: float, res_deg: float) -> str:
    ranges = " ".join(f"{1.0 + 0.01 * k:.2f}" for k in range(n))
    start = -math.radians(fov_deg) / 2
    return (
        f"ROBOTLASER1 0 {start:.6f} {math.radians(fov_deg):.6f} {math.radians(res_deg):.6f} 30.0 0.01 0 {n} {ranges} "
        f"0 10.0 20.1 1.5707963 10.0 20.0 1.5707963 0.3 0.0 0.1 0.1 0.0 5.5 host 5.6\n"
    )


def test_robotlaser1_lines_carry_their_own_geometry_and_robot_pose(tmp_path: Path) -> None:
    f = tmp_path / "new.log"
    f.write_text(_robotlaser(181, 180.0, 1.0) + _robotlaser(181, 180.0, 1.0))
    log = read_carmen(f)
    s = log.scans[0]
    assert log.laser == "ROBOTLASER1" and len(log.scans) == 2
    assert s.angle_increment == pytest.approx(math.radians(1.0), rel=1e-4) and s.range_max == 30.0
    assert s.angle_min == pytest.approx(-math.pi / 2, rel=1e-5) and s.stamp == 5.5
    assert log.poses[0] == pytest.approx([10.0, 20.0, 1.5707963])
    assert s.mount.x == pytest.approx(0.1) and s.mount.y == pytest.approx(0.0, abs=1e-6)  # laser 0.1 m ahead
    bad = tmp_path / "bad.log"
    bad.write_text(_robotlaser(181, 180.0, 0.5))
    with pytest.raises(LogError, match=r"bad.log:1: 181 beams do not cover the line's 180° field of view at 0.5°"):
        read_carmen(bad)


def test_rear_laser_lines_point_backwards_and_a_log_without_the_laser_says_so(tmp_path: Path) -> None:
    f = tmp_path / "rear.log"
    ranges = " ".join(["3.0"] * 180)
    f.write_text(f"PARAM robot_rearlaser_offset 0.2 0 h 0\nRLASER 180 {ranges} 0 0 0 0 0 0 1.0 h 1.0\n")
    s = read_carmen(f, "RLASER").scans[0]
    assert s.mount.yaw == pytest.approx(math.pi) and s.mount.x == pytest.approx(-0.2)
    assert np.all(s.points_base()[:, 0] < 0)
    with pytest.raises(LogError, match="no FLASER lines"):
        read_carmen(f)
    trunc = tmp_path / "trunc.log"
    trunc.write_text(f"FLASER 180 {' '.join(['1'] * 100)}\n")
    with pytest.raises(LogError, match=r"trunc.log:1: malformed FLASER line"):
        read_carmen(trunc)
