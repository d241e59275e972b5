"""The real RPLIDAR and LD06 drivers against their emulators on pseudo-terminals (real I/O, short real timeouts)."""

from __future__ import annotations

import asyncio
import contextlib
import math
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from simworlds import quiet_room_sim

from mobika_server.clock import Clock
from mobika_server.config import LidarConfig
from mobika_server.errors import DeviceError
from mobika_server.hardware.lidar import (
    Ld06Config,
    Ld06Device,
    RplidarConfig,
    RplidarDevice,
)
from mobika_server.hardware.lidar import rplidar_codec as rp
from mobika_server.hardware.lidar.build import build_lidar
from mobika_server.hardware.lidar.ld06_codec import Ld06Frame, encode_frame
from mobika_server.hardware.lidar.ld06_emulator import Ld06Emulator
from mobika_server.hardware.lidar.rplidar_emulator import RplidarEmulator
from mobika_server.messages import LaserScan
from mobika_server.sim.simulator import Simulator

WAIT = 5.0  # [s] hang guard for conditions that normally hold within a fraction of a second
RP_FAST = {"reset_wait": 0.05, "spin_up": 0.0, "response_timeout": 0.5, "first_data_timeout": 1.0, "data_timeout": 0.3}
LD_FAST = {"first_data_timeout": 1.0, "data_timeout": 0.3}


@pytest.fixture
def sim(tmp_path: Path) -> Simulator:
    return quiet_room_sim(tmp_path)


async def until(cond: Callable[[], bool], what: str, timeout: float = WAIT) -> None:
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    while not cond():
        if loop.time() > end:
            raise AssertionError(f"timed out waiting for {what}")
        await asyncio.sleep(0.005)


async def finish(task: asyncio.Task) -> BaseException | None:
    """Cancel ``task`` if still running; return the exception it ended with (None if cancelled or returned)."""
    if not task.done():
        task.cancel()
    with contextlib.suppress(asyncio.CancelledError):
        try:
            await task
        except Exception as err:  # noqa: BLE001 - handed to the test
            return err
    return None


@contextlib.asynccontextmanager
async def serving(emu):
    task = asyncio.create_task(emu.run())
    await until(lambda: os.path.exists(emu.port), "the emulator's port")
    try:
        yield emu
    finally:
        await finish(task)
        emu.close()


class Rig:
    """A driver publishing into a list, run as a task."""

    def __init__(self, make: Callable[[Callable[[str, object], None]], object]) -> None:
        self.scans: list[LaserScan] = []
        self.dev = make(lambda topic, msg: self.scans.append(msg) if topic == "scan" else None)
        self.task: asyncio.Task | None = None

    def start(self) -> Rig:
        self.task = asyncio.create_task(self.dev.run())
        return self

    async def scans_after(self, n: int) -> list[LaserScan]:
        target = len(self.scans) + n
        await until(lambda: len(self.scans) >= target or (self.task is not None and self.task.done()), "scans")
        assert len(self.scans) >= target, f"driver stopped: {self.task.exception()!r}"
        return self.scans[-n:]

    async def stop(self) -> BaseException | None:
        err = await finish(self.task) if self.task else None
        await self.dev.close()
        return err


def rplidar(sim: Simulator, emu: RplidarEmulator, **cfg) -> Rig:
    mount = sim.cfg.lidar.mount.pose()
    conf = RplidarConfig(port=emu.port, **{**RP_FAST, **cfg})
    return Rig(lambda pub: RplidarDevice(pub, conf, mount, emu.clock))


def ld06(sim: Simulator, emu: Ld06Emulator, **cfg) -> Rig:
    mount = sim.cfg.lidar.mount.pose()
    return Rig(lambda pub: Ld06Device(pub, Ld06Config(port=emu.port, **{**LD_FAST, **cfg}), mount, emu.clock))


def beam(scan: LaserScan, deg: float) -> float:
    i = round((math.radians(deg) - scan.angle_min) / scan.angle_increment) % len(scan.ranges)
    return float(scan.ranges[i])


