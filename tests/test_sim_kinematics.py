"""Drive kinematics, odometry bias, collisions and bumper, axis and battery of the simulator."""

import math
from pathlib import Path

import numpy as np
import pytest

from mobika_server.config import load_config
from mobika_server.messages import Pose2D
from mobika_server.sim.kinematics import DiffDrive, integrate_arc
from mobika_server.sim.simulator import BUMPER_LATCH, Simulator
from mobika_server.sim.world import SimPerson, load_world

HALL = """
[start]
x = 0.0
y = 0.0
[structure]
extent = [-11.0, -11.0, 11.0, 11.0]
[[structure.walls]]
points = [[-10.0, -10.0], [10.0, -10.0], [10.0, 10.0], [-10.0, 10.0], [-10.0, -10.0]]
[[objects]]
type = "table"
name = "t"
center = [3.0, 0.0]
size = [1.6, 0.9]
"""


def sim_for(tmp_path: Path, **sim) -> Simulator:
    path = tmp_path / "hall.toml"
    path.write_text(HALL, encoding="utf-8")
    cfg = load_config()
    return Simulator(cfg.model_copy(update={"sim": cfg.sim.model_copy(update=sim)}), load_world(path))


def test_arc_integration_is_exact():
    x, y, th = integrate_arc((0.0, 0.0, 0.0), 1.0, 1.0, math.pi)  # half circle of radius 1
    assert (x, y, th) == (pytest.approx(0.0, abs=1e-12), pytest.approx(2.0), pytest.approx(math.pi))


def test_acceleration_and_velocity_limits(tmp_path):
    sim = sim_for(tmp_path, wheel_noise=0.0)
    r = sim.cfg.robot
    sim.set_truth(Pose2D(-5.0, -5.0, 0.0))
    sim.set_velocity_command(2.0, 0.0)  # above the limit
    sim.step(0.1)
    assert sim.truth_twist().linear == pytest.approx(r.max_linear_accel * 0.1)
    assert sim.truth().x + 5.0 == pytest.approx(0.5 * r.max_linear_accel * 0.1**2)
    speeds = []
    for _ in range(40):
        sim.step(0.05)
        speeds.append(sim.truth_twist().linear)
    assert np.all(np.diff(speeds) <= r.max_linear_accel * 0.05 + 1e-12)
    assert max(speeds) == pytest.approx(r.max_linear)
    sim.set_velocity_command(0.0, 9.0)
    sim.step(0.2)
    assert sim.truth_twist().linear == pytest.approx(r.max_linear - r.max_linear_accel * 0.2)
    assert sim.truth_twist().angular == pytest.approx(r.max_angular_accel * 0.2)
    sim.step(3.0)
    assert sim.truth_twist().linear == 0.0 and sim.truth_twist().angular == pytest.approx(r.max_angular)


def test_a_step_at_rest_is_the_proposed_step_and_the_first_step_commanded_moves(tmp_path):
    r = load_config().robot
    rested, proposed = DiffDrive(r, (1.0, 2.0, 7.0)), DiffDrive(r, (1.0, 2.0, 7.0))  # an unwrapped start heading
    assert rested.at_rest
    rested.rest()
    proposed.accept(*proposed.propose(0.02))
    assert vars(rested) == vars(proposed)
    sim = sim_for(tmp_path)
    sim.step(1.0)
    odom = sim.odometry()
    assert sim.truth_twist().linear == 0.0 and odom.pose == Pose2D(0.0, 0.0, 0.0)
    sim.set_velocity_command(0.3, 0.0)
    sim.step(0.02)
    assert sim.truth_twist().linear > 0.0 and sim.truth().x > 0.0 and sim.odometry().pose.x > 0.0


def test_left_wheel_error_curves_odometry_clockwise(tmp_path):
    sim = sim_for(tmp_path, wheel_radius_error_left=0.01, wheel_radius_error_right=0.0, wheel_noise=0.0)
    sim.set_truth(Pose2D(-8.0, -5.0, 0.0))
    sim.set_velocity_command(0.3, 0.0)
    sim.step(10.0)
    truth, odom = sim.truth(), sim.odometry()
    travelled = truth.x + 8.0
    assert truth.y == -5.0 and truth.theta == 0.0 and travelled > 2.8
    expected_theta = -0.01 * travelled / sim.cfg.robot.wheel_base  # (v_r - 1.01 v_l) / b integrated
    assert odom.pose.theta == pytest.approx(expected_theta, rel=0.01)
    assert odom.pose.y < -0.05  # curves right
    assert odom.pose.x == pytest.approx(1.005 * travelled, rel=0.01)
    assert odom.twist.angular == pytest.approx(-0.01 * 0.3 / sim.cfg.robot.wheel_base)


def test_wheel_noise_perturbs_but_is_seeded(tmp_path):
    def run(seed):
        sim = sim_for(tmp_path, seed=seed, wheel_radius_error_left=0.0)
        sim.set_truth(Pose2D(-8.0, -5.0, 0.0))
        sim.set_velocity_command(0.3, 0.1)
        sim.step(5.0)
        return sim.odometry().pose, sim.truth()

    (a, ta), (b, tb), (c, _) = run(3), run(3), run(4)
    assert a == b and ta == tb and a != c
    assert abs(a.x - (ta.x + 8.0)) < 0.05


