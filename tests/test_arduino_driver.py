"""The ros_arduino_bridge drivers against the firmware emulator on a real pty (short real timeouts)."""

from __future__ import annotations

import asyncio
import contextlib
import math
import os
import termios
from collections.abc import AsyncIterator
from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import Path
from typing import Any

import pytest
from conftest import write_sim_config
from ptyclient import exchange, open_at

from mobika_server.clock import Clock
from mobika_server.config import load_config
from mobika_server.errors import ConfigError, DeviceError
from mobika_server.hardware.base.arduino import ArduinoDevices, build_arduino
from mobika_server.hardware.base.arduino_codec import encode_read_encoders, parse_encoders
from mobika_server.hardware.base.config import ArduinoConfig
from mobika_server.hardware.base.emulator import ArduinoEmulator
from mobika_server.hardware.sim_physics import SimPhysics
from mobika_server.messages import BumperState
from mobika_server.sim.simulator import Simulator


@dataclass
class Rig:
    sim: Simulator
    emu: ArduinoEmulator
    dev: ArduinoDevices
    clock: Clock
    topics: dict[str, Any] = field(default_factory=dict)
    tasks: dict[str, asyncio.Task[None]] = field(default_factory=dict)

    def start(self, *names: str) -> None:
        for name in names:
            self.tasks[name] = asyncio.create_task(getattr(self.dev, name).run())

    async def until(self, cond, timeout: float = 3.0) -> None:
        """Wait (real time) for ``cond()`` to hold; fail the test if it never does."""
        for _ in range(int(timeout / 0.01)):
            if cond():
                return
            await asyncio.sleep(0.01)
        raise AssertionError("condition not met in time")

    def m_commands(self) -> list[tuple[float, bytes]]:
        return [(t, c) for t, c in self.emu.received if c.startswith(b"m")]


@contextlib.asynccontextmanager
async def rig(tmp_path: Path, emu_kw: dict | None = None, **cfg_kw: Any) -> AsyncIterator[Rig]:
    cfg = load_config(write_sim_config(tmp_path, sim_extra="wheel_noise = 0.0"))
    sim = Simulator.from_config(cfg)
    clock = Clock()
    emu_kw = {"boot_delay": 0.02, **(emu_kw or {})}
    emu = ArduinoEmulator(sim, clock, **emu_kw)
    acfg = ArduinoConfig(port=emu.port, **{"reset_wait": 0.05, "reply_timeout": 0.1, **cfg_kw})
    r = Rig(sim, emu, None, clock)  # type: ignore[arg-type]
    r.dev = build_arduino(acfg, r.topics.__setitem__, clock, cfg.robot.wheel_radius, cfg.robot.wheel_base, 21.0, 29.4)
    background = [asyncio.create_task(emu.run()), asyncio.create_task(SimPhysics(sim, clock, 0.01).run())]
    try:
        yield r
    finally:
        for t in [*r.tasks.values(), *background]:
            t.cancel()
        await asyncio.gather(*r.tasks.values(), *background, return_exceptions=True)
        for d in (r.dev.drive, r.dev.bumper, r.dev.battery):
            await d.close()
        emu.close()


def test_driving_forward_moves_the_robot_and_odometry_follows(tmp_path: Path) -> None:
    async def main() -> None:
        async with rig(tmp_path) as r:
            r.start("drive")
            await r.until(lambda: "odom" in r.topics)
            start = r.sim.truth()
            await r.dev.drive.set_velocity(0.2, 0.0)
            assert r.dev.drive.ticks == (22, 22)
            await asyncio.sleep(1.0)
            truth, odom = r.sim.truth(), r.topics["odom"]
            forward = (truth.x - start.x) * math.cos(start.theta) + (truth.y - start.y) * math.sin(start.theta)
            assert forward > 0.1
            assert odom.pose.x > 0.1 and abs(odom.pose.y) < 0.01 and 0.1 < odom.twist.linear < 0.3
            v_cmd = 22 * 30 / r.dev.drive.geometry.tpm  # 22 ticks/frame at 30 Hz
            assert (r.emu.targets, r.emu.last_command[0]) == ((22, 22), pytest.approx(v_cmd))
            assert b"m 22 22" in [c for _, c in r.m_commands()]
            await r.dev.drive.set_velocity(0.0, 0.0)
            assert r.emu.last_command == (0.0, 0.0)  # sent before set_velocity returned
            await r.until(lambda: r.sim.truth_twist().linear == 0.0)
            stopped = r.clock.now()
            await r.until(lambda: r.topics["odom"].stamp > stopped + 0.05)
            odom, sim_odom = r.topics["odom"], r.sim.odometry().pose
            assert (odom.pose.x, odom.pose.y) == pytest.approx((sim_odom.x, sim_odom.y), abs=2e-3)  # within ticks
            assert odom.pose.theta == pytest.approx(sim_odom.theta, abs=2e-3)

    asyncio.run(main())


