"""A resting simulator is stepped at the rest's wake-ups (and when a device reads or commands it): the same steps as
stepping it every dt, so a run equals one that never rests."""

from __future__ import annotations

import asyncio
from dataclasses import replace
from pathlib import Path

from conftest import write_sim_config

from mobika_server.clock import Clock, run_virtual
from mobika_server.config import load_config
from mobika_server.hardware.sim_backends import SimAxis, SimBattery, SimDrive
from mobika_server.hardware.sim_physics import SimPhysics
from mobika_server.sim.simulator import BUMPER_LATCH, Simulator

DT, REST = 0.02, 0.1  # [s]


def new_sim(tmp_path: Path) -> Simulator:
    return Simulator.from_config(load_config(write_sim_config(tmp_path)))


def test_a_resting_physics_steps_as_one_that_never_rests_and_a_command_ends_the_rest_at_once(tmp_path: Path) -> None:
    sims = [new_sim(tmp_path), new_sim(tmp_path)]  # the same seed: the same noise draws step by step

    async def main() -> dict[str, list]:
        loop, clock = asyncio.get_running_loop(), Clock()
        got: dict[str, list] = {"odom": [], "battery": [], "peer_odom": []}
        drive = SimDrive(lambda _, m: got["odom"].append(m), sims[0], clock)
        battery = SimBattery(lambda _, m: got["battery"].append((clock.now(), m)), sims[0], clock)
        axis = SimAxis(lambda _, m: None, sims[0], clock)
        resting = SimPhysics(sims[0], clock, DT, rest=REST)
        resting.attach([drive, battery, axis])
        peer_drive = SimDrive(lambda _, m: got["peer_odom"].append(m), sims[1], clock)
        stepping = SimPhysics(sims[1], clock, DT)
        stepping.attach([peer_drive])
        tasks = [asyncio.create_task(t) for t in (resting.run(), stepping.run(), battery.run(), axis.run())]
        t0 = clock.now()

        async def until(t: float) -> None:  # commands 5 ms after a step of the peer (whose steps are due then)
            await asyncio.sleep(t0 + t - clock.now())

        await until(1.005)
        got["resting_first_second"] = [len(got["odom"]), len(got["peer_odom"])]
        await drive.set_velocity(0.3, 0.4)  # the resting physics first takes its steps due, then steps every dt
        sims[1].set_velocity_command(0.3, 0.4)
        got["at_command"] = [sims[0].time, sims[1].time, sims[0].commanded_at, sims[1].commanded_at]
        n = len(got["odom"])
        await until(2.0125)
        got["moving_second"] = [len(got["odom"]) - n]
        await until(3.0125)  # 7.5 ms after a step of either (the resting one woke with the command)
        await drive.set_velocity(0.0, 0.0)
        sims[1].set_velocity_command(0.0, 0.0)
        await until(4.505)  # at rest again: the tablet axis homes
        await axis.home()
        sims[1].axis_home()
        got["axis_moving"] = [sims[0].resting()]
        await until(14.005)
        resting.sync()  # as a device reading it would
        for t in tasks:
            t.cancel()
        return got

    got = run_virtual(main())
    assert got["resting_first_second"] == [11, 51]  # odometry at t = 0, 0.1, ... 1.0 while resting; every dt else
    a, b, a_cmd, b_cmd = got["at_command"]
    assert a == b and a_cmd == b_cmd
    assert got["moving_second"] == [50]
    assert got["axis_moving"] == [False]
    # synced before each sample: never older than stepping every dt makes it (its last step up to 1.5 dt ago)
    assert all(t - 1.5 * DT < m.stamp <= t + DT / 2 + 1e-9 for t, m in got["battery"])
    assert sims[0].time == sims[1].time
    assert sims[0].truth() == sims[1].truth() and sims[0].truth().x > 0.3
    assert sims[0].odometry() == sims[1].odometry()
    assert sims[0].battery() == sims[1].battery()
    assert sims[0].axis_state() == sims[1].axis_state() and sims[0].axis_state().homed
    assert sims[0].resting() and got["odom"][-1].pose == sims[0].odometry().pose