def assert_matches_sim(scan: LaserScan, sim: Simulator) -> None:
    ref = sim.scan()
    assert len(scan.ranges) == len(ref.ranges) and scan.angle_min == ref.angle_min
    assert scan.angle_increment == pytest.approx(ref.angle_increment) and scan.mount == ref.mount
    both = np.isfinite(scan.ranges) & np.isfinite(ref.ranges)
    assert both.mean() > 0.95
    err = np.abs(scan.ranges - ref.ranges)[both]
    assert np.mean(err < 0.005) > 0.95 and err.max() < 0.1  # mm quantisation; a neighbour beam at corners
    for deg, want in ((0, 3.0), (90, 2.2), (180, 1.0), (-90, 0.8)):  # REP-103: left is +90 deg
        assert beam(scan, deg) == pytest.approx(want, abs=0.02)


def test_rplidar_scans_match_the_simulator_in_rep103(sim):
    async def main():
        async with serving(RplidarEmulator(sim, Clock())) as emu:
            rig = rplidar(sim, emu).start()
            scans = await rig.scans_after(2)
            assert rig.dev.status == "ok" and rig.dev.info == emu.info
            assert await rig.stop() is None
            assert rig.dev.status == "closed"
            await rig.dev.close()  # idempotent
            return scans, emu.requests, rig.dev.health()

    scans, requests, health = asyncio.run(main())
    for s in scans:
        assert_matches_sim(s, sim)
        assert 0.1 < s.scan_time < 0.3  # 330 rpm
    assert scans[1].stamp > scans[0].stamp
    handshake = [rp.CMD_STOP, rp.CMD_GET_HEALTH, rp.CMD_GET_INFO, rp.CMD_GET_SAMPLERATE, rp.CMD_SCAN]
    assert requests[:5] == handshake and requests[-1] == rp.CMD_STOP
    assert health["firmware"] == "1.29" and health["device_health"] == "good" and health["parse_errors"] == 0


def test_rplidar_health_warning_resets_and_recovers(sim):
    async def main():
        async with serving(RplidarEmulator(sim, Clock(), rpm=600)) as emu:
            emu.set_health(rp.HEALTH_WARNING, 0x0042)
            rig = rplidar(sim, emu).start()
            await rig.scans_after(1)
            assert rig.dev.resets == 1 and emu.resets == 1 and rig.dev.device_health == rp.Health(0)
            assert rig.dev.error is None
            await rig.stop()

    asyncio.run(main())


def test_rplidar_persistent_error_is_fatal(sim):
    async def main():
        async with serving(RplidarEmulator(sim, Clock())) as emu:
            emu.set_health(rp.HEALTH_ERROR, 0x0123, persistent=True)
            rig = rplidar(sim, emu, health_retries=1).start()
            await until(rig.task.done, "run() to fail")
            err = await rig.stop()
            assert isinstance(err, DeviceError) and "health error" in str(err) and "0x0123" in str(err)
            assert emu.resets == 1 and rp.CMD_SCAN not in emu.requests and not rig.scans

    asyncio.run(main())


def test_rplidar_periodic_health_check_resets_a_warning_while_scanning(sim):
    async def main():
        async with serving(RplidarEmulator(sim, Clock(), rpm=600)) as emu:
            rig = rplidar(sim, emu, health_interval=0.2).start()
            await rig.scans_after(1)
            emu.set_health(rp.HEALTH_WARNING)
            await until(lambda: emu.resets == 1, "a RESET")
            await rig.scans_after(2)
            assert rig.dev.resets == 1 and emu.requests.count(rp.CMD_SCAN) >= 2
            await rig.stop()

    asyncio.run(main())


def test_rplidar_skips_corrupt_bytes_and_truncated_nodes(sim):
    async def main():
        async with serving(RplidarEmulator(sim, Clock(), rpm=600)) as emu:
            rig = rplidar(sim, emu).start()
            await rig.scans_after(1)
            emu.inject(b"\x00\x00\x00\xfc\x00")
            await asyncio.sleep(0.05)
            emu.inject(rp.encode_node(False, 10, 12.0, 1000.0)[:3])
            await until(lambda: rig.dev.parser.errors >= 2, "two corrupt regions")
            after = await rig.scans_after(2)
            assert rig.dev.parser.skipped >= 5 and rig.task is not None and not rig.task.done()
            await rig.stop()
            return after

    after = asyncio.run(main())
    assert np.isfinite(after[-1].ranges).mean() > 0.5