def test_motor_command_is_resent_inside_the_auto_stop(tmp_path: Path) -> None:
    async def main() -> None:
        async with rig(tmp_path, emu_kw={"auto_stop": 0.5}, resend_period=0.15) as r:
            r.start("drive")
            await r.until(lambda: "odom" in r.topics)
            await r.dev.drive.set_velocity(0.2, 0.0)
            await asyncio.sleep(1.2)  # more than twice the firmware's auto-stop interval
            assert r.emu.targets == (22, 22) and r.emu.last_command != (0.0, 0.0)
            sent = [c for _, c in r.m_commands()]
            assert sent.count(b"m 22 22") >= 4

    asyncio.run(main())


def test_firmware_auto_stops_without_resends(tmp_path: Path) -> None:
    async def main() -> None:
        async with rig(tmp_path, emu_kw={"auto_stop": 0.3}) as r:
            r.start("drive")
            await r.until(lambda: "odom" in r.topics)
            await r.dev.drive.set_velocity(0.2, 0.0)
            r.emu.set_silent(True)  # the link is dead both ways; the board keeps running
            await r.until(lambda: r.emu.last_command == (0.0, 0.0))
            with pytest.raises(DeviceError, match="no reply"):
                await asyncio.wait_for(r.tasks["drive"], 2.0)

    asyncio.run(main())


def test_port_vanishing_mid_motion_stops_and_reconnects(tmp_path: Path) -> None:
    async def main() -> None:
        async with rig(tmp_path) as r:
            r.start("drive", "bumper")
            await r.until(lambda: "odom" in r.topics)
            await r.dev.drive.set_velocity(0.2, 0.0)
            await asyncio.sleep(0.3)
            r.emu.vanish()
            with pytest.raises(DeviceError):
                await asyncio.wait_for(r.tasks["drive"], 1.0)
            assert r.emu.last_command == (0.0, 0.0) and r.sim._drive.cmd_v == 0.0
            assert r.dev.drive.ticks == (0, 0)
            assert r.dev.drive.status == "error" and r.dev.drive.health()["connected"] is False
            with pytest.raises(DeviceError):
                await asyncio.wait_for(r.tasks["bumper"], 1.0)
            assert r.topics["bumper"].pressed is None  # unreadable: unknown, not a contact
            r.emu.reappear()  # the same port name, a new pty (like udev's /dev/mobika-base)
            r.topics.clear()
            r.start("drive")  # the drive's backoff ends first: the bridge reconnects
            await r.until(lambda: "odom" in r.topics)
            assert "bumper" not in r.topics or r.topics["bumper"].pressed is None
            r.start("bumper")  # what the supervisor does after its backoff
            await r.until(lambda: "bumper" in r.topics and r.topics["bumper"].pressed is not None)
            assert r.dev.drive.status == "ok" and r.topics["bumper"].pressed is False
            await r.dev.drive.set_velocity(0.2, 0.0)
            assert r.emu.targets == (22, 22)

    asyncio.run(main())


def test_garbled_reply_zeroes_the_motors_while_the_port_works(tmp_path: Path) -> None:
    async def main() -> None:
        async with rig(tmp_path) as r:
            r.start("drive")
            await r.until(lambda: "odom" in r.topics)
            await r.dev.drive.set_velocity(0.2, 0.0)
            r.emu.garble_replies = 1
            with pytest.raises(DeviceError, match="bad reply"):
                await asyncio.wait_for(r.tasks["drive"], 1.0)
            await r.until(lambda: r.emu.last_command == (0.0, 0.0), timeout=0.5)
            assert r.m_commands()[-1][1] == b"m 0 0"

    asyncio.run(main())


