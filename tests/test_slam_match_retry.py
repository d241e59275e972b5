"""The front end's retry (issue 26): in a cluttered room a scan whose odometry step is 25° off, beyond the ±0.12 rad
search, matches poorly; the wider retry search finds the true pose, and without it the wrong step is kept."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mobika_server.messages import LaserScan
from mobika_server.slam.config import SlamConfig
from mobika_server.slam.mapper import GraphSlam


def cluttered_room(seed: int = 0, posts: int = 40) -> np.ndarray:
    """(M, 4) segments (x0, y0, x1, y1) [m]: a 10 x 8 m room around the origin and ``posts`` 0.4 m long ones at
    random inside it (none within 0.8 m of the origin)."""
    rng = np.random.default_rng(seed)
    room = np.array([(-5, -4, 5, -4), (5, -4, 5, 4), (5, 4, -5, 4), (-5, 4, -5, -4)], dtype=float)
    centre = rng.uniform([-4.5, -3.5], [4.5, 3.5], (posts, 2))
    a = rng.uniform(0.0, math.pi, posts)
    half = 0.2 * np.column_stack((np.cos(a), np.sin(a)))
    segs = np.vstack([room, np.hstack((centre - half, centre + half))])
    return segs[np.hypot(*((segs[:, :2] + segs[:, 2:]) / 2).T) > 0.8]


def scan_from_origin(segs: np.ndarray, stamp: float, beams: int = 360) -> LaserScan:
    """A 360° scan from (0, 0, 0) ray-cast on ``segs``."""
    a = -math.pi + 2 * math.pi / beams * np.arange(beams)
    d = np.column_stack((np.cos(a), np.sin(a)))
    p0, e = segs[:, :2], segs[:, 2:] - segs[:, :2]
    den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (p0[None, :, 0] * e[None, :, 1] - p0[None, :, 1] * e[None, :, 0]) / den
        u = (p0[None, :, 0] * d[:, None, 1] - p0[None, :, 1] * d[:, None, 0]) / den
    ranges = np.where((t > 0) & (u >= 0) & (u <= 1), t, np.inf).min(axis=1)
    return LaserScan(stamp, -math.pi, 2 * math.pi / beams, 0.05, 30.0, ranges)


def two_scans_one_wrong_step(cfg: SlamConfig, wrong: float) -> GraphSlam:
    """Two scans from the origin, the odometry turned ``wrong`` [rad] between them."""
    segs = cluttered_room()
    slam = GraphSlam(cfg.model_copy(update={"loop_closure": False}))
    slam.update(np.zeros(3), scan_from_origin(segs, 0.0))
    slam.update(np.array([0.0, 0.0, wrong]), scan_from_origin(segs, 0.1))
    return slam


@pytest.mark.parametrize("wrong_deg", [25.0, -25.0])
def test_a_poor_match_is_retried_wider_and_the_true_pose_recovered(wrong_deg: float) -> None:
    slam = two_scans_one_wrong_step(SlamConfig(), math.radians(wrong_deg))
    assert (slam.stats.retries, slam.stats.retried, slam.stats.matched) == (1, 1, 1)
    assert slam.pose == pytest.approx(np.zeros(3), abs=0.01)


def test_without_the_retry_the_wrong_step_is_kept() -> None:
    slam = two_scans_one_wrong_step(SlamConfig(retry_below_score=0.0), math.radians(25.0))
    assert (slam.stats.retries, slam.stats.matched) == (0, 0)
    assert slam.pose[2] == pytest.approx(math.radians(25.0))


def test_a_good_match_is_not_retried() -> None:
    slam = two_scans_one_wrong_step(SlamConfig(), math.radians(5.0))
    assert (slam.stats.retries, slam.stats.matched) == (0, 1)
    assert slam.pose == pytest.approx(np.zeros(3), abs=0.01)


def test_a_wider_match_under_the_minimum_score_is_not_counted_as_replacing() -> None:
    slam = two_scans_one_wrong_step(SlamConfig(min_match_score=1.0), math.radians(25.0))
    assert (slam.stats.retries, slam.stats.retried, slam.stats.matched) == (1, 0, 0)
    assert slam.pose[2] == pytest.approx(math.radians(25.0))
