"""The drive watchdog process: it stops the drive on the port while this process's GIL is held, and when it dies."""

from __future__ import annotations

import asyncio
import ctypes
import logging
import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
import tty
from pathlib import Path

import pytest
from conftest import TOKEN_ENV, write_sim_config

from mobika_server.config import load_config
from mobika_server.control import drive_watchdog as shm
from mobika_server.control import watchdog as watchdog_mod
from mobika_server.control.watchdog import ProcessWatchdog
from mobika_server.hardware.base.arduino_codec import encode_motor_speeds
from mobika_server.hardware.interfaces import PortStop
from mobika_server.runtime import Robot

STOP = b"\r" + encode_motor_speeds(0, 0)

# Reads the pty master (fd argv[2], inherited) and prints "<CLOCK_MONOTONIC> <hex>" per chunk: a clock outside the
# frozen process (CLOCK_MONOTONIC is one clock for every process on the machine).
READER = """
import os, select, sys, time
deadline, fd = time.monotonic() + float(sys.argv[1]), int(sys.argv[2])
while time.monotonic() < deadline:
    if select.select([fd], [], [], 0.05)[0]:
        try:
            data = os.read(fd, 256)
        except OSError:
            break
        print(time.monotonic(), data.hex(), flush=True)
"""


def test_a_stall_is_counted_once_stopped_once_and_closed_by_the_next_heartbeat(tmp_path: Path):
    now, wall = [10.0], [1000.0]
    port = tmp_path / "port"
    port.write_bytes(b"")
    block = bytearray(shm.SIZE)
    shm.write(block, "beat_time", 10.0)
    watch = shm.Watch(shm.Args(0.25, -1, -1, str(port), STOP), block, lambda: now[0], lambda: wall[0])
    now[0] = 10.2
    watch.poll()
    assert shm.read(block, "stalls") == 0 and port.read_bytes() == b""
    now[0] = 10.3
    watch.poll()
    now[0] = 10.9
    watch.poll()
    assert port.read_bytes() == STOP  # once per stall, not at every poll
    assert shm.read(block, "stalls") == 1 and shm.read(block, "stalled_now") == 1
    assert shm.read(block, "stop_crs") == 2 and shm.read(block, "alive") == 3
    shm.write(block, "beat_time", 11.0)
    shm.add(block, "beat")
    watch.poll()
    assert shm.read(block, "stalled_now") == 0 and shm.read(block, "last_ended") == 1000.0
    assert math.isclose(shm.read(block, "last_duration"), 1.0)
    assert math.isclose(shm.read(block, "last_detected_after"), 0.3)
    assert math.isclose(shm.read(block, "longest"), 1.0)


def test_a_stop_the_port_refuses_is_counted_and_retried_at_every_poll(tmp_path: Path):
    now = [0.0]
    block = bytearray(shm.SIZE)
    watch = shm.Watch(shm.Args(0.25, -1, -1, str(tmp_path / "gone"), STOP), block, lambda: now[0])
    for t in (1.0, 1.05, 1.1):
        now[0] = t
        watch.poll()
    assert shm.read(block, "stalls") == 1 and shm.read(block, "zero_errors") == 3
    assert shm.read(block, "stop_crs") == 0


def hold_the_gil(seconds: float) -> tuple[float, float]:
    """Keep the GIL for ``seconds`` [s] and return when the hold began and ended (time.monotonic).

    The switch interval is set longer than the hold, and nothing in the loop lets go of the GIL (a short regex
    match, time.monotonic). A thread that began waiting under the old 5 ms interval may still take the GIL once:
    the hold begins after 50 ms of spinning, by when such a waiter has had its turn and waits under the new one.
    (A single catastrophic regex match extrapolated from a probe came out 0.27-0.5x the time asked for.)"""
    pattern = re.compile(r"(a+)+$")
    old = sys.getswitchinterval()
    sys.setswitchinterval(seconds + 5.0)
    try:
        warm = time.monotonic()
        while time.monotonic() - warm < 0.05:
            pattern.match("a" * 10 + "b")
        start = time.monotonic()
        while time.monotonic() - start < seconds:
            pattern.match("a" * 10 + "b")
        return start, time.monotonic()
    finally:
        sys.setswitchinterval(old)