def test_firmware_without_base_is_a_config_error(tmp_path: Path) -> None:
    async def main() -> None:
        async with rig(tmp_path, emu_kw={"use_base": False}) as r:
            r.start("drive", "battery")
            with pytest.raises(ConfigError, match="USE_BASE"):
                await asyncio.wait_for(r.tasks["drive"], 1.0)
            assert r.dev.drive.status == "error" and "USE_BASE" in r.dev.drive.error
            assert "'Invalid Command' to 'e' (a base command)" in r.dev.drive.error
            await r.until(lambda: "battery" in r.topics)  # the board itself still serves the battery
            assert not r.tasks["battery"].done()

    asyncio.run(main())


@pytest.mark.parametrize(
    "lacks, command, meaning",
    [("c", "c 4 0", "pin mode: make digital pin 4 (the bumper) an input"),
     ("w", "w 4 1", "digital write: switch on the internal pull-up of pin 4")],
)
def test_a_refused_pin_setup_names_the_command_not_use_base(tmp_path: Path, lacks, command, meaning) -> None:
    async def main() -> str:
        async with rig(tmp_path, emu_kw={"lacks": lacks}) as r:
            r.start("drive")
            with pytest.raises(ConfigError) as err:
                await asyncio.wait_for(r.tasks["drive"], 1.0)
            return str(err.value)

    message = asyncio.run(main())
    assert f"'Invalid Command' to {command!r} ({meaning})" in message
    assert "bumper_pullup = false" in message and "USE_BASE" not in message


def test_a_hung_board_is_declared_once_within_the_hang_budget(tmp_path: Path) -> None:
    """Three devices queue for a silent board: one fault after hang_timeout, not 2 x 0.2 s per device."""

    async def main() -> tuple[BaseException | None, float, int, dict]:
        async with rig(tmp_path, hang_timeout=0.2) as r:
            r.start("drive", "bumper", "battery")
            await r.until(lambda: "odom" in r.topics and "bumper" in r.topics and "battery" in r.topics)
            await r.dev.drive.set_velocity(0.2, 0.0)
            loop = asyncio.get_running_loop()
            t0 = loop.time()
            r.emu.set_silent(True)
            await asyncio.wait({r.tasks["drive"]}, timeout=3.0)
            elapsed = loop.time() - t0
            await asyncio.wait(set(r.tasks.values()), timeout=3.0)
            return r.tasks["drive"].exception(), elapsed, r.dev.bridge.faults, r.topics

    err, elapsed, faults, topics = asyncio.run(main())
    print(f"hung board detected by the drive after {elapsed:.3f} s (hang_timeout 0.2 s)")
    assert isinstance(err, DeviceError) and "the board is hung: no reply for 0.2 s" in str(err)
    assert faults == 1 and topics["bumper"].pressed is None