def test_rplidar_silent_device_raises(sim):
    async def main():
        async with serving(RplidarEmulator(sim, Clock(), rpm=600)) as emu:
            rig = rplidar(sim, emu).start()
            await rig.scans_after(1)
            emu.set_silent(True)
            await until(rig.task.done, "run() to fail")
            err = await rig.stop()
            assert isinstance(err, DeviceError) and "no valid data" in str(err)
            assert rig.dev.status == "closed"

    asyncio.run(main())


@pytest.mark.parametrize("baud", [57600, 230400])
def test_rplidar_at_a_wrong_baud_rate_is_reported_not_crashed(sim, baud):
    async def main():
        async with serving(RplidarEmulator(sim, Clock(), rpm=600)) as emu:
            rig = rplidar(sim, emu, baudrate=baud).start()
            await until(rig.task.done, "run() to fail")
            err = await rig.stop()
            assert isinstance(err, DeviceError), err
            assert rig.scans == [] and rig.dev.status == "closed"
            assert emu.mismatched() is True  # the emulated UART saw the driver's line speed

    asyncio.run(main())


def test_ld06_at_a_wrong_baud_rate_is_reported_not_crashed(sim):
    async def main():
        async with serving(Ld06Emulator(sim, Clock())) as emu:
            rig = ld06(sim, emu, baudrate=115200).start()
            await until(rig.task.done, "run() to fail")
            err = await rig.stop()
            assert isinstance(err, DeviceError) and rig.scans == []

    asyncio.run(main())


def test_rplidar_vanish_raises_and_a_new_run_reconnects_after_reappear(sim):
    async def main():
        async with serving(RplidarEmulator(sim, Clock(), rpm=600)) as emu:
            rig = rplidar(sim, emu).start()
            await rig.scans_after(1)
            emu.vanish()
            await until(rig.task.done, "run() to fail after the vanish")
            assert isinstance(rig.task.exception(), DeviceError)
            again = asyncio.create_task(rig.dev.run())
            await until(again.done, "run() to fail without a device")
            assert isinstance(again.exception(), DeviceError) and "cannot open" in str(again.exception())
            emu.reappear()
            assert os.path.exists(emu.port)
            rig.start()
            await rig.scans_after(2)
            assert rig.dev.connects == 3
            await rig.stop()

    asyncio.run(main())


def test_ld06_scans_match_the_simulator_in_rep103(sim):
    async def main():
        async with serving(Ld06Emulator(sim, Clock())) as emu:
            rig = ld06(sim, emu).start()
            scans = await rig.scans_after(2)
            health = rig.dev.health()
            assert await rig.stop() is None
            return scans, health

    scans, health = asyncio.run(main())
    for s in scans:
        assert_matches_sim(s, sim)
        assert 0.05 < s.scan_time < 0.2  # 10 Hz
    assert health["rate_hz"] == pytest.approx(10.0) and health["crc_errors"] == 0


def test_ld06_skips_corrupt_bytes_and_truncated_frames(sim):
    frame = encode_frame(Ld06Frame(3600, 0, 880, 0, (1000,) * 12, (200,) * 12))

    async def main():
        async with serving(Ld06Emulator(sim, Clock())) as emu:
            rig = ld06(sim, emu).start()
            await rig.scans_after(1)
            emu.inject(b"\x00\x54\x13\x99")
            await asyncio.sleep(0.03)
            emu.inject(frame[:30])
            await until(lambda: rig.dev.parser.crc_errors >= 1 and rig.dev.parser.errors >= 2, "errors counted")
            await rig.scans_after(2)
            assert not rig.task.done()
            await rig.stop()

    asyncio.run(main())


def test_ld06_silent_device_raises_and_vanish_reconnects(sim):
    async def main():
        async with serving(Ld06Emulator(sim, Clock())) as emu:
            rig = ld06(sim, emu).start()
            await rig.scans_after(1)
            emu.set_silent(True)
            await until(rig.task.done, "run() to fail on silence")
            assert isinstance(rig.task.exception(), DeviceError)
            emu.set_silent(False)
            rig.start()
            await rig.scans_after(1)
            emu.vanish()
            await until(rig.task.done, "run() to fail after the vanish")
            assert isinstance(rig.task.exception(), DeviceError)
            emu.reappear()
            rig.start()
            await rig.scans_after(1)
            assert rig.dev.connects == 3
            await rig.stop()

    asyncio.run(main())


