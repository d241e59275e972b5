"""A long stand: the same view scan after scan is one measurement (the covariance keeps the match's own), and a
pulled match while the predicted pose agrees with the map is rejected without counting against the pose."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import pytest
from conftest import WORLDS
from test_ekf import new_sim

from mobika_server.localization.ekf import EkfLocalizer, Measurement
from mobika_server.mapping.grid import OccupancyGrid
from mobika_server.mapping.map_io import load_map
from mobika_server.messages import Pose2D
from mobika_server.sim.simulator import Simulator

DT = 0.02  # [s] lockstep period


@pytest.fixture(scope="module")
def grid() -> OccupancyGrid:
    return load_map(WORLDS / "care_home.yaml")


def stand(ekf: EkfLocalizer, sim: Simulator, seconds: float) -> None:
    """Stand still: odometry every DT, a correction offered with every scan period (5 Hz)."""
    for k in range(round(seconds / DT)):
        sim.step(DT)
        ekf.predict(sim.odometry())
        if k % 10 == 9:
            ekf.correct(sim.scan(), sim.time)


def pulled(ekf: EkfLocalizer, sim: Simulator, dx: float) -> str:
    """One correction whose match is pulled ``dx`` [m] east (beams on a person the map does not hold), a standing
    period (1 s) after the previous one: status."""
    for _ in range(50):
        sim.step(DT)
        ekf.predict(sim.odometry())
    job = ekf.prepare(sim.scan(), sim.time + 10.0)  # past any rate limit
    m = job.measure()
    p = m.match.pose
    moved = replace(m.match, pose=Pose2D(p.x + dx, p.y, p.theta))
    return ekf.apply(job, Measurement(moved, m.at_match, m.at_guess)).status


def test_after_minutes_standing_the_covariance_keeps_a_single_matchs_and_a_pulled_match_is_no_reason_to_be_lost(
    grid: OccupancyGrid, tmp_path: Path
) -> None:
    sim = new_sim(tmp_path)
    ekf = EkfLocalizer(grid)
    ekf.set_pose(sim.truth(), sim.odometry())
    stand(ekf, sim, 120.0)  # 600 corrections of the same view
    d = ekf.diagnostics()
    assert math.hypot(d["sigma_x"], d["sigma_y"]) >= ekf.cfg.matcher.min_sigma_xy  # 1.6 mm before: hundreds fused
    assert ekf.quality == "ok"
    before = ekf.pose()
    for _ in range(6):  # beyond lost_matches: pulled 3 cm, as beams on a person beside the robot pull the match
        pulled(ekf, sim, 0.03)
    assert ekf.quality == "ok"  # lost before
    p = ekf.pose()
    assert math.hypot(p.x - before.x, p.y - before.y) <= 0.03 + 0.005  # the pull at most, and a match's noise


def test_a_match_pulled_far_while_the_prediction_agrees_with_the_map_is_rejected_not_counted(
    grid: OccupancyGrid, tmp_path: Path
) -> None:
    sim = new_sim(tmp_path)
    ekf = EkfLocalizer(grid)
    ekf.set_pose(sim.truth(), sim.odometry())
    stand(ekf, sim, 2.0)
    statuses = [pulled(ekf, sim, 0.25) for _ in range(6)]
    assert statuses == ["rejected_gate"] * 6  # far beyond any gate
    assert ekf.quality == "ok" and ekf.lost_streak == 0
    assert ekf.diagnostics()["last_evidence"] == "none"
