"""Regulated Pure Pursuit path following (Nav2 RPP) with person slowdown, arc collision checks and a progress checker."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydantic import Field, model_validator

from mobika_server.config_base import Section
from mobika_server.geometry import wrap_angle
from mobika_server.mapping.costmap_grid import (
    FREE_SPACE,
    INSCRIBED,
    LETHAL,
    NO_INFORMATION,
    Costmap,
)
from mobika_server.messages import Pose2D, Twist
from mobika_server.planning.global_planner import Path


class ControllerConfig(Section):
    """Regulated Pure Pursuit options (Nav2 names in the descriptions), all limits applied to every command."""

    desired_linear: float = Field(0.4, gt=0.0, le=1.5, description="[m/s] cruise speed (desired_linear_vel)")
    max_angular: float = Field(1.0, gt=0.0, le=6.0, description="[rad/s] largest turn rate")
    max_linear_accel: float = Field(0.5, gt=0.0, le=5.0, description="[m/s^2] for speeding up and slowing down")
    max_angular_accel: float = Field(2.0, gt=0.0, le=20.0, description="[rad/s^2]")
    lookahead_time: float = Field(1.5, gt=0.0, le=10.0, description="[s] lookahead = speed x this, then clamped")
    min_lookahead: float = Field(0.3, gt=0.0, le=5.0, description="[m] min_lookahead_dist")
    max_lookahead: float = Field(0.9, gt=0.0, le=10.0, description="[m] max_lookahead_dist")
    min_turn_radius: float = Field(
        0.9, ge=0.0, le=10.0, description="[m] slow down on tighter arcs (regulated_linear_scaling_min_radius)"
    )
    min_regulated_speed: float = Field(
        0.1, ge=0.0, le=1.5, description="[m/s] floor of curvature/cost regulation (regulated_linear_scaling_min_speed)"
    )
    cost_scaling_dist: float = Field(0.6, ge=0.0, le=5.0, description="[m] slow down closer than this to obstacles")
    cost_scaling_gain: float = Field(1.0, gt=0.0, le=10.0, description="speed x gain x distance / cost_scaling_dist")
    inflation_cost_scaling_factor: float = Field(
        3.0, gt=0.0, le=100.0, description="[1/m] the costmap's inflation exponent, to turn cost back into distance"
    )
    inscribed_radius: float = Field(0.25, gt=0.0, le=2.0, description="[m] the costmap's inscribed radius")
    approach_velocity_scaling_dist: float = Field(
        0.6, ge=0.0, le=5.0, description="[m] slow down over this last stretch of path"
    )
    min_approach_linear: float = Field(0.05, gt=0.0, le=1.0, description="[m/s] floor of the approach slowdown")
    xy_goal_tolerance: float = Field(0.10, gt=0.0, le=2.0, description="[m] goal position reached")
    yaw_goal_tolerance_deg: float = Field(6.0, gt=0.0, le=180.0, description="[deg] goal heading reached")
    rotate_to_heading_min_angle_deg: float = Field(
        45.0, gt=0.0, le=180.0, description="[deg] turn in place first when the path direction differs by more"
    )
    rotate_speed: float = Field(1.0, gt=0.0, le=6.0, description="[rad/s] turn-in-place rate")
    person_slow_radius: float = Field(1.5, gt=0.0, le=10.0, description="[m] slow down for persons closer than this")
    person_stop_radius: float = Field(0.5, ge=0.0, le=10.0, description="[m] stop for persons ahead closer than this")
    person_speed: float = Field(0.2, ge=0.0, le=1.5, description="[m/s] speed limit at person_stop_radius")
    collision_lookahead: float = Field(1.5, gt=0.0, le=10.0, description="[s] simulate the commanded arc this long")
    unknown_is_obstacle: bool = Field(False, description="treat unknown (255) local costmap cells as collisions")

    @model_validator(mode="after")
    def _ordered(self) -> ControllerConfig:
        if self.min_lookahead > self.max_lookahead:
            raise ValueError("min_lookahead must not exceed max_lookahead")
        if self.person_stop_radius >= self.person_slow_radius:
            raise ValueError("person_stop_radius must be below person_slow_radius")
        return self

PERSON_ARC_CHECK = 0.2  # [m] of the commanded arc checked for getting closer to a person
PERSON_APPROACH_SLACK = 0.005  # [m] a closest approach this much below the current distance counts as nearer
PERSON_TURN_MIN = math.radians(5.0)  # [rad] blocked by a person, the robot still turns towards a path this far off


@dataclass(frozen=True, slots=True)
class ControlResult:
    """One control step: the command, following | rotating | arrived | blocked, why, the lookahead point [m] and,
    when blocked, what blocks ("person": wait for them; "obstacle": the arc ahead hits an inscribed/lethal cell)."""

    cmd: Twist
    state: str
    detail: str
    lookahead: tuple[float, float] | None = None
    blocker: str = ""


class Controller:
    """Stateful (path progress, goal latch, last command) but pure and time-explicit: call :meth:`compute` per step."""

    def __init__(self, cfg: ControllerConfig | None = None) -> None:
        self.cfg = cfg or ControllerConfig()
        self.reset()

    def reset(self) -> None:
        """Forget the path progress, the goal latch and the last command (call after a stop or a new task)."""
        self._path: Path | None = None
        self._arc = np.zeros(1)
        self._index = 0
        self._xy_reached = False
        self._last: Twist | None = None

    def compute(
        self,
        pose: Pose2D,
        velocity: Twist,
        path: Path,
        local_costmap: Costmap | None,
        persons: Sequence[tuple[float, float]] = (),
        dt: float = 0.05,
    ) -> ControlResult:
        """Velocity command for this step of ``dt`` [s]; pose, path and persons in the local costmap's frame."""
        if len(path.points) == 0:
            raise ValueError("empty path")
        if path is not self._path:
            self._path, self._index, self._xy_reached = path, 0, False
            seg = np.diff(path.points, axis=0)
            self._arc = np.concatenate(([0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))))
        ref = self._reference(velocity, dt)
        result, speed, curvature = self._step(pose, velocity, ref, local_costmap, persons, dt)
        check = max(result.cmd.linear, speed) * self.cfg.collision_lookahead
        if local_costmap is not None and check > 0.0:
            hit = collision_distance(local_costmap, pose, check, curvature, self.cfg.unknown_is_obstacle)
            if hit is not None:
                detail = f"obstacle {hit:.2f} m ahead"
                result = ControlResult(self._stop(ref, hit, dt), "blocked", detail, result.lookahead, "obstacle")
        self._last = result.cmd
        return result

    def _reference(self, velocity: Twist, dt: float) -> Twist:
        """The velocity the limits apply to: the last command (open loop, as Nav2's velocity smoother), or the
        measured one per axis where the robot clearly did not get it (the caller sent something else, e.g. a stop)."""
        last = self._last
        if last is None:
            return velocity
        cfg = self.cfg
        v_ok = abs(last.linear - velocity.linear) <= max(0.05, 3.0 * cfg.max_linear_accel * dt)
        w_ok = abs(last.angular - velocity.angular) <= max(0.2, 3.0 * cfg.max_angular_accel * dt)
        return Twist(last.linear if v_ok else velocity.linear, last.angular if w_ok else velocity.angular)

    def _step(
        self,
        pose: Pose2D,
        velocity: Twist,
        ref: Twist,
        costmap: Costmap | None,
        persons: Sequence[tuple[float, float]],
        dt: float,
    ) -> tuple[ControlResult, float, float]:
        """The command before the collision check, with the target speed [m/s] and arc curvature [1/m] to check."""
        cfg = self.cfg
        pts = self._path.points
        goal = pts[-1]
        self._index = self._closest(pose)
        to_goal = math.hypot(goal[0] - pose.x, goal[1] - pose.y)
        if self._xy_reached or to_goal < cfg.xy_goal_tolerance:
            self._xy_reached = True
            error = wrap_angle(float(self._path.headings[-1]) - pose.theta)
            slow = max(abs(ref.angular), abs(velocity.angular))  # commanded and measured: a late pose is still
            still = abs(ref.linear) <= cfg.max_linear_accel * dt and slow <= cfg.max_angular_accel * dt
            if abs(error) <= math.radians(cfg.yaw_goal_tolerance_deg):
                if still:
                    detail = f"at goal, {to_goal:.3f} m and {math.degrees(error):.1f} deg off"
                    return ControlResult(Twist(), "arrived", detail), 0.0, 0.0
                # within tolerance: stop turning rather than chase the exact heading (with the pose a period late,
                # chasing it overshot both ways and never came to rest inside a tight tolerance)
                return ControlResult(self._brake(ref, dt), "rotating", "stopping at the goal heading"), 0.0, 0.0
            cmd = self._rotate(ref, error, dt)
            return ControlResult(cmd, "rotating", "turning to the goal heading"), 0.0, _arc_curvature(cmd)
        lookahead = min(max(abs(velocity.linear) * cfg.lookahead_time, cfg.min_lookahead), cfg.max_lookahead)
        carrot = self._carrot(pose, lookahead)
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        dx, dy = carrot[0] - pose.x, carrot[1] - pose.y
        cx, cy = c * dx + s * dy, -s * dx + c * dy
        angle = math.atan2(cy, cx)
        if abs(angle) > math.radians(cfg.rotate_to_heading_min_angle_deg):
            cmd = self._rotate(ref, angle, dt)
            return ControlResult(cmd, "rotating", "turning to the path", carrot), 0.0, _arc_curvature(cmd)
        d2 = cx * cx + cy * cy
        curvature = 2.0 * cy / d2 if d2 > 1e-3 else 0.0
        near = pts[self._index]
        remaining = float(self._arc[-1] - self._arc[self._index]) + math.hypot(near[0] - pose.x, near[1] - pose.y)
        speed = self._regulated(curvature, pose, costmap, remaining, to_goal)
        limit, person = self._person_limit(pose, persons, curvature)
        speed = min(speed, limit)
        cmd = self._limited(ref, speed, curvature, dt)
        if person:
            if abs(angle) > PERSON_TURN_MIN:  # turning on the spot towards the path is never blocked
                cmd = self._rotate(ref, angle, dt)
            return ControlResult(cmd, "blocked", person, carrot, "person"), speed, curvature
        return ControlResult(cmd, "following", f"lookahead {lookahead:.2f} m", carrot), speed, curvature

    def _closest(self, pose: Pose2D) -> int:
        """Index of the path point nearest to the robot, searched forward from the last one over a bounded window."""
        arc = self._arc
        stop = int(np.searchsorted(arc, arc[self._index] + self.cfg.max_lookahead + 1.0, side="right"))
        window = self._path.points[self._index : max(stop, self._index + 1)]
        d = np.hypot(window[:, 0] - pose.x, window[:, 1] - pose.y)
        return self._index + int(d.argmin())

    def _carrot(self, pose: Pose2D, lookahead: float) -> tuple[float, float]:
        """The path point at ``lookahead`` [m] from the robot (interpolated on the circle), else the path end."""
        pts = self._path.points[self._index :]
        d = np.hypot(pts[:, 0] - pose.x, pts[:, 1] - pose.y)
        beyond = np.flatnonzero(d >= lookahead)
        if beyond.size == 0:
            return float(pts[-1][0]), float(pts[-1][1])
        k = int(beyond[0])
        if k == 0:
            return float(pts[0][0]), float(pts[0][1])
        p, q = pts[k - 1] - (pose.x, pose.y), pts[k] - (pose.x, pose.y)
        e = q - p
        a, b, c = float(e @ e), 2.0 * float(p @ e), float(p @ p) - lookahead * lookahead
        u = (-b + math.sqrt(max(b * b - 4.0 * a * c, 0.0))) / (2.0 * a) if a > 0 else 1.0
        u = min(max(u, 0.0), 1.0)
        return float(pts[k - 1][0] + u * e[0]), float(pts[k - 1][1] + u * e[1])

    def _regulated(
        self, curvature: float, pose: Pose2D, costmap: Costmap | None, remaining: float, to_goal: float
    ) -> float:
        """Nav2 RPP linear speed: curvature and obstacle-cost regulation, floor, then the approach slowdown."""
        cfg = self.cfg
        speed = cfg.desired_linear
        curv_speed = speed
        radius = abs(1.0 / curvature) if curvature else math.inf
        if radius < cfg.min_turn_radius:
            curv_speed = speed * (1.0 - abs(radius - cfg.min_turn_radius) / cfg.min_turn_radius)
        cost_speed = speed
        cost = costmap.cost_at(pose.x, pose.y) if costmap is not None else NO_INFORMATION
        if cost not in (FREE_SPACE, NO_INFORMATION):
            clearance = -math.log(cost / (INSCRIBED - 1)) / cfg.inflation_cost_scaling_factor + cfg.inscribed_radius
            if clearance < cfg.cost_scaling_dist:
                cost_speed = speed * cfg.cost_scaling_gain * max(clearance, 0.0) / cfg.cost_scaling_dist
        speed = max(min(curv_speed, cost_speed), cfg.min_regulated_speed)
        if remaining < cfg.approach_velocity_scaling_dist:
            approach = speed * to_goal / cfg.approach_velocity_scaling_dist
            speed = min(speed, max(approach, cfg.min_approach_linear))
        return min(max(speed, 0.0), cfg.desired_linear)

    def _person_limit(
        self, pose: Pose2D, persons: Sequence[tuple[float, float]], curvature: float
    ) -> tuple[float, str]:
        """Speed limit [m/s] for the persons around and, if driving the arc of ``curvature`` [1/m] would bring the
        robot closer to one within the stop radius, why we stop. Motion that keeps or increases the distance to a
        person is only slowed (so a robot beside a person can leave them), and turning on the spot is never limited."""
        cfg = self.cfg
        limit = math.inf
        for px, py in persons:
            d = math.hypot(px - pose.x, py - pose.y)
            if d >= cfg.person_slow_radius:
                continue
            closest = _closest_on_arc(pose, curvature, (px, py), PERSON_ARC_CHECK)
            nearer = closest < d - PERSON_APPROACH_SLACK
            if d <= cfg.person_stop_radius and nearer:
                return 0.0, f"person {d:.2f} m ahead"
            span = (max(d, cfg.person_stop_radius) - cfg.person_stop_radius) / (
                cfg.person_slow_radius - cfg.person_stop_radius
            )
            allowed = cfg.person_speed + (cfg.desired_linear - cfg.person_speed) * span
            if nearer:
                allowed = min(allowed, math.sqrt(2.0 * cfg.max_linear_accel * max(d - cfg.person_stop_radius, 0.0)))
            limit = min(limit, allowed)
        return limit, ""

    def _limited(self, ref: Twist, speed: float, curvature: float, dt: float) -> Twist:
        """Apply the acceleration and turn-rate limits, slowing down to keep the arc when the turn rate saturates."""
        cfg = self.cfg
        v_lo = max(0.0, ref.linear - cfg.max_linear_accel * dt)
        v_hi = max(v_lo, ref.linear + cfg.max_linear_accel * dt)
        v = min(max(speed, v_lo), v_hi)
        w_lo = max(-cfg.max_angular, ref.angular - cfg.max_angular_accel * dt)
        w_hi = min(cfg.max_angular, ref.angular + cfg.max_angular_accel * dt)
        w = v * curvature
        if not w_lo <= w <= w_hi:
            w = min(max(w, w_lo), w_hi)
            if abs(curvature) > 1e-9:
                v = min(max(abs(w / curvature), v_lo), v_hi)
        return Twist(v, w)

    def _rotate(self, ref: Twist, angle: float, dt: float) -> Twist:
        """Turn in place towards ``angle`` [rad] (robot frame) with a stopping profile; linear speed ramps to zero."""
        cfg = self.cfg
        v = max(0.0, ref.linear - cfg.max_linear_accel * dt)
        a = cfg.max_angular_accel
        # the fastest rate from which braking at ``a`` stops within ``angle`` after this period's turn at that rate
        rate = min(cfg.rotate_speed, cfg.max_angular, a * (math.sqrt(dt * dt + 2.0 * abs(angle) / a) - dt))
        dw = cfg.max_angular_accel * dt
        w = min(max(math.copysign(rate, angle), ref.angular - dw), ref.angular + dw)
        return Twist(v, min(max(w, -cfg.max_angular), cfg.max_angular))

    def _brake(self, ref: Twist, dt: float) -> Twist:
        """Both speeds down to zero within the acceleration limits."""
        cfg = self.cfg
        dv, dw = cfg.max_linear_accel * dt, cfg.max_angular_accel * dt
        v = 0.0 if abs(ref.linear) <= dv else ref.linear - math.copysign(dv, ref.linear)
        return Twist(v, 0.0 if abs(ref.angular) <= dw else ref.angular - math.copysign(dw, ref.angular))

    def _stop(self, ref: Twist, hit: float, dt: float) -> Twist:
        """Brake within the deceleration limits if that stops short of ``hit`` [m], else stop at once."""
        cfg = self.cfg
        if ref.linear * ref.linear / (2.0 * cfg.max_linear_accel) >= hit:
            return Twist()
        v = max(0.0, ref.linear - cfg.max_linear_accel * dt)
        dw = cfg.max_angular_accel * dt
        return Twist(v, 0.0 if abs(ref.angular) <= dw else ref.angular - math.copysign(dw, ref.angular))