def test_the_stop_reaches_the_port_while_a_worker_holds_the_gil():
    master, slave = os.openpty()
    tty.setraw(slave)
    reader = subprocess.Popen(
        [sys.executable, "-c", READER, "30", str(master)], stdout=subprocess.PIPE, pass_fds=(master,)
    )
    dog = ProcessWatchdog(0.25, PortStop(os.ttyname(slave), STOP))
    sentinel: list[float] = []

    def beat_in_python() -> None:  # any Python thread runs only while nobody holds the GIL
        while len(sentinel) < 100_000:
            sentinel.append(time.monotonic())
            time.sleep(0.005)

    async def main() -> tuple[float, float]:
        task = asyncio.create_task(dog.run())
        try:
            for _ in range(500):  # the process is up and polling (a loaded machine may take a while)
                dog.tick()
                await asyncio.sleep(0.01)
                if dog.armed():
                    break
            assert dog.armed()
            threading.Thread(target=beat_in_python, daemon=True).start()
            ticker = asyncio.create_task(heartbeats())
            await asyncio.sleep(0.2)
            held = await asyncio.to_thread(hold_the_gil, 3.0)
            await asyncio.sleep(0.3)
            ticker.cancel()
            return held
        finally:
            task.cancel()
            await dog.stop()

    async def heartbeats() -> None:
        while True:
            dog.tick()
            await asyncio.sleep(0.02)

    try:
        start, released = asyncio.run(main())
        diagnostics = dog.diagnostics()
    finally:
        dog.close()
        reader.send_signal(signal.SIGTERM)
        out = reader.communicate(timeout=10)[0].decode()
        os.close(master)
        os.close(slave)
    arrivals = [(float(t), bytes.fromhex(h)) for t, h in (line.split() for line in out.splitlines())]
    assert not [t for t in sentinel if start + 0.05 < t < released - 0.05], "the GIL was released meanwhile"
    assert released - start > 1.5
    assert b"".join(data for _, data in arrivals) == STOP * diagnostics["stalls"]  # one stop per stall
    arrived = min(t for t, _ in arrivals if t > start)
    assert arrived < start + 0.25 + 1.0  # in time: the timeout plus a generous bound
    assert released - arrived > 1.0  # long before the worker let go of the GIL
    assert diagnostics["longest_stall"] >= released - start - 0.1
    assert diagnostics["last_stall"]["detected_after"] >= 0.25


DAEMON = """
import asyncio, sys, time
from mobika_server.control.watchdog import ProcessWatchdog
from mobika_server.hardware.interfaces import PortStop

async def main():
    dog = ProcessWatchdog(0.25, PortStop(sys.argv[1], bytes.fromhex(sys.argv[2])))
    asyncio.get_running_loop().create_task(dog.run())
    while not dog.armed():
        dog.tick()
        await asyncio.sleep(0.01)
    print(dog.pid, flush=True)
    while True:
        dog.tick()
        await asyncio.sleep(0.02)

asyncio.run(main())
"""


