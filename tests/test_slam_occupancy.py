"""The built map's walls lie where the surfaces are (a return marks the cell half a cell beyond it), and the front
end's motion prior holds the pose along a corridor whose walls do not fix it."""

from __future__ import annotations

import math

import numpy as np
from conftest import WORLDS

from mobika_server.config import LidarConfig
from mobika_server.localization.config import LocalizationConfig
from mobika_server.localization.likelihood_field import LikelihoodField
from mobika_server.localization.scan_matcher import ScanMatcher
from mobika_server.mapping.map_io import load_map
from mobika_server.messages import Pose2D
from mobika_server.sim.lidar import SimLidar
from mobika_server.sim.world import load_world
from mobika_server.slam.builder import rasterise
from mobika_server.slam.config import SlamConfig
from mobika_server.slam.icp import PointToLine
from mobika_server.slam.mapper import GraphSlam


def _corridor_drive() -> tuple[np.ndarray, list]:
    """True poses along the care home's corridor and scans of them with the simulator's 1 % range noise."""
    world = load_world(WORLDS / "care_home.toml")
    lidar = SimLidar(world, LidarConfig(), 0.01, 0.01, np.random.default_rng(3))
    truth = np.array([(x, 5.3 + 0.1 * math.sin(x), 0.05 * math.cos(x)) for x in np.arange(1.5, 6.0, 0.05)])
    return truth, [lidar.scan(Pose2D(*p), 0.1 * k) for k, p in enumerate(truth)]


def test_localization_on_a_map_built_from_the_true_poses_finds_the_true_pose() -> None:
    """Marking a return's own cell put every wall's face half a cell into the corridor and range noise spilled
    hits a cell further: the EKF's matcher then settled 4-5 cm off the truth on such a map (0.7 cm on the world's)."""
    truth, scans = _corridor_drive()
    built = rasterise(truth, scans, SlamConfig())
    world_map = load_map(WORLDS / "care_home.yaml")
    cfg = LocalizationConfig().matcher
    errors = {}
    for name, grid in (("built", built), ("world", world_map)):
        matcher = ScanMatcher(LikelihoodField(grid, cfg.max_dist), cfg)
        found = [matcher.match_scan(scans[k], Pose2D(*truth[k])).pose for k in range(0, len(truth), 9)]
        errors[name] = np.mean([math.hypot(p.x - t[0], p.y - t[1]) for p, t in zip(found, truth[::9], strict=True)])
    assert errors["world"] < 0.015, errors
    assert errors["built"] < 0.02, errors  # 0.051 m before


def test_the_motion_prior_holds_the_pose_along_a_corridor() -> None:
    wall = np.arange(-5.0, 5.0, 0.02)
    reference = np.vstack([np.column_stack((wall, np.full_like(wall, y))) for y in (-0.8, 0.8)])
    scan = reference[np.abs(reference[:, 0]) < 3.0][::3]  # seen from the origin: nothing fixes x
    icp = PointToLine(reference)
    start = np.array([0.04, 0.03, 0.01])
    free, _ = icp.refine(scan, start)
    held, _ = icp.refine(scan, start, prior=np.zeros(3), prior_sigma=np.array([0.005, 0.005, 0.005]))
    assert abs(free[1]) < 1e-3 and abs(free[2]) < 1e-3  # the walls fix y and the heading either way
    assert abs(free[0] - 0.04) < 1e-3  # without a prior the pose stays wherever it started along the corridor
    assert abs(held[0]) < 1e-3 and abs(held[1]) < 1e-3  # the prediction holds it
    # a prediction 2 cm off across the corridor: the walls and the prior share y by their information, each point
    # 1 / huber² (all residuals within the Huber width), the prior 1 / σ²
    sigma, huber = 0.005, 0.03
    pulled, _ = icp.refine(scan, np.zeros(3), prior=np.array([0.0, 0.02, 0.0]), prior_sigma=np.full(3, sigma))
    expected = 0.02 * sigma**-2 / (sigma**-2 + len(scan) / huber**2)
    assert abs(pulled[1] - expected) < 2e-4, (pulled, expected)


def test_the_front_end_prior_grows_with_the_motion_and_can_be_turned_off() -> None:
    cfg = SlamConfig()
    sigma = GraphSlam(cfg)._prior_sigma(np.array([0.3, 0.4, 0.2]))  # 0.5 m and 0.2 rad since the last scan
    xy = cfg.prior_sigma_xy + cfg.prior_sigma_rel * 0.5
    theta = cfg.prior_sigma_theta + cfg.prior_sigma_rel * 0.2 + cfg.prior_sigma_theta_per_m * 0.5
    np.testing.assert_allclose(sigma, [xy, xy, theta])
    assert GraphSlam(SlamConfig(prior_sigma_xy=0.0))._prior_sigma(np.zeros(3)) is None