def test_the_simulator_rests_only_with_the_base_at_rest_the_bumper_released_no_contact_and_the_axis_still(
    tmp_path: Path,
) -> None:
    sim = new_sim(tmp_path)
    assert sim.resting()
    sim.set_velocity_command(0.0, 0.5)
    assert not sim.resting()  # commanded: the next step moves
    sim.step(1.0)
    sim.set_velocity_command(0.0, 0.0)
    assert not sim.resting()  # still turning while it decelerates
    sim.step(2.0)
    assert sim.resting()
    truth = sim.truth()
    sim.set_velocity_command(0.5, 0.0)
    while not sim.bumper().pressed:  # straight on into whatever is ahead
        sim.step(DT)
    sim.set_velocity_command(0.0, 0.0)
    sim.step(DT)
    assert sim.bumper().pressed and not sim.resting() and sim.truth() != truth
    sim.step(BUMPER_LATCH + DT)
    assert not sim.bumper().pressed and not sim.resting()  # released, but still touching (a contact event)
    sim.set_velocity_command(-0.2, 0.0)
    sim.step(1.0)
    sim.set_velocity_command(0.0, 0.0)
    sim.step(1.0)
    assert sim.resting()
    sim.axis_home()
    assert not sim.resting()
    sim.step(30.0)
    assert sim.axis_state().homed and sim.resting()


def test_with_a_resting_physics_a_still_axis_is_published_once_and_again_from_its_next_command(tmp_path: Path) -> None:
    sim = new_sim(tmp_path)

    async def main() -> dict[str, object]:
        clock, published = Clock(), []
        axis = SimAxis(lambda _, m: published.append(m), sim, clock)
        physics = SimPhysics(sim, clock, DT, rest=REST)
        physics.attach([axis])
        tasks = [asyncio.create_task(physics.run()), asyncio.create_task(axis.run())]
        out: dict[str, object] = {}
        await asyncio.sleep(2.0)
        out["still"] = len(published)
        await axis.home()
        await asyncio.sleep(0.45)
        out["homing"] = len(published) - out["still"]
        while not sim.axis_state().homed:
            await asyncio.sleep(0.1)
        await asyncio.sleep(0.2)
        n = len(published)
        await asyncio.sleep(2.0)
        out["homed_still"] = len(published) - n
        out["latest_is_now"] = replace(published[-1], stamp=0.0) == replace(sim.axis_state(), stamp=0.0)
        await axis.move_to(0.8)
        out["commanded"] = published[-1].target
        for t in tasks:
            t.cancel()
        return out

    out = run_virtual(main())
    assert out["still"] == 1  # the start's state, nothing more while still
    assert out["homing"] == 5  # at the command, then every 0.1 s while moving
    assert out["homed_still"] == 0 and out["latest_is_now"]
    assert out["commanded"] == 0.8


def test_a_catch_up_after_a_stalled_loop_publishes_the_odometry_of_each_chunk(tmp_path: Path) -> None:
    sim = new_sim(tmp_path)

    async def main() -> list[float]:
        loop, clock = asyncio.get_running_loop(), Clock()
        stamps: list[float] = []
        drive = SimDrive(lambda _, m: stamps.append(m.stamp), sim, clock)
        physics = SimPhysics(sim, clock, DT)
        physics.attach([drive])
        task = asyncio.create_task(physics.run())
        await drive.set_velocity(0.3, 0.0)
        await asyncio.sleep(0.5)
        stamps.clear()
        loop.advance(0.8)  # the loop stalled: 40 steps are due at once, taken in chunks of 10
        await asyncio.sleep(0.01)
        task.cancel()
        return stamps

    stamps = run_virtual(main())
    assert len(stamps) >= 4 and stamps[-1] == sim.odometry().stamp
    gaps = [b - a for a, b in zip(stamps[:4], stamps[1:5], strict=False)]
    assert all(abs(g - 10 * DT) < 1e-6 for g in gaps[:3])  # a message after each chunk, not one after all four