def process_gone(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except FileNotFoundError:
        return True
    return state in ("Z", "X")  # exited, not yet reaped by whoever inherited it


def test_a_killed_daemon_gets_its_drive_stopped_and_takes_the_watchdog_along():
    master, slave = os.openpty()
    tty.setraw(slave)
    os.set_blocking(master, False)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    daemon = subprocess.Popen(
        [sys.executable, "-c", DAEMON, os.ttyname(slave), STOP.hex()], stdout=subprocess.PIPE, env=env
    )
    try:
        pid = int(daemon.stdout.readline())
        time.sleep(0.3)
        with pytest.raises(BlockingIOError):
            os.read(master, 64)  # heartbeats flow: nothing was written
        daemon.kill()
        daemon.wait(5)
        got = b""
        deadline = time.monotonic() + 5.0
        while got != STOP and time.monotonic() < deadline:
            try:
                got += os.read(master, 64)
            except BlockingIOError:
                time.sleep(0.01)
        for _ in range(500):
            if process_gone(pid):
                break
            time.sleep(0.01)
        assert got == STOP
        assert process_gone(pid)
    finally:
        daemon.kill()
        os.close(master)
        os.close(slave)


async def until(cond, timeout: float = 10.0) -> None:
    for _ in range(int(timeout / 0.02)):
        if cond():
            return
        await asyncio.sleep(0.02)
    raise AssertionError("condition not met in time")


def test_the_daemon_restarts_a_killed_watchdog_reports_it_and_stops_it_at_shutdown(tmp_path: Path):
    cfg = load_config(write_sim_config(tmp_path))

    async def main() -> tuple[int, int, dict, dict]:
        robot = Robot(cfg, environ=TOKEN_ENV)
        await robot.start()
        try:
            await until(lambda: robot.diagnostics()["watchdog"]["running"])
            first = robot.watchdog.pid
            os.kill(first, signal.SIGKILL)
            await until(lambda: robot.watchdog.pid != first and robot.diagnostics()["watchdog"]["running"])
            second = robot.watchdog.pid
            d = robot.diagnostics()
        finally:
            await robot.stop()
        return first, second, d, robot.diagnostics()

    first, second, d, after = asyncio.run(main())
    assert d["watchdog"]["restarts"] == 1 and d["watchdog"]["last_exit"] == -signal.SIGKILL
    assert d["tasks"]["drive_watchdog"]["restarts"] == 1
    assert "exited with code -9" in d["tasks"]["drive_watchdog"]["last_error"]
    assert process_gone(first) and process_gone(second)  # stopped (and reaped) at shutdown
    assert after["watchdog"]["running"] is False


def test_the_robot_does_not_drive_while_no_watchdog_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    cfg = load_config(write_sim_config(tmp_path))
    monkeypatch.setattr(watchdog_mod, "child_command", lambda args: [sys.executable, "-c", "raise SystemExit(3)"])

    async def main() -> tuple[list, str, dict]:
        robot = Robot(cfg, environ=TOKEN_ENV)
        await robot.start()
        try:
            commanded = []
            for _ in range(20):
                robot.teleop(0.3, 0.0)
                await asyncio.sleep(0.1)
                commanded.append(robot.backends.simulator.commanded())
            return commanded, robot.status()["mode"], robot.diagnostics()
        finally:
            await robot.stop()

    commanded, mode, d = asyncio.run(main())
    assert set(commanded) == {(0.0, 0.0)}
    assert mode == "watchdog_down"
    assert d["watchdog"]["running"] is False and d["watchdog"]["last_exit"] == 3
    assert d["tasks"]["drive_watchdog"]["restarts"] >= 1


def test_a_stall_of_the_daemons_event_loop_is_counted_by_the_watchdog_process(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
):
    cfg = load_config(write_sim_config(tmp_path))

    async def main() -> tuple[int, dict, dict]:
        robot = Robot(cfg, environ=TOKEN_ENV)
        await robot.start()
        try:
            await until(lambda: robot.diagnostics()["watchdog"]["running"])
            await asyncio.sleep(0.2)
            diag = robot.diagnostics()["watchdog"]
            policy, priority = os.sched_getscheduler(diag["pid"]), os.getpriority(os.PRIO_PROCESS, diag["pid"])
            assert diag["scheduling"] == {os.SCHED_FIFO: "SCHED_FIFO 10"}.get(
                policy, "nice -10" if priority == -10 else "normal")  # what it says is what the kernel gives it
            before = robot.diagnostics()["watchdog"]["stalls"]
            time.sleep(1.0)  # the loop is blocked: not even the control loop runs
            during = robot.diagnostics()["watchdog"]  # read before yielding to the loop again
            await until(lambda: not robot.diagnostics()["watchdog"]["stalled_now"])
            await asyncio.sleep(0.2)  # the control loop's next heartbeat logs the stall
            return before, during, robot.diagnostics()["watchdog"]
        finally:
            await robot.stop()

    with caplog.at_level(logging.ERROR, logger="mobika_server.control.watchdog"):
        before, during, after = asyncio.run(main())
    assert during["stalled_now"] is True and during["stalls"] == before + 1
    assert after["stalls"] == before + 1 and after["longest_stall"] >= 0.9 and after["running"] is True
    assert after["port"] is None  # the simulated drive lives in this process: it stands still with it
    logged = [r.getMessage() for r in caplog.records if r.name == "mobika_server.control.watchdog"]
    assert any(m.startswith("control loop stalled for 1.") and "stood still" in m for m in logged)


# A ros_arduino_bridge board in a process of its own (so the frozen daemon does not freeze it): it prints its port,
# then "<CLOCK_MONOTONIC> <hex>" for every chunk of bytes it receives. A real board has a CPU of its own: this one
# runs ahead of the test run's other processes (nice -10, where allowed), so their load does not delay its stamps.
# Not real-time as the watchdog is: it simulates a whole robot, and a busy real-time process makes the kernel's RT
# throttling pause every real-time task, the watchdog with it.
BOARD = """
import asyncio, os, sys, time
try:
    os.setpriority(os.PRIO_PROCESS, 0, -10)
except OSError:
    pass
from mobika_server.clock import Clock
from mobika_server.config import load_config
from mobika_server.hardware.base.emulator import ArduinoEmulator
from mobika_server.sim.simulator import Simulator

async def main():
    emu = ArduinoEmulator(Simulator.from_config(load_config(sys.argv[1])), Clock())
    receive = emu.receive
    def logged(data):
        print(time.monotonic(), data.hex(), flush=True)
        receive(data)
    emu.receive = logged
    print(emu.port, flush=True)
    await emu.run()

asyncio.run(main())
"""


async def keep_driving(robot: Robot) -> None:
    """Teleop forward, well within the deadman, until cancelled."""
    while True:
        robot.teleop(0.2, 0.0)
        await asyncio.sleep(0.05)


def board_commands(log: bytes) -> list[tuple[float, bytes]]:
    """The BOARD's log as (time the board had the whole command, the command), in order."""
    commands, pending = [], b""
    for line in log.decode().splitlines():
        t, data = line.split()
        pending += bytes.fromhex(data)
        *whole, pending = pending.split(b"\r")
        commands += [(float(t), c) for c in whole if c]
    return commands


def read_line(fd: int) -> bytes:
    """One line from ``fd``, byte by byte (a buffered reader would keep what follows it from the raw reads)."""
    line = b""
    while not line.endswith(b"\n"):
        line += os.read(fd, 1)
    return line


def hold_the_gil_until_stopped(log_fd: int, log: bytearray, after: float, timeout: float) -> tuple[float, float]:
    """Keep the GIL from the moment this is called until the BOARD logged a zero motor command, and ``after`` s more.

    Nothing here lets go of the GIL: the switch interval is longer than the hold, the board's log (non-blocking) is
    read through ctypes.PyDLL (its calls keep the GIL) and time.monotonic() keeps it too. What the board logged
    before and meanwhile is appended to ``log``. Ends after ``timeout`` s at most, stopped or not.
    """
    read = ctypes.PyDLL(None).read
    chunk = ctypes.create_string_buffer(4096)
    zero = encode_motor_speeds(0, 0).rstrip(b"\r")
    start = time.monotonic()
    stopped_at = math.inf
    while time.monotonic() < min(start + timeout, stopped_at + after):
        n = read(log_fd, chunk, len(chunk))
        if n > 0:
            log += chunk.raw[:n]
            if stopped_at == math.inf and b"\n" in log:
                complete = bytes(log[: log.rindex(b"\n") + 1])
                if any(at > start and c == zero for at, c in board_commands(complete)):
                    stopped_at = time.monotonic()
    return start, time.monotonic()


def test_the_daemon_holding_its_gil_gets_its_arduino_drive_stopped_by_the_watchdog(tmp_path: Path):
    board_dir = tmp_path / "board"
    board_dir.mkdir()
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    board = subprocess.Popen(
        [sys.executable, "-c", BOARD, str(write_sim_config(board_dir))], stdout=subprocess.PIPE, env=env
    )
    log_fd, log = board.stdout.fileno(), bytearray()
    try:
        port = read_line(log_fd).decode().strip()
        os.set_blocking(log_fd, False)
        extra = f'\n[drive]\nbackend = "ros_arduino_bridge"\nport = "{port}"\n\n[arduino]\nreset_wait = 0.05\n'
        cfg = load_config(write_sim_config(tmp_path, extra=extra))

        async def main() -> tuple[float, float, dict, str]:
            robot = Robot(cfg, environ=TOKEN_ENV)
            await robot.start()
            try:
                for _ in range(250):  # connected, watched, and driving (a loaded machine may take a few seconds)
                    robot.teleop(0.2, 0.0)
                    await asyncio.sleep(0.02)
                    if robot.diagnostics()["watchdog"]["running"] and robot.backends.drive.ticks != (0, 0):
                        break
                assert robot.backends.drive.ticks != (0, 0)
                driving = asyncio.create_task(keep_driving(robot))  # up to the freeze: the deadman stops nothing
                await asyncio.sleep(0.2)
                interval = sys.getswitchinterval()
                sys.setswitchinterval(60.0)  # set before the hold: a thread already waiting keeps its interval
                try:
                    start, released = await asyncio.to_thread(hold_the_gil_until_stopped, log_fd, log, 0.5, 20.0)
                finally:
                    sys.setswitchinterval(interval)
                driving.cancel()
                for _ in range(50):  # the driver recovers from the frozen seconds (a reconnect at worst)
                    await asyncio.sleep(0.1)
                    if robot.backends.drive.status == "ok":
                        break
                return start, released, robot.diagnostics()["watchdog"], robot.backends.drive.status
            finally:
                await robot.stop()

        start, released, watchdog, status = asyncio.run(main())
    finally:
        board.kill()
        os.set_blocking(log_fd, True)
        log += board.communicate(timeout=10)[0]
    commands = board_commands(bytes(log))
    zero = encode_motor_speeds(0, 0).rstrip(b"\r")
    motors = [(at, c) for at, c in commands if c.startswith(b"m ")]  # odometry reads and the like move nothing
    # While the daemon is frozen only the watchdog can write to the port: the board was driving when the freeze
    # began, got the zero while the daemon's worker held the GIL, and nothing drove from then until it let go.
    # How soon after the freeze the stop comes (and how long the watchdog saw the stall last) is
    # bench/watchdog_bench.py's figure (0.26-0.30 s), not a test's: a loaded machine delays it.
    before = [c for at, c in motors if at <= start]
    assert before and before[-1] != zero
    frozen = [c for at, c in motors if start < at <= released]
    assert zero in frozen, "the board got no stop while the daemon was frozen"
    assert set(frozen[frozen.index(zero) :]) == {zero}
    assert watchdog["stalls"] >= 1 and watchdog["port"] == port and watchdog["zero_errors"] == 0
    assert status == "ok"