def test_ld06_without_frames_fails_to_connect(sim):
    async def main():
        async with serving(Ld06Emulator(sim, Clock())) as emu:
            emu.set_silent(True)
            rig = ld06(sim, emu, first_data_timeout=0.2).start()
            await until(rig.task.done, "connect to fail")
            err = await rig.stop()
            assert isinstance(err, DeviceError) and "no valid frame" in str(err)

    asyncio.run(main())


def test_emulators_respect_the_baud_budget(sim):
    with pytest.raises(ValueError):
        RplidarEmulator(sim, Clock(), sample_rate=4000.0)  # 20 kB/s do not fit into 115200 bit/s
    with pytest.raises(ValueError):
        Ld06Emulator(sim, Clock(), sample_rate=6000.0, baudrate=115200)


def test_a_second_driver_on_the_same_port_is_refused(sim):
    async def main():
        async with serving(Ld06Emulator(sim, Clock())) as emu:
            first = ld06(sim, emu).start()
            await first.scans_after(1)
            second = ld06(sim, emu).start()
            await until(second.task.done, "the second driver to fail")
            err = await second.stop()
            assert isinstance(err, DeviceError) and "cannot open" in str(err)
            assert not first.task.done()
            await first.stop()

    asyncio.run(main())


def test_build_lidar_takes_the_shared_options_from_the_lidar_section():
    lidar = LidarConfig(backend="rplidar", port="/dev/mobika-lidar", beams=720, range_max=8.0)
    dev = build_lidar(lidar, lambda topic, msg: None, Clock(), RplidarConfig(reset_wait=0.5, beams=90))
    assert isinstance(dev, RplidarDevice) and dev.name == "lidar"
    assert (dev.cfg.port, dev.cfg.beams, dev.cfg.range_max, dev.cfg.reset_wait) == ("/dev/mobika-lidar", 720, 8.0, 0.5)
    assert dev.mount == lidar.mount.pose()
    ld = build_lidar(lidar.model_copy(update={"backend": "ld06"}), lambda topic, msg: None, Clock())
    assert isinstance(ld, Ld06Device) and ld.cfg.baudrate == 230400
    with pytest.raises(DeviceError):
        build_lidar(LidarConfig(backend="rplidar"), lambda topic, msg: None, Clock())


def test_rplidar_on_a_pty_with_garbage_bursts_and_drifting_angles_has_no_holes(sim):
    async def main():
        emu = RplidarEmulator(sim, Clock(), rpm=420, rpm_wobble=0.03, garbage_every=2)
        async with serving(emu):
            rig = rplidar(sim, emu).start()
            scans = await rig.scans_after(8)
            health = rig.dev.health()
            sent = emu.garbage_sent
            await rig.stop()
            return scans, health, sent

    scans, health, sent = asyncio.run(main())
    nulls = np.mean([np.isnan(s.ranges).mean() for s in scans])
    assert nulls < 0.03  # 286 samples a turn into 360 beams: before hole filling ~21 % were nan
    assert sent - 13 <= health["skipped_bytes"] <= sent and health["missed_starts"] == 0


def test_lidar_baud_rate_and_scan_mode_come_from_the_lidar_section(sim):
    lidar = LidarConfig(backend="rplidar", port="/dev/x", baudrate=256000, scan_mode="force")
    dev = build_lidar(lidar, lambda topic, msg: None, Clock())
    assert (dev.cfg.baudrate, dev.cfg.scan_mode) == (256000, "force")
    with pytest.raises(DeviceError, match="scan_mode"):
        build_lidar(lidar.model_copy(update={"backend": "ld06"}), lambda topic, msg: None, Clock())

    async def main():
        async with serving(RplidarEmulator(sim, Clock(), rpm=600, baudrate=230400)) as emu:
            section = LidarConfig(backend="rplidar", port=emu.port, baudrate=230400, scan_mode="force")
            options = RplidarConfig(**RP_FAST)
            rig = Rig(lambda pub: build_lidar(section, pub, emu.clock, options)).start()
            await rig.scans_after(1)
            await rig.stop()
            return emu.requests

    requests = asyncio.run(main())
    assert rp.CMD_FORCE_SCAN in requests and rp.CMD_SCAN not in requests
