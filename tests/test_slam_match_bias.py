"""Matching on a synthetic corridor (issue 26): the front end recovers a shift of the same scan along the corridor
without bias at every sub-cell phase of the grid (the likelihood field's rasterised walls do not shorten a step);
the loop search's uniqueness tells a corridor whose doors repeat (ambiguous along its axis) from one with a single
door."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from mobika_server.messages import Pose2D
from mobika_server.slam.config import FRONT_END_MATCHER, LOOP_MATCHER, SlamConfig
from mobika_server.slam.icp import PointToLine
from mobika_server.slam.submap import local_matcher

WALLS = [  # segments (x0, y0, x1, y1) [m]: a 2 m wide corridor with two door recesses and an end wall at x = 12 m
    (-2.0, 1.0, 2.0, 1.0), (2.0, 1.0, 2.0, 1.3), (2.0, 1.3, 2.9, 1.3), (2.9, 1.3, 2.9, 1.0), (2.9, 1.0, 12.0, 1.0),
    (-2.0, -1.0, 5.0, -1.0), (5.0, -1.0, 5.0, -1.3), (5.0, -1.3, 5.9, -1.3), (5.9, -1.3, 5.9, -1.0),
    (5.9, -1.0, 12.0, -1.0), (12.0, -1.0, 12.0, 1.0),
]


def corridor_scan(
    x: float, beams: int = 360, walls: list[tuple[float, ...]] = WALLS, heading: float = 0.0
) -> np.ndarray:
    """Base_link points of a 180° scan (first beam at -90°, 0.5° apart) from (x, 0, ``heading``), ray-cast on
    ``walls``."""
    a = heading - math.pi / 2 + np.arange(beams) * math.pi / beams
    d = np.column_stack((np.cos(a), np.sin(a)))
    best = np.full(beams, np.inf)
    for x0, y0, x1, y1 in walls:
        e = np.array([x1 - x0, y1 - y0])
        w = np.array([x0 - x, y0])
        den = d[:, 0] * (-e[1]) - d[:, 1] * (-e[0])
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (w[0] * (-e[1]) - w[1] * (-e[0])) / den
            u = (d[:, 0] * w[1] - d[:, 1] * w[0]) / den
        hit = (np.abs(den) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1)
        best = np.where(hit & (t < best), t, best)
    ok = np.isfinite(best)
    rel = a[ok] - heading
    return np.column_stack((best[ok] * np.cos(rel), best[ok] * np.sin(rel)))


def front_end_match(cloud: np.ndarray, shift: float) -> np.ndarray:
    """The mapper's match of ``cloud`` from the guess (0, 0, 0) against a submap of the same cloud at (shift, 0, 0):
    correlative search and refinement on the likelihood field, then point-to-line ICP."""
    cfg = SlamConfig()
    mcfg = FRONT_END_MATCHER.model_copy(update={"max_range": cfg.max_range})
    matcher, pts = local_matcher(np.array([[shift, 0.0, 0.0]]), [cloud], cfg.match_resolution, mcfg)
    res = matcher.match(cloud, Pose2D(0.0, 0.0, 0.0))
    pose, _ = PointToLine(pts).refine(cloud, np.array(res.pose.as_tuple()))
    return pose


@pytest.mark.parametrize("shift", [0.1, 0.15, 0.2, 0.25, 0.3])
def test_a_shift_along_the_corridor_is_recovered_to_within_one_percent(shift: float) -> None:
    cloud = corridor_scan(0.0)
    pose = front_end_match(cloud, shift)
    assert pose[0] == pytest.approx(shift, rel=0.01)
    assert abs(pose[1]) < 1e-3 and abs(pose[2]) < 1e-3


def test_the_recovered_shift_is_unbiased_over_the_grid_phase() -> None:
    cloud = corridor_scan(0.0)
    shifts = 0.18 + 0.005 * np.arange(10)  # one keyframe step, over two 5 cm cells
    found = np.array([front_end_match(cloud, s)[0] for s in shifts])
    assert abs(float((found - shifts).sum() / shifts.sum())) < 0.002


def doors(at: list[float]) -> list[tuple[float, ...]]:
    """A corridor's walls (y = ±1 m, x from -8 to 8 m) with a 0.9 m wide, 0.3 m deep door recess at each of ``at``
    on the left wall."""
    left, x = [], -8.0
    for d in at:
        left += [(x, 1.0, d, 1.0), (d, 1.0, d, 1.3), (d, 1.3, d + 0.9, 1.3), (d + 0.9, 1.3, d + 0.9, 1.0)]
        x = d + 0.9
    return [*left, (x, 1.0, 8.0, 1.0), (-8.0, -1.0, 8.0, -1.0)]


@pytest.mark.parametrize(("at", "ambiguous"), [([-4.5, -3.0, -1.5, 0.0, 1.5, 3.0, 4.5], True), ([0.0], False)])
def test_a_loop_match_along_repeating_doors_is_ambiguous(at: list[float], ambiguous: bool) -> None:
    """A scan from x = 0 matched from 0.7 m off in a map of five scans around it: with doors every 1.5 m a position
    one door on scores about as well as the right one (refused), with a single door none does."""
    walls = doors(at)
    poses = np.array([[x, 0.0, 0.0] for x in (-1.0, -0.5, 0.0, 0.5, 1.0)])
    matcher, _ = local_matcher(poses, [corridor_scan(x, walls=walls) for x in poses[:, 0]], 0.05, LOOP_MATCHER)
    cfg = SlamConfig()
    scan = corridor_scan(0.0, walls=walls)
    pose, unique = matcher.coarse_unique(scan, Pose2D(0.7, 0.0, 0.0), cfg.loop_unique_distance)
    assert np.abs(pose).max() < 0.05
    assert (unique < cfg.loop_min_unique) == ambiguous


def test_a_uniqueness_distance_the_loop_search_cannot_reach_is_refused() -> None:
    """Beyond the loop search's ±1 m no position would compete and the check would be off without a word."""
    with pytest.raises(ValidationError, match="loop_unique_distance"):
        SlamConfig(loop_unique_distance=2.0)
    assert SlamConfig(loop_unique_distance=1.0).loop_unique_distance == 1.0
