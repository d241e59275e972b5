"""The RPLIDAR driver's decode path fed by its emulator in virtual time: rate, holes, lost turns, the lidar gate."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from simworlds import quiet_room_sim

from mobika_server.control.motion_gate import GateInputs, GateLimits, MotionGate
from mobika_server.hardware.lidar import RplidarConfig, RplidarDevice
from mobika_server.hardware.lidar.lockstep import LockstepLidar, ManualClock
from mobika_server.hardware.lidar.rplidar_emulator import RplidarEmulator
from mobika_server.messages import Twist
from mobika_server.sim.simulator import Simulator


@pytest.fixture
def sim(tmp_path: Path) -> Simulator:
    return quiet_room_sim(tmp_path)


def a1_rig(sim: Simulator, **emu_kw) -> LockstepLidar:
    clock = ManualClock()
    emu = RplidarEmulator(sim, clock, **emu_kw)
    dev = RplidarDevice(lambda topic, msg: None, RplidarConfig(port=emu.port), sim.cfg.lidar.mount.pose(), clock)
    return LockstepLidar(emu, dev, clock)


@pytest.mark.parametrize("rpm", [330.0, 420.0])  # 5.5 Hz (364 samples a turn) and 7 Hz (286): fewer than 360 beams
def test_an_a1_with_garbage_bursts_keeps_its_rate_and_its_beams(sim, rpm):
    rig = a1_rig(sim, rpm=rpm, rpm_wobble=0.03, garbage_every=7, garbage_bytes=13)
    try:
        rig.run(10.0)
    finally:
        rig.emu.close()
    dev, parser = rig.driver, rig.driver.parser
    assert rig.scan_rate() == pytest.approx(rpm / 60.0, rel=0.02)  # no turn lost to the bursts
    assert parser.skipped == rig.emu.garbage_sent  # only the noise is dropped, never a node
    assert parser.errors == rig.emu.garbage_sent // 13
    assert dev.assembler.lost_turns == 0 and dev.assembler.missed_starts == 0
    assert rig.null_fraction() < 0.005  # a closed room: every beam sees a wall


def test_a_destroyed_start_node_is_counted_and_the_turns_split_at_the_wrap(sim):
    rig = a1_rig(sim, rpm=330.0)
    emit = rig.emu.emit

    def lossy(now: float) -> bytes:
        """Every 5th start node's flag byte hit by a bit error (S = !S then fails): the node is dropped."""
        data = bytearray(emit(now))
        for i in range(0, len(data) - 4, 5):
            if data[i] & 1 and rig.emu._rev % 5 == 0:
                data[i] |= 0b11
        return bytes(data)

    rig.emu.emit = lossy
    try:
        rig.run(6.0)
    finally:
        rig.emu.close()
    asm = rig.driver.assembler
    assert asm.missed_starts >= 5 and asm.lost_turns == 0
    assert rig.scan_rate() == pytest.approx(5.5, rel=0.03)


def test_a_turn_whose_boundaries_vanished_is_counted_lost_not_published_as_a_mix(sim):
    rig = a1_rig(sim, rpm=330.0)
    emit, dropped = rig.emu.emit, []

    def outage(now: float) -> bytes:
        data = emit(now)
        if 3.0 <= now < 3.4:  # 0.4 s of bytes lost (the USB adapter overran): more than two turns
            dropped.append(len(data))
            return b""
        return data

    rig.emu.emit = outage
    try:
        rig.run(6.0)
    finally:
        rig.emu.close()
    asm = rig.driver.assembler
    assert sum(dropped) > 0 and asm.lost_turns >= 1
    durations = np.array([s.scan_time for _, s in rig.scans[1:]])
    assert durations.max() < 1.3 / 5.5  # no published scan spans more than one turn


def test_teleop_is_never_zeroed_on_a_healthy_a1(sim):
    """10 s of teleop at 10 Hz on an A1 at 5.5 Hz with garbage bursts: the lidar gate never stops the drive."""
    rig = a1_rig(sim, rpm=330.0, rpm_wobble=0.03, garbage_every=7)
    gate = MotionGate(GateLimits(0.5, 1.5, 0.6, 2.5, deadman=0.5, lidar_stale=0.5))
    zeroed, modes = [], set()
    period = 0.05

    def control(t: float) -> None:
        if round(t / period, 6) % 1:
            return
        if round(t / 0.1, 6) % 1 == 0:
            gate.teleop(0.3, 0.0, t)
        last = rig.scans[-1] if rig.scans else None
        inputs = GateInputs(False, None if last is None else last[0], t, 0.0 if last is None else last[1].scan_time)
        out = gate.update(t, inputs)
        if t >= 1.0:  # the first scans arrive after two turns
            modes.add(gate.mode)
            zeroed.append(out == Twist())

    try:
        rig.run(11.0, control)
    finally:
        rig.emu.close()
    assert len(zeroed) == 201 and sum(zeroed) == 0 and modes == {"teleop"}