def test_driving_into_table_edge_stops_and_bumps(tmp_path):
    sim = sim_for(tmp_path, wheel_noise=0.0)
    radius = sim.cfg.robot.radius
    sim.set_truth(Pose2D(1.0, 0.0, 0.0))  # table top edge at x = 2.2, legs at y = +-0.4..0.45
    assert sim.scan().ranges[180] > 5.0  # the lidar sees under the top: nothing ahead
    sim.set_velocity_command(0.3, 0.0)
    sim.step(6.0)
    x = sim.truth().x
    assert 2.2 - radius - 0.01 <= x <= 2.2 - radius + 1e-9
    assert sim.collisions == 1 and sim.bumper().pressed
    assert sim.truth_twist().linear < 0.05
    sim.step(3.0)  # keep pushing: the same contact
    assert sim.collisions == 1 and sim.truth().x <= 2.2 - radius + 1e-9
    sim.set_velocity_command(-0.2, 0.0)
    sim.step(1.0)
    assert not sim.bumper().pressed and sim.truth().x < x - 0.1
    sim.set_velocity_command(0.3, 0.0)
    sim.step(3.0)
    assert sim.collisions == 2


def test_bumper_latch(tmp_path):
    sim = sim_for(tmp_path, wheel_noise=0.0)
    sim.set_truth(Pose2D(1.9, 0.0, 0.0))
    sim.set_velocity_command(0.3, 0.0)
    while not sim.bumper().pressed:
        sim.step(0.02)
    sim.set_velocity_command(0.0, 0.0)
    sim.step(BUMPER_LATCH - 0.05)
    assert sim.bumper().pressed
    sim.step(0.1)
    assert not sim.bumper().pressed and sim.collisions == 1
    sim.set_velocity_command(0.0, 1.0)  # turning in place while touching is allowed
    sim.step(1.0)
    assert sim.truth().theta > 0.5 and sim.collisions == 1


def test_walls_and_persons_block(tmp_path):
    sim = sim_for(tmp_path, wheel_noise=0.0)
    sim.set_truth(Pose2D(-9.0, 0.0, math.pi))
    sim.set_velocity_command(0.5, 0.0)
    sim.step(4.0)
    assert sim.truth().x == pytest.approx(-10.0 + 0.05 + 0.25, abs=0.011) and sim.collisions == 1
    sim.world.add_person(SimPerson("p", -5.0, 5.0, 0.0, "standing"))
    sim.set_truth(Pose2D(-7.0, 5.0, 0.0))
    sim.step(5.0)
    assert -5.0 - 0.13 - 0.25 - 0.011 <= sim.truth().x <= -5.0 - 0.13 - 0.25 and sim.collisions == 2


def test_kidnap_keeps_odometry(tmp_path):
    sim = sim_for(tmp_path)
    sim.set_velocity_command(0.2, 0.0)
    sim.step(1.0)
    before = sim.odometry().pose
    sim.set_truth(Pose2D(-3.0, 4.0, 4.0))
    assert sim.truth() == Pose2D(-3.0, 4.0, 4.0 - 2 * math.pi)
    assert sim.truth_twist().linear == 0.0 and sim.odometry().pose == before


def test_axis_homing_speed_and_limits(tmp_path):
    sim = sim_for(tmp_path)
    a = sim.cfg.axis
    s0 = sim.axis_state()
    assert not s0.homed and s0.height == pytest.approx(a.presets.sitting)
    assert sim.axis_move_to(0.8) is False and sim.axis_state().fault == "not homed"
    sim.axis_home()
    sim.step(1.0)
    assert sim.axis_state().height == pytest.approx(a.presets.sitting - a.speed) and sim.axis_state().moving
    sim.step(a.presets.sitting / a.speed)
    s = sim.axis_state()
    assert s.homed and s.lower_limit and not s.moving and s.height == a.min_height and s.fault is None
    assert sim.axis_move_to(5.0) and sim.axis_state().target == a.max_height
    sim.step(2.0)
    assert sim.axis_state().height == pytest.approx(a.min_height + 2.0 * a.speed)
    sim.step(a.max_height / a.speed)
    s = sim.axis_state()
    assert s.upper_limit and s.height == a.max_height and not s.moving and s.target is None
    sim.axis_move_to(0.2)
    sim.step(1.0)
    sim.axis_stop()
    sim.step(1.0)
    assert sim.axis_state().height == pytest.approx(a.max_height - a.speed) and not sim.axis_state().moving


def test_battery_drains_with_idle_and_motion(tmp_path):
    sim = sim_for(tmp_path, battery_start=0.9, idle_power_w=12.0, motion_power_w=40.0)
    b = sim.cfg.battery
    s0 = sim.battery()
    assert s0.percentage == pytest.approx(0.9)
    assert s0.voltage < b.v_empty + 0.9 * (b.v_full - b.v_empty)  # IR sag under the idle load
    sim.step(360.0)  # 0.1 h idle: 1.2 Wh
    idle = sim.battery()
    assert idle.percentage == pytest.approx(0.9 - 1.2 / b.capacity_wh)
    sim.set_truth(Pose2D(-9.0, -9.0, math.pi / 4))
    sim.set_velocity_command(sim.cfg.robot.max_linear, 0.0)
    sim.step(1.0)
    sim.set_velocity_command(sim.cfg.robot.max_linear, 0.0)
    soc_before = sim.battery().percentage
    sim.step(10.0)
    moving = sim.battery()
    assert soc_before - moving.percentage == pytest.approx(52.0 * 10.0 / 3600.0 / b.capacity_wh, rel=1e-6)
    assert moving.current == pytest.approx(52.0 / (b.v_empty + moving.percentage * (b.v_full - b.v_empty)))
    assert moving.voltage < idle.voltage
