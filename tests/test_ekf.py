"""The EKF localizer: odometry prediction, Joseph-form fusion, gating, wrapping, and closed-loop runs in the sim."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from conftest import WORLDS, write_sim_config
from pydantic import ValidationError

from mobika_server.config import load_config
from mobika_server.geometry import compose, wrap_angle
from mobika_server.localization.dead_reckoning import DeadReckoning
from mobika_server.localization.config import LocalizationConfig
from mobika_server.localization.ekf import EkfLocalizer, motion_noise
from mobika_server.mapping.grid import OccupancyGrid
from mobika_server.mapping.map_io import load_map
from mobika_server.messages import Odometry, Pose2D, Twist
from mobika_server.sim.simulator import Simulator

DT = 0.02  # [s] lockstep period
CORRECT_EVERY = 10  # steps: 5 Hz corrections
# a ~60 s tour: corridor east, into the lounge, through the passage into the dining room, back into the corridor
TOUR = [(4.7, 5.3), (4.7, 3.2), (7.5, 3.2), (9.6, 3.7), (11.5, 3.7), (10.6, 4.2), (10.6, 5.3), (14.0, 5.3), (13.0, 5.3)]


@pytest.fixture(scope="module")
def grid() -> OccupancyGrid:
    return load_map(WORLDS / "care_home.yaml")


def odom(t: float, x: float, y: float, th: float) -> Odometry:
    return Odometry(t, Pose2D(x, y, th), Twist())


def new_sim(tmp_path: Path) -> Simulator:
    return Simulator.from_config(load_config(write_sim_config(tmp_path)))


def drive_towards(sim: Simulator, goal: tuple[float, float], speed: float = 0.4) -> None:
    """A simple heading controller on the true pose (the test is about localization, not control)."""
    tr = sim.truth()
    err = wrap_angle(math.atan2(goal[1] - tr.y, goal[0] - tr.x) - tr.theta)
    sim.set_velocity_command(speed * max(0.0, math.cos(err)) ** 4, 2.0 * err)


def rms(errors: np.ndarray) -> tuple[float, float]:
    """RMS position [m] and heading [deg] of rows (ex, ey, etheta)."""
    return (
        float(np.sqrt((errors[:, 0] ** 2 + errors[:, 1] ** 2).mean())),
        float(np.degrees(np.sqrt((errors[:, 2] ** 2).mean()))),
    )


def error(p: Pose2D, truth: Pose2D) -> tuple[float, float, float]:
    return (p.x - truth.x, p.y - truth.y, wrap_angle(p.theta - truth.theta))


# ---- prediction ----------------------------------------------------------------------------------


def test_motion_noise_is_zero_at_rest_and_independent_of_the_predict_rate() -> None:
    cfg = LocalizationConfig()
    np.testing.assert_array_equal(motion_noise((0.0, 0.0, 0.0), cfg), np.zeros((3, 3)))
    one = motion_noise((1.0, 0.0, 0.0), cfg)
    many = sum(motion_noise((0.01, 0.0, 0.0), cfg) for _ in range(100))
    # travel and heading variance add up linearly along the way; lateral spread comes from F over many steps
    np.testing.assert_allclose(np.diag(many)[[0, 2]], np.diag(one)[[0, 2]], rtol=1e-9)
    assert np.all(np.linalg.eigvalsh(motion_noise((0.3, 0.05, 0.4), cfg)) >= -1e-15)
    backwards = motion_noise((-0.1, 0.0, 0.0), cfg)
    forwards = motion_noise((0.1, 0.0, 0.0), cfg)
    np.testing.assert_allclose(np.diag(backwards), np.diag(forwards))  # reversing is no 180° turn
    assert backwards[1, 2] == pytest.approx(-forwards[1, 2])  # a heading error swings the other way


def test_predict_composes_the_odometry_increment_in_the_robot_frame(grid: OccupancyGrid) -> None:
    ekf = EkfLocalizer(grid)
    ekf.set_pose(Pose2D(1.0, 2.0, math.pi / 2), odom(0.0, 5.0, 5.0, 1.0))
    p0 = ekf.covariance
    ekf.predict(odom(1.0, 5.0 + math.cos(1.0), 5.0 + math.sin(1.0), 1.0))  # 1 m straight ahead in odom
    p = ekf.pose()
    assert (p.x, p.y, p.theta) == pytest.approx((1.0, 3.0, math.pi / 2))
    cov = ekf.covariance
    assert cov[1, 1] > p0[1, 1] and cov[0, 0] > p0[0, 0]  # travel noise along y, heading noise swings x
    assert cov[2, 2] > p0[2, 2]


def test_odometry_that_did_not_move_leaves_the_state_as_it_was_and_the_next_motion_counts_in_full(
    grid: OccupancyGrid,
) -> None:
    standing, direct = EkfLocalizer(grid), EkfLocalizer(grid)
    start, moved = odom(0.0, 5.0, 5.0, 1.0), odom(2.1, 5.3, 5.1, 1.2)
    for ekf in (standing, direct):
        ekf.set_pose(Pose2D(1.0, 2.0, 0.4), start)
    pose0, p0 = standing.pose(), standing.covariance
    for k in range(1, 100):  # two seconds standing at 50 Hz: each odometry a new stamp, the same pose
        standing.predict(odom(0.02 * k, 5.0, 5.0, 1.0))
    assert standing.pose() == pose0  # exactly: no rounding of an identity increment
    np.testing.assert_array_equal(standing.covariance, p0)
    assert standing.odometry_at(1.0) is not None  # the stamps are still remembered for late scans
    standing.predict(moved)
    direct.predict(moved)
    assert standing.pose() == direct.pose()  # the whole increment since the last motion, at once
    np.testing.assert_array_equal(standing.covariance, direct.covariance)


def test_pose_extrapolates_with_newer_odometry_and_matches_map_T_odom(grid: OccupancyGrid) -> None:
    ekf = EkfLocalizer(grid)
    o0 = odom(0.0, 1.0, 0.0, 0.5)
    ekf.set_pose(Pose2D(3.0, 4.0, -2.0), o0)
    o1 = odom(0.1, 1.2, 0.1, 0.7)
    p = ekf.pose(o1)
    assert p.as_tuple() == pytest.approx(Pose2D(*compose(ekf.map_T_odom, o1.pose.as_tuple())).as_tuple())
    assert ekf.pose(o0).as_tuple() == pytest.approx(Pose2D(3.0, 4.0, -2.0).as_tuple())
    ekf.predict(o1)
    assert ekf.pose() == pytest.approx(p)


def test_set_pose_without_odometry_applies_at_the_next_odometry(grid: OccupancyGrid) -> None:
    ekf = EkfLocalizer(grid, initial=Pose2D(2.0, 1.0, 0.3))
    assert ekf.pose(None) == Pose2D(2.0, 1.0, 0.3)
    ekf.predict(odom(0.0, 7.0, -3.0, 2.0))  # first odometry: rebase, no motion
    assert ekf.pose().as_tuple() == pytest.approx(Pose2D(2.0, 1.0, 0.3).as_tuple())
    ekf.set_pose(Pose2D(5.0, 5.0, 0.0), None)
    ekf.predict(odom(0.1, 9.0, 9.0, 1.0))
    assert ekf.pose().as_tuple() == pytest.approx(Pose2D(5.0, 5.0, 0.0).as_tuple())


# ---- fusion --------------------------------------------------------------------------------------


def test_joseph_form_keeps_the_covariance_symmetric_positive_definite(grid: OccupancyGrid) -> None:
    rng = np.random.default_rng(11)
    ekf = EkfLocalizer(grid)
    ekf.set_pose(Pose2D(5.0, 5.0, 0.0), odom(0.0, 0.0, 0.0, 0.0))
    x = y = th = 0.0
    for k in range(1, 400):
        x, y, th = compose((x, y, th), (0.01, 0.0, 0.02))
        ekf.predict(odom(0.02 * k, x, y, th))
        if k % 5 == 0:
            a = rng.normal(size=(3, 3)) * np.array([1e-2, 1e-2, 1e-3])
            r = a @ a.T + np.diag([1e-8, 1e-8, 1e-10])  # ill-conditioned, correlated measurement noise
            est = ekf.pose()
            z = Pose2D(est.x + rng.normal(0, 1e-3), est.y + rng.normal(0, 1e-3), est.theta + rng.normal(0, 1e-4))
            ekf.fuse(z, r, 0.02 * k)
            p = ekf.covariance
            np.testing.assert_array_equal(p, p.T)
            assert np.linalg.eigvalsh(p).min() > 0.0
    assert ekf.diagnostics()["counts"]["accepted"] > 70


def test_fusing_shrinks_the_covariance_towards_the_measurement(grid: OccupancyGrid) -> None:
    ekf = EkfLocalizer(grid)
    ekf.set_pose(Pose2D(1.0, 1.0, 0.0), odom(0.0, 0.0, 0.0, 0.0), cov=np.diag([0.01, 0.01, 0.01]))
    c = ekf.fuse(Pose2D(1.1, 1.0, 0.0), np.diag([0.01, 0.01, 0.01]), 0.0)
    assert c.accepted and c.d2 == pytest.approx(0.5)
    assert ekf.pose().as_tuple() == pytest.approx(Pose2D(1.05, 1.0, 0.0).as_tuple())
    np.testing.assert_allclose(ekf.covariance, np.diag([0.005, 0.005, 0.005]))


def test_wrapped_heading_residual_near_pi(grid: OccupancyGrid) -> None:
    ekf = EkfLocalizer(grid)
    ekf.set_pose(Pose2D(2.0, 2.0, math.pi - 0.01), odom(0.0, 0.0, 0.0, 0.0), cov=np.diag([0.01, 0.01, 0.01]))
    c = ekf.fuse(Pose2D(2.0, 2.0, -math.pi + 0.01), np.diag([0.01, 0.01, 0.01]), 0.0)
    assert c.accepted and c.d2 == pytest.approx(0.02**2 / 0.02)
    th = ekf.pose().theta
    assert -math.pi < th <= math.pi
    assert abs(wrap_angle(th - math.pi)) < 1e-9  # the mean of pi - 0.01 and -pi + 0.01 is pi, not 0


def test_correct_across_plus_minus_pi_with_a_real_scan(grid: OccupancyGrid, tmp_path: Path) -> None:
    sim = new_sim(tmp_path)
    truth = Pose2D(6.5, 2.5, math.pi - 0.005)
    sim.set_truth(truth)
    ekf = EkfLocalizer(grid)
    ekf.set_pose(Pose2D(6.53, 2.48, -math.pi + 0.02), sim.odometry())
    c = ekf.correct(sim.scan(), sim.time)
    assert c.accepted
    ex, ey, eth = error(ekf.pose(), truth)
    assert math.hypot(ex, ey) < 0.02 and abs(eth) < math.radians(0.5)


def test_the_gate_rejects_an_outlier(grid: OccupancyGrid) -> None:
    ekf = EkfLocalizer(grid)
    ekf.set_pose(Pose2D(1.0, 1.0, 0.0), odom(0.0, 0.0, 0.0, 0.0), cov=np.diag([0.01**2, 0.01**2, 0.01**2]))
    before, p_before = ekf.pose(), ekf.covariance
    c = ekf.fuse(Pose2D(1.5, 1.0, 0.0), np.diag([0.02**2, 0.02**2, 0.01**2]), 0.0)
    assert c.status == "rejected_gate" and c.d2 > ekf.cfg.gate_chi2
    assert ekf.pose() == before
    np.testing.assert_array_equal(ekf.covariance, p_before)
    d = ekf.diagnostics()
    assert d["rejected_streak"] == 1 and d["gate_d2"] == pytest.approx(c.d2)


def test_corrections_are_rate_limited_and_slower_while_standing_on_a_confirmed_pose(
    grid: OccupancyGrid, tmp_path: Path
) -> None:
    sim = new_sim(tmp_path)
    ekf = EkfLocalizer(grid, LocalizationConfig(match_rate=5.0, still_match_rate=1.0))
    ekf.set_pose(sim.truth(), sim.odometry())
    assert ekf.correct(sim.scan(), 0.0).status == "accepted"  # confirms the declared pose
    assert ekf.correct(sim.scan(), 0.1).status == "skipped"
    assert ekf.correct(sim.scan(), 0.3).status == "skipped"  # standing on a confirmed pose: 1 Hz
    assert ekf.correct(sim.scan(), 1.0).status == "accepted"
    sim.set_velocity_command(0.3, 0.0)
    while sim.time < 1.2:
        sim.step(DT)
        ekf.predict(sim.odometry())
    assert ekf.correct(sim.scan(), sim.time).status == "accepted"  # moving: 5 Hz again
    assert ekf.quality == "ok"


def test_a_slow_turn_is_corrected_at_the_full_rate_not_the_standing_one(grid: OccupancyGrid, tmp_path: Path) -> None:
    # 0.02 rad/s turns less than still_angle (0.01 rad) between two 5 Hz corrections: by the odometry moved since the
    # last correction alone the robot stands, though it will have turned 0.02 rad by the next 1 Hz one
    sim = new_sim(tmp_path)
    ekf = EkfLocalizer(grid, LocalizationConfig(match_rate=5.0, still_match_rate=1.0))
    ekf.set_pose(sim.truth(), sim.odometry())
    assert ekf.correct(sim.scan(), 0.0).status == "accepted"
    sim.set_velocity_command(0.0, 0.02)
    corrected = []
    for k in range(1, 151):  # 3 s, a scan every 0.1 s
        sim.step(DT)
        ekf.predict(sim.odometry())
        if k % 5 == 0 and sim.time > 1.0:  # turning at the commanded speed
            if ekf.correct(sim.scan(), sim.time).status != "skipped":
                corrected.append(round(sim.time, 2))
    assert np.diff(corrected).max() <= 0.2 + 1e-6, corrected
    assert ekf.quality == "ok"


def test_config_validates_its_options() -> None:
    with pytest.raises(ValidationError):
        LocalizationConfig(min_consistency=0.95, ok_consistency=0.9)
    with pytest.raises(ValidationError):
        LocalizationConfig(gate=3.0)
    with pytest.raises(ValidationError):
        LocalizationConfig(match_rate=0.0)
    assert LocalizationConfig().gate_chi2 == pytest.approx(11.34)


# ---- closed loop in the simulator ----------------------------------------------------------------


def test_lockstep_tour_beats_dead_reckoning(grid: OccupancyGrid, tmp_path: Path) -> None:
    sim = new_sim(tmp_path)  # seeded; +1 % left wheel radius error (SimConfig default)
    assert sim.cfg.sim.wheel_radius_error_left == pytest.approx(0.01)
    ekf, dr = EkfLocalizer(grid), DeadReckoning()
    o = sim.odometry()
    ekf.set_pose(sim.truth(), o)
    dr.set_pose(sim.truth(), o)
    goal, ekf_err, dr_err, qualities, driving = 0, [], [], set(), 0.0
    for k in range(int(60.0 / DT)):
        if goal < len(TOUR) and math.dist(TOUR[goal], sim.truth().as_tuple()[:2]) < 0.15:
            goal += 1
        if goal < len(TOUR):
            drive_towards(sim, TOUR[goal])
            driving += DT
        else:
            sim.set_velocity_command(0.0, 0.0)
        sim.step(DT)
        o = sim.odometry()
        ekf.predict(o)
        if k % CORRECT_EVERY == CORRECT_EVERY - 1:
            ekf.correct(sim.scan(), sim.time)
        truth = sim.truth()
        ekf_err.append(error(ekf.pose(o), truth))
        dr_err.append(error(dr.pose(o), truth))
        if k > 50:
            qualities.add(ekf.quality)
    ekf_pos, ekf_head = rms(np.array(ekf_err))
    dr_pos, dr_head = rms(np.array(dr_err))
    print(f"\nEKF RMS {ekf_pos * 100:.2f} cm {ekf_head:.3f} deg;", end=" ")
    print(f"dead reckoning RMS {dr_pos * 100:.1f} cm {dr_head:.2f} deg")
    assert goal >= len(TOUR) - 1 and sim.collisions == 0  # the tour was really driven
    assert ekf_pos <= 0.03 and ekf_head <= 1.0
    assert dr_pos > 0.3 and dr_pos > 10 * ekf_pos and dr_head > 5 * ekf_head
    assert qualities == {"ok"}
    assert ekf.diagnostics()["counts"]["accepted"] >= 0.95 * 5.0 * driving  # 5 Hz while driving (1 Hz standing)


def test_kidnap_is_detected_as_lost_and_set_pose_recovers(grid: OccupancyGrid, tmp_path: Path) -> None:
    sim = new_sim(tmp_path)
    ekf = EkfLocalizer(grid)
    ekf.set_pose(sim.truth(), sim.odometry())

    def run(seconds: float, until_lost: bool = False) -> float | None:
        t0 = sim.time
        for k in range(round(seconds / DT)):
            sim.step(DT)
            ekf.predict(sim.odometry())
            if k % CORRECT_EVERY == CORRECT_EVERY - 1:
                ekf.correct(sim.scan(), sim.time)
            if until_lost and ekf.quality == "lost":
                return sim.time - t0
        return None

    sim.set_velocity_command(0.4, 0.0)
    run(8.0)  # along the corridor to x ~ 4.6 m
    assert ekf.quality == "ok"
    before = sim.truth()
    kidnapped = Pose2D(before.x + 3.0, before.y, before.theta)  # 3 m further down the same corridor
    sim.set_truth(kidnapped)
    took = run(3.0, until_lost=True)
    print(f"\nkidnap detected as lost after {took} s")
    assert took is not None and took <= 3.0
    run(3.0)
    assert ekf.quality == "lost"  # no false recovery while the estimate is wrong
    ekf.set_pose(sim.truth(), sim.odometry())
    run(1.0)
    assert ekf.quality == "ok"
    ex, ey, _ = error(ekf.pose(), sim.truth())
    assert math.hypot(ex, ey) < 0.03


def test_missing_or_late_corrections_alone_never_make_it_lost(grid: OccupancyGrid) -> None:
    ekf = EkfLocalizer(grid, LocalizationConfig(lost_sigma_xy=0.2))
    ekf.set_pose(Pose2D(1.5, 5.3, 0.0), odom(0.0, 0.0, 0.0, 0.0))
    ekf.predict(odom(0.9, 0.0, 0.0, 0.0))
    assert ekf.quality == "degraded"  # not confirmed by a scan yet
    ekf.predict(odom(60.0, 0.0, 0.0, 0.0))  # a minute standing still without a scan: the pose is as well known
    assert ekf.quality == "degraded"
    x, qualities = 0.0, []
    for k in range(1, 1000):  # driving 10 m blind: the covariance grows with the motion until it is lost
        x += 0.01
        ekf.predict(odom(60.0 + 0.02 * k, x, 0.0, 0.0))
        qualities.append(ekf.quality)
    assert qualities[0] == "degraded" and qualities[-1] == "lost"
    d = ekf.diagnostics()
    assert math.hypot(d["sigma_x"], d["sigma_y"]) > 0.2
    assert set(d) >= {
        "quality", "score", "inlier_fraction", "consistency", "structure_beams", "through_beams", "gate_d2",
        "rejected_streak", "contradicting_streak", "sigma_x", "sigma_y", "sigma_theta",
    }
