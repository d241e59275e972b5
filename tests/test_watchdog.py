"""The drive watchdog: a stalled event loop gets the drive zeroed from another thread, and the stall is reported."""

from __future__ import annotations

import asyncio
import os
import select
import threading
import time

from conftest import TOKEN_ENV, write_sim_config

from mobika_server.config import load_config
from mobika_server.control.watchdog import LoopWatchdog
from mobika_server.hardware.base.arduino_codec import encode_motor_speeds
from mobika_server.hardware.serial.link import SerialLink
from mobika_server.runtime import Robot


def test_a_stall_zeroes_once_and_is_reported_when_the_loop_ticks_again():
    now = [0.0]
    zeroed = []
    dog = LoopWatchdog(0.25, lambda: zeroed.append(now[0]), clock=lambda: now[0])
    dog.tick()
    now[0] = 0.2
    assert not dog.check() and zeroed == []
    now[0] = 0.3
    assert dog.check() and zeroed == [0.3]
    now[0] = 0.9
    assert not dog.check() and zeroed == [0.3]
    assert dog.diagnostics()["stalled_now"] is True
    dog.tick()
    d = dog.diagnostics()
    assert d["stalls"] == 1 and d["stalled_now"] is False
    assert d["longest_stall"] == 0.9 and d["last_stall"]["detected_after"] == 0.3


def test_a_failing_zero_is_counted_and_the_watchdog_keeps_watching():
    now = [0.0]

    def broken() -> None:
        raise OSError("port gone")

    dog = LoopWatchdog(0.25, broken, clock=lambda: now[0])
    now[0] = 1.0
    assert dog.check()
    assert dog.diagnostics()["zero_errors"] == 1


def test_really_blocking_the_daemons_event_loop_gets_the_drive_zeroed_from_the_watchdog_thread(tmp_path):
    cfg = load_config(write_sim_config(tmp_path))

    async def main():
        robot = Robot(cfg, environ=TOKEN_ENV)
        await robot.start()
        try:
            sim = robot.backends.simulator
            # drive until the command is through (at most 5 s: a loaded machine may hold the sensors' first scans)
            for _ in range(50):
                robot.teleop(0.3, 0.0)
                await asyncio.sleep(0.1)
                if sim.commanded() == (0.3, 0.0):
                    break
            assert sim.commanded() == (0.3, 0.0)
            robot.teleop(0.3, 0.0)
            time.sleep(1.0)  # the loop is blocked: nothing on it runs, not even the control loop
            during = sim.commanded()  # read before yielding to the loop again
            await asyncio.sleep(0.3)
            return during, robot.diagnostics()["watchdog"]
        finally:
            await robot.stop()

    during, watchdog = asyncio.run(main())
    assert during == (0.0, 0.0)
    assert watchdog["running"] is True
    assert watchdog["stalls"] >= 1
    assert watchdog["longest_stall"] >= 0.9


def test_the_arduino_zero_is_written_to_the_port_from_another_thread():
    async def main():
        master, slave = os.openpty()
        link = SerialLink("mobika-base")
        await link.open(os.ttyname(slave), 57600)
        try:
            t = threading.Thread(target=link.write_from_thread, args=(b"\r" + encode_motor_speeds(0, 0),))
            t.start()
            t.join(timeout=5.0)
            got = b""
            deadline = time.monotonic() + 5.0
            while got.count(b"\r") < 2 and time.monotonic() < deadline:
                if select.select([master], [], [], 0.2)[0]:
                    got += os.read(master, 64)
            return got
        finally:
            await link.close()
            os.close(master)
            os.close(slave)

    assert asyncio.run(main()) == b"\rm 0 0\r"
