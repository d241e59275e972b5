"""A daemon frozen for seconds: the simulated and model drives follow the last command only until it expires."""

from __future__ import annotations

import asyncio
import math
from pathlib import Path

from conftest import write_sim_config

from mobika_server.config import load_config
from mobika_server.hardware.sim_physics import SimPhysics
from mobika_server.hardware.standalone import ModelDrive
from mobika_server.sim.simulator import Simulator


class StoppedClock:
    """A robot clock that only moves when the test says so."""

    scale = 1.0

    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t


def moved(a, b) -> float:
    return math.hypot(b.x - a.x, b.y - a.y)


def bound(cfg, v: float = 0.3, auto_stop: float = 0.25) -> float:
    """[m] the most a base at ``v`` [m/s] may cover when its command expires: until then, then braking."""
    return v * auto_stop + v * v / (2.0 * cfg.robot.max_linear_accel) + 0.02


def driving_sim(tmp_path: Path) -> tuple[Simulator, SimPhysics]:
    """A simulated base that drove 1 s at 0.3 m/s."""
    cfg = load_config(write_sim_config(tmp_path, sim_extra="wheel_noise = 0.0"))
    sim = Simulator.from_config(cfg)
    physics = SimPhysics(sim, StoppedClock(), 1.0 / cfg.sim.physics_rate, auto_stop=0.25)
    for _ in range(50):  # 1 s at 0.3 m/s, commanded every step as the control loop does
        sim.set_velocity_command(0.3, 0.0)
        physics.catch_up(sim.time + physics.dt)
    return sim, physics


def test_the_simulator_catching_up_a_frozen_second_stops_where_the_command_expired(tmp_path: Path):
    sim, physics = driving_sim(tmp_path)
    before = sim.truth()
    physics.catch_up(sim.time + 2.0, max_steps=1000)  # the daemon was frozen for 2 s
    assert sim.commanded() == (0.0, 0.0)
    assert moved(before, sim.truth()) < bound(sim.cfg)  # not 0.6 m of blind driving


def test_a_fresh_command_after_the_freeze_still_does_not_drive_the_frozen_time(tmp_path: Path):
    sim, physics = driving_sim(tmp_path)
    before = sim.truth()
    sim.set_velocity_command(0.3, 0.0)  # the control loop ran first after the freeze
    physics.catch_up(sim.time + 2.0, max_steps=1000)
    assert moved(before, sim.truth()) < bound(sim.cfg)


def test_the_model_drive_follows_a_command_only_until_it_expires(tmp_path: Path):
    cfg = load_config(write_sim_config(tmp_path))
    clock = StoppedClock()
    drive = ModelDrive(lambda topic, msg: None, cfg.robot, clock, auto_stop=0.25)

    async def main() -> None:
        for k in range(1, 51):  # 1 s of normal steps, commanded at each
            await drive.set_velocity(0.3, 0.0)
            clock.t = k * 0.02
            drive.advance(clock.t - 0.02, clock.t)

    asyncio.run(main())
    x0 = drive.base.pose[0]
    clock.t += 2.0
    drive.advance(clock.t - 2.0, clock.t)  # one step over the frozen 2 s
    assert (drive.base.cmd_v, drive.base.cmd_w) == (0.0, 0.0) and drive.base.v == 0.0
    assert drive.base.pose[0] - x0 < bound(cfg)