def test_one_writer_sends_every_motor_command_once(tmp_path: Path) -> None:
    async def main() -> list[tuple[float, bytes]]:
        async with rig(tmp_path) as r:
            r.start("drive", "bumper", "battery")
            await r.until(lambda: "odom" in r.topics)
            for i in range(120):  # a control loop at 50 Hz changing its command every other period
                await r.dev.drive.set_velocity(0.05 * ((i // 2) % 4), 0.0)
                await asyncio.sleep(0.02)
            return r.m_commands()

    sent = asyncio.run(main())
    repeats = [b for (ta, a), (tb, b) in pairwise(sent) if a == b and tb - ta < 0.2]
    assert len(sent) >= 55 and repeats == []  # a same command again is only the 0.25 s resend


def test_bumper_and_battery_read_through_the_pins(tmp_path: Path) -> None:
    async def main() -> None:
        async with rig(tmp_path) as r:
            r.start("bumper", "battery")
            await r.until(lambda: "bumper" in r.topics and "battery" in r.topics)
            assert r.topics["bumper"].pressed is False
            bat, truth = r.topics["battery"], r.sim.battery()
            assert bat.voltage == pytest.approx(truth.voltage, abs=30.0 / 1023)
            assert bat.percentage == pytest.approx((bat.voltage - 21.0) / 8.4)
            r.sim.bumper = lambda: BumperState(r.sim.time, True)  # type: ignore[method-assign]
            await r.until(lambda: r.topics["bumper"].pressed is True, timeout=1.0)
            assert b"w 4 1" in [c for _, c in r.emu.received]  # the pull-up was enabled at connect

    asyncio.run(main())


def test_no_board_on_the_port(tmp_path: Path) -> None:
    async def main() -> None:
        async with rig(tmp_path) as r:
            r.emu.set_silent(True)
            r.start("drive")
            with pytest.raises(DeviceError, match="no reply to 'b'"):
                await asyncio.wait_for(r.tasks["drive"], 2.0)
            nowhere = ArduinoConfig(port=str(tmp_path / "nothing"), reset_wait=0.0)
            missing = build_arduino(nowhere, lambda t, m: None, r.clock, 0.06, 0.3, 21.0, 29.4)
            with pytest.raises(DeviceError, match="cannot open"):
                await missing.drive.run()

    asyncio.run(main())




def test_emulator_speaks_the_firmware_byte_for_byte(tmp_path: Path) -> None:
    async def main() -> None:
        async with rig(tmp_path, emu_kw={"boot_delay": 0.0, "encoder_start": (2**31 - 5, -7)}) as r:
            fd = open_at(r.emu.port, termios.B57600)
            try:
                assert await exchange(fd, b"b\r") == b" 57600\r\n"
                assert await exchange(fd, b"e\r") == b"2147483643 -7\r\n"
                assert await exchange(fd, b"m 10 -10\r") == b"OK\r\n"
                assert r.emu.targets == (10, -10) and r.emu.last_command[0] == 0.0
                assert await exchange(fd, b"\r") == b"Invalid Command\r\n"  # no command letter
                assert await exchange(fd, b"q\r") == b"Invalid Command\r\n"
                assert await exchange(fd, b"xb\r") == b" 57600\r\n"  # the last letter before a blank counts
                assert await exchange(fd, b"u 20:12:0:50\r") == b"OK\r\n"
                assert await exchange(fd, b"d 4\r") == b"1\r\n"  # pulled up, not pressed
                assert await exchange(fd, b"m 0 0\r") == b"OK\r\n" and r.emu.targets == (0, 0)
            finally:
                os.close(fd)

    asyncio.run(main())


def test_the_watchdog_processs_zero_does_not_desync_the_replies(tmp_path: Path) -> None:
    """The watchdog's '\\rm 0 0\\r', written through its own descriptor, draws two replies nobody asked for; counted
    in the shared block they must not be taken for later ones."""
    from mobika_server.control import drive_watchdog as shm

    async def main() -> tuple[str, int, tuple[int, int]]:
        async with rig(tmp_path) as r:
            block = bytearray(shm.SIZE)
            r.dev.drive.count_foreign_replies(lambda: int(shm.read(block, "stop_crs")))
            stop = r.dev.drive.port_stop()
            args = shm.Args(0.25, -1, -1, stop.port, stop.data)
            r.start("drive", "bumper", "battery")
            await r.until(lambda: "odom" in r.topics)
            await r.dev.drive.set_velocity(0.2, 0.0)
            for _ in range(5):
                assert shm.send_stop(args, block)  # the replies come after the next request went out
                await r.dev.bridge.request(encode_read_encoders(), parse_encoders)
                await asyncio.sleep(0.2)
            await r.until(lambda: r.emu.targets == (22, 22))  # the drive loop's resend restores the command
            assert shm.read(block, "stop_crs") == 10
            return r.dev.drive.status, r.dev.bridge.faults, r.emu.targets

    status, faults, targets = asyncio.run(main())
    assert status == "ok" and faults == 0 and targets == (22, 22)


def test_the_charge_pin_reports_charging_while_the_robot_is_on_the_dock(tmp_path: Path) -> None:
    """The dock's contacts carry the charger's voltage to a digital pin: the battery says charging from it."""
    from mobika_server.autonomy.dock_shape import docked_pose

    async def main() -> tuple[bool, bool]:
        async with rig(tmp_path, emu_kw={"cfg": ArduinoConfig(port="unused", charge_pin=7)}, charge_pin=7) as r:
            r.start("battery")
            await r.until(lambda: "battery" in r.topics)
            away = r.topics["battery"].charging
            r.sim.set_truth(docked_pose(r.sim.world.docks[0].pose))
            await r.until(lambda: r.topics["battery"].charging is True, timeout=3.0)
            return away, r.topics["battery"].charging

    away, docked = asyncio.run(main())
    assert away is False and docked is True