def _closest_on_arc(pose: Pose2D, curvature: float, point: tuple[float, float], length: float) -> float:
    """Smallest distance [m] from ``point`` to the robot centre over the next ``length`` [m] of the arc."""
    s = np.linspace(0.0, length, 9)[1:]
    if abs(curvature) < 1e-9:
        lx, ly = s, np.zeros_like(s)
    else:
        lx, ly = np.sin(curvature * s) / curvature, (1.0 - np.cos(curvature * s)) / curvature
    c, sn = math.cos(pose.theta), math.sin(pose.theta)
    return float(np.hypot(pose.x + c * lx - sn * ly - point[0], pose.y + sn * lx + c * ly - point[1]).min())


def _arc_curvature(cmd: Twist) -> float:
    return cmd.angular / cmd.linear if cmd.linear > 1e-6 else 0.0


def collision_distance(
    costmap: Costmap, pose: Pose2D, length: float, curvature: float, unknown_is_obstacle: bool = False
) -> float | None:
    """Arc length [m] to the first cell ≥ inscribed along the arc of ``curvature`` [1/m] ahead, or None if clear.

    A robot already standing on an inscribed cell may move through inscribed cells but not into lethal ones.
    """
    step = 0.5 * costmap.resolution
    s = np.arange(step, length + step, step)
    if abs(curvature) < 1e-9:
        lx, ly = s, np.zeros_like(s)
    else:
        lx, ly = np.sin(curvature * s) / curvature, (1.0 - np.cos(curvature * s)) / curvature
    c, sn = math.cos(pose.theta), math.sin(pose.theta)
    cost = costmap.costs_at(pose.x + c * lx - sn * ly, pose.y + sn * lx + c * ly)
    here = costmap.cost_at(pose.x, pose.y)
    floor = LETHAL if INSCRIBED <= here < NO_INFORMATION else INSCRIBED
    bad = (cost >= floor) & (cost != NO_INFORMATION)
    if unknown_is_obstacle:
        bad |= cost == NO_INFORMATION
    hits = np.flatnonzero(bad)
    return float(s[hits[0]]) if hits.size else None


class ProgressChecker:
    """Nav2 SimpleProgressChecker: stuck if the robot has not moved ``required_movement`` [m] in ``time_allowance`` [s]."""

    def __init__(self, required_movement: float = 0.5, time_allowance: float = 10.0) -> None:
        if required_movement <= 0.0 or time_allowance <= 0.0:
            raise ValueError("required_movement and time_allowance must be positive")
        self.required_movement = required_movement
        self.time_allowance = time_allowance
        self.reset()

    def reset(self) -> None:
        self._base: tuple[float, float] | None = None
        self._since = 0.0

    def check(self, pose: Pose2D, t: float) -> bool:
        """False once the robot stayed within the radius of its baseline pose for longer than the allowance."""
        if self._base is None or math.hypot(pose.x - self._base[0], pose.y - self._base[1]) > self.required_movement:
            self._base, self._since = (pose.x, pose.y), t
            return True
        return t - self._since <= self.time_allowance
