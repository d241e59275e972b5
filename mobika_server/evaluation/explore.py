"""A scripted exploration drive in lockstep: teleop along waypoints, every scan and odometry recorded to MCAP."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..geometry import wrap_angle
from ..hardware.interfaces import TOPIC_ODOM, TOPIC_SCAN
from ..slam.recording import McapRecorder
from .harness import EvalRobot

SPEED, TURN_RATE = 0.35, 0.8  # [m/s], [rad/s] the operator drives at
K_HEADING = 2.0  # [1/s] heading error to turn rate
ALIGN = 0.25  # [rad] heading error above which the robot turns on the spot
REACHED = 0.05  # [m] a waypoint counts as reached this near
STALL = 10.0  # [s] without moving STALL_DISTANCE ends the drive (the robot is stuck)
STALL_DISTANCE = 0.02  # [m]


@dataclass(frozen=True, slots=True)
class Drive:
    recording: Path
    times: np.ndarray  # (T,) [s] robot time of each truth sample
    truth: np.ndarray  # (T, 3) [world] true pose of base_link at each
    reached: int  # waypoints reached
    collisions: int
    seconds: float  # [s] robot time the drive took

    def truth_at(self, stamps: np.ndarray) -> np.ndarray:
        """The true poses (N, 3) interpolated at ``stamps`` [s] (heading unwrapped, then wrapped)."""
        th = np.unwrap(self.truth[:, 2])
        out = np.column_stack([np.interp(stamps, self.times, v) for v in (self.truth[:, 0], self.truth[:, 1], th)])
        out[:, 2] = np.angle(np.exp(1j * out[:, 2]))
        return out


def command(pose: tuple[float, float, float], goal: tuple[float, float]) -> tuple[float, float]:
    """The operator's (v [m/s], ω [rad/s]) toward ``goal`` [m]: turn on the spot until roughly facing it, then
    drive with a proportional heading correction, slowing down over the last metres."""
    dx, dy = goal[0] - pose[0], goal[1] - pose[1]
    err = wrap_angle(math.atan2(dy, dx) - pose[2])
    w = max(-TURN_RATE, min(TURN_RATE, K_HEADING * err))
    if abs(err) > ALIGN:
        return 0.0, w
    return min(SPEED, 0.6 * math.hypot(dx, dy) + 0.05), w


def drive(ev: EvalRobot, route: Sequence[tuple[float, float]], path: Path, timeout: float = 900.0) -> Drive:
    """Drive ``ev``'s robot through ``route`` (it starts placed at route[0]) steering by the true pose, as an
    operator watching it would; every /scan and /odom message goes to the MCAP file ``path``; the true pose is
    sampled at every physics step."""
    dt = 1.0 / ev.cfg.sim.physics_rate
    subs = {t: ev.robot.hub.subscribe(t, 4096) for t in (TOPIC_SCAN, TOPIC_ODOM)}
    rec = McapRecorder(path)
    times, truth = [], []
    t0, k = ev.robot.now(), 1

    def step(v: float, w: float) -> None:
        ev.robot.teleop(v, w)
        ev.run.advance(dt)
        times.append(ev.sim.time)
        truth.append(ev.sim.truth().as_tuple())
        _drain(subs, rec)

    moved_at, moved_from = t0, ev.sim.truth()
    try:
        while k < len(route) and ev.robot.now() - t0 < timeout and ev.robot.now() - moved_at < STALL:
            p = ev.sim.truth()
            if math.hypot(route[k][0] - p.x, route[k][1] - p.y) < REACHED:
                k += 1
                continue
            step(*command((p.x, p.y, p.theta), route[k]))
            if math.hypot(p.x - moved_from.x, p.y - moved_from.y) > STALL_DISTANCE or abs(
                wrap_angle(p.theta - moved_from.theta)
            ) > STALL_DISTANCE:
                moved_at, moved_from = ev.robot.now(), p
        for _ in range(round(0.5 / dt)):  # come to a stop
            step(0.0, 0.0)
    finally:
        for sub in subs.values():
            sub.close()
        rec.close()
    return Drive(path, np.array(times), np.array(truth), k - 1, ev.sim.collisions, ev.robot.now() - t0)


def _drain(subs: dict, rec: McapRecorder) -> None:
    for topic, sub in subs.items():
        while not sub.queue.empty():
            msg = sub.queue.get_nowait()
            (rec.scan if topic == TOPIC_SCAN else rec.odometry)(msg)
