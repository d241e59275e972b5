"""Differential-drive kinematics: acceleration-limited true motion and biased, noisy wheel odometry."""

from __future__ import annotations

import math

import numpy as np

from ..config import RobotConfig
from ..geometry import wrap_angle

Pose = tuple[float, float, float]  # x [m], y [m], theta [rad]
NOISE_BLOCK = 256  # physics steps of wheel noise drawn at once


def integrate_arc(pose: Pose, v: float, w: float, dt: float) -> Pose:
    """Pose after driving linear v [m/s] and angular w [rad/s] for dt [s] (exact circular arc)."""
    x, y, th = pose
    dth = w * dt
    if abs(dth) < 1e-9:
        mid = th + 0.5 * dth
        return (x + v * dt * math.cos(mid), y + v * dt * math.sin(mid), wrap_angle(th + dth))
    r = v / w
    return (
        x + r * (math.sin(th + dth) - math.sin(th)),
        y - r * (math.cos(th + dth) - math.cos(th)),
        wrap_angle(th + dth),
    )


def _ramp(current: float, target: float, max_step: float) -> float:
    return current + max(-max_step, min(max_step, target - current))


class DiffDrive:
    """The true base: velocity commands are clamped to the limits and followed within the acceleration limits."""

    def __init__(self, robot: RobotConfig, pose: Pose) -> None:
        self.robot = robot
        self.pose = pose
        self.v = 0.0  # [m/s]
        self.w = 0.0  # [rad/s]
        self.cmd_v = 0.0
        self.cmd_w = 0.0
        self.moved_v = 0.0  # [m/s] mean linear velocity of the last step (what the wheels turned)
        self.moved_w = 0.0  # [rad/s]

    def command(self, linear: float, angular: float) -> None:
        """Set the commanded twist [m/s, rad/s]; non-finite values count as zero."""
        r = self.robot
        lin = linear if math.isfinite(linear) else 0.0
        ang = angular if math.isfinite(angular) else 0.0
        self.cmd_v = max(-r.max_linear, min(r.max_linear, lin))
        self.cmd_w = max(-r.max_angular, min(r.max_angular, ang))

    @property
    def at_rest(self) -> bool:
        """Standing with a zero command: a step neither accelerates nor moves it (``rest`` is that step)."""
        return self.v == self.w == self.cmd_v == self.cmd_w == 0.0

    def rest(self) -> None:
        """A step at rest: what ``propose`` then ``accept`` would do (nothing moves, the heading is wrapped)."""
        x, y, th = self.pose
        self.v = self.w = self.moved_v = self.moved_w = 0.0
        self.pose = (x, y, wrap_angle(th))

    def propose(self, dt: float) -> tuple[float, float, Pose]:
        """Twist after one acceleration-limited step of dt [s] and the pose it would lead to (not applied)."""
        r = self.robot
        v = _ramp(self.v, self.cmd_v, r.max_linear_accel * dt)
        w = _ramp(self.w, self.cmd_w, r.max_angular_accel * dt)
        return v, w, integrate_arc(self.pose, 0.5 * (self.v + v), 0.5 * (self.w + w), dt)

    def accept(self, v: float, w: float, pose: Pose) -> None:
        """Apply a proposed step."""
        self.moved_v, self.moved_w = 0.5 * (self.v + v), 0.5 * (self.w + w)
        self.v, self.w, self.pose = v, w, pose

    def halt(self) -> None:
        """Stop dead without moving (a refused, colliding step)."""
        self.v = self.w = self.moved_v = self.moved_w = 0.0


class WheelOdometry:
    """Odom-frame pose integrated from wheel speeds measured with a relative radius error and per-step noise.

    A positive ``radius_error_left`` makes the odometry over-estimate the left wheel's travel, so straight
    driving appears as a clockwise (rightward) curve in odom.
    """

    def __init__(
        self, robot: RobotConfig, error_left: float, error_right: float, noise: float, rng: np.random.Generator
    ) -> None:
        self.half_base = robot.wheel_base / 2.0  # [m]
        self.scale_l, self.scale_r = 1.0 + error_left, 1.0 + error_right
        self.noise, self.rng = noise, rng
        self.pose: Pose = (0.0, 0.0, 0.0)
        self.v = 0.0  # [m/s] measured
        self.w = 0.0  # [rad/s] measured
        self._draws: list[tuple[float, float]] = []  # the next steps' wheel noise, newest last

    def _noise(self) -> tuple[float, float]:
        """The next step's (left, right) wheel noise: the same numbers as a draw of 2 every step (the generator is
        this odometry's own), drawn NOISE_BLOCK steps at a time."""
        if not self._draws:
            self._draws = [tuple(p) for p in self.rng.standard_normal((NOISE_BLOCK, 2)).tolist()[::-1]]
        return self._draws.pop()

    def update(self, v: float, w: float, dt: float) -> None:
        """Advance by one step of dt [s] in which the base truly moved with v [m/s], w [rad/s]."""
        nl, nr = self._noise()
        vl = (v - w * self.half_base) * self.scale_l * (1.0 + self.noise * nl)
        vr = (v + w * self.half_base) * self.scale_r * (1.0 + self.noise * nr)
        self.v = 0.5 * (vl + vr)
        self.w = (vr - vl) / (2.0 * self.half_base)
        self.pose = integrate_arc(self.pose, self.v, self.w, dt)
