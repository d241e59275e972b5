"""Lost in one of two rooms that look alike: the robot turns for more views and takes the room that fits best in
several of them, or, when the rooms are the same, says after a full turn that it cannot find itself and stops."""

from __future__ import annotations

import math

import numpy as np
from test_relocalization import synthetic_scan

from mobika_server.localization.ekf import EkfLocalizer
from mobika_server.localization.global_search import GlobalSearch
from mobika_server.localization.relocalization import Relocalizer
from mobika_server.mapping.grid import FREE, OCCUPIED, OccupancyGrid
from mobika_server.messages import Odometry, Pose2D, Twist

DT = 0.2  # [s] scan and control period of the test
TRUTH = Pose2D(4.6, 1.5, 0.3)  # in the east room


def two_rooms(bed_shift: int) -> OccupancyGrid:
    """Two closed 2.9 x 2.4 m rooms side by side at 5 cm, a bed in each; the east one's ``bed_shift`` cells east."""
    data = np.full((50, 121), FREE, dtype=np.int8)
    data[[0, -1], :] = OCCUPIED
    data[:, [0, 60, -1]] = OCCUPIED
    data[1:16, 5:25] = OCCUPIED  # the west room's bed, along the south wall
    data[1:16, 65 + bed_shift : 85 + bed_shift] = OCCUPIED
    return OccupancyGrid(data, 0.05, (0.0, 0.0, 0.0))


def lost_in(grid: OccupancyGrid, seconds: float) -> tuple[EkfLocalizer, Relocalizer, float]:
    """The robot believes it is elsewhere, stands in the east room and is left to find itself: scans,
    searches and the relocalizer's turns in place, stepped at DT; returns the filter, the relocalizer and the
    odometry heading turned [rad]."""
    ekf = EkfLocalizer(grid)
    reloc = Relocalizer(ekf, GlobalSearch(grid, ekf.field))
    ekf.set_pose(Pose2D(1.0, 1.9, 2.0), Odometry(0.0, Pose2D(), Twist()))  # a wrong belief: the scans say lost
    th = 0.0
    for k in range(1, int(seconds / DT) + 1):
        t = k * DT
        odom = Odometry(t, Pose2D(0.0, 0.0, th), Twist())
        ekf.predict(odom)
        scan = synthetic_scan(grid, Pose2D(TRUTH.x, TRUTH.y, TRUTH.theta + th), stamp=t)
        ekf.correct(scan, t)
        reloc.add_scan(scan)
        job = reloc.step(t, odom)
        if job is not None:
            reloc.finish(t, job.run())
        cmd = reloc.turn_command(odom)
        if cmd is not None:
            th += cmd.angular * DT
    return ekf, reloc, th


def test_of_two_rooms_alike_the_one_that_fits_best_from_every_side_is_taken_and_verified() -> None:
    ekf, reloc, turned = lost_in(two_rooms(bed_shift=2), 40.0)  # the east bed 10 cm further east
    p = ekf.pose()
    assert ekf.quality == "ok" and reloc.status.relocalized == 1, reloc.status.message
    assert math.hypot(p.x - TRUTH.x, p.y - TRUTH.y) < 0.05
    assert turned >= math.pi / 2  # it turned for the views


def test_of_two_rooms_the_same_none_is_taken_and_after_a_full_turn_the_robot_says_so_and_stops() -> None:
    ekf, reloc, turned = lost_in(two_rooms(bed_shift=0), 60.0)
    st = reloc.status
    assert ekf.quality == "lost" and st.relocalized == 0
    assert st.state == "gave_up" and st.message.startswith("cannot find itself")
    assert "places fit the scan about equally" in st.message
    assert 2 * math.pi - 0.2 <= turned <= 2 * math.pi + 0.3  # one full turn, then no more
    searches = st.searches
    odom = Odometry(61.0, Pose2D(0.0, 0.0, turned), Twist())
    assert reloc.step(61.0, odom) is None and reloc.turn_command(odom) is None and st.searches == searches
    moved = Odometry(62.0, Pose2D(0.5, 0.0, turned), Twist())  # pushed half a metre: it searches again
    assert reloc.step(62.0, moved) is not None
