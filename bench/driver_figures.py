"""Figures of the real drivers against the project's device emulators (issue 10's closing note).

1. RPLIDAR A1 at 5.5 Hz with 13 garbage bytes before every 7th turn and a 3 % motor wobble, 10 s in lockstep
   virtual time through the driver's decode path: scan rate, lost turns, skipped bytes, null beams (and the empty
   beams nearest-angle binning alone leaves, as the driver published before hole filling).
2. Drive-zeroed time in 10 s of teleop on that healthy lidar: the motion gate measuring staleness from a scan's
   arrival and the lidar's own turn. With ``--hil`` also the whole daemon (config/hil.toml, real time, all drivers on pty emulators).
3. GRBL alarm causes shown for ALARM:1 (hard limit), ALARM:6 (homing reset) and ALARM:9 (limit switch not found),
   1.5 s after the alarm (beyond the status timeout), and whether the device task survived.
4. ros_arduino_bridge: time from the board going silent to the drive's fault (drive, bumper and battery polling
   the same board), and repeated motor commands in 6 s of a 50 Hz control loop (real time, pty).

Usage: .venv/bin/python bench/driver_figures.py [--hil]
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import logging
import sys
from itertools import pairwise
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mobika_server.clock import Clock
from mobika_server.config import PACKAGE_ROOT, load_config
from mobika_server.control.motion_gate import GateInputs, GateLimits, MotionGate
from mobika_server.hardware.axis.emulator import GrblEmulator
from mobika_server.hardware.axis.grbl import GrblAxis
from mobika_server.hardware.lidar import RplidarConfig, RplidarDevice
from mobika_server.hardware.lidar.lockstep import LockstepLidar, ManualClock
from mobika_server.hardware.lidar.rplidar_emulator import RplidarEmulator
from mobika_server.hardware.lidar.scan_builder import bin_index, rep103_angles
from mobika_server.hardware.sim_physics import SimPhysics
from mobika_server.messages import Twist
from mobika_server.sim.simulator import Simulator

WAIT = 10.0  # [s] bound on every wait for a device condition
TELEOP_S = 10.0  # [s]
CONTROL_PERIOD = 0.05  # [s] the daemon's 20 Hz control loop


def a1_rig(sim: Simulator, rpm: float = 330.0) -> tuple[LockstepLidar, list]:
    clock = ManualClock()
    emu = RplidarEmulator(sim, clock, rpm=rpm, rpm_wobble=0.03, garbage_every=7, garbage_bytes=13)
    dev = RplidarDevice(lambda topic, msg: None, RplidarConfig(port=emu.port), sim.cfg.lidar.mount.pose(), clock)
    revs: list = []
    feed = dev.assembler.feed

    def capture(*args, **kw):
        out = feed(*args, **kw)
        revs.extend(out)
        return out

    dev.assembler.feed = capture
    return LockstepLidar(emu, dev, clock), revs


def lidar_figures(sim: Simulator) -> None:
    print("1. RPLIDAR A1 (2000 samples/s), rpm +-3 %, 13 garbage bytes before every 7th turn, 10 s (lockstep):")
    for rpm in (330.0, 420.0):
        rig, revs = a1_rig(sim, rpm)
        try:
            rig.run(10.0)
        finally:
            rig.emu.close()
        empty = [1.0 - len(np.unique(bin_index(rep103_angles(r.angles_cw_deg), 360))) / 360.0 for r in revs[1:]]
        asm, parser = rig.driver.assembler, rig.driver.parser
        print(f"   {rpm:.0f} rpm: scan rate {rig.scan_rate():.3f} Hz (device {rpm / 60:.3f} Hz), lost turns "
              f"{asm.lost_turns}, missed starts {asm.missed_starts}, skipped {parser.skipped} of "
              f"{rig.emu.garbage_sent} garbage bytes; null beams {100 * rig.null_fraction():.2f} % "
              f"(nearest-angle bins alone: {100 * np.mean(empty):.1f} % empty)")


def gate_zeroed(sim: Simulator, stale_after: float) -> float:
    rig, _ = a1_rig(sim)
    gate = MotionGate(GateLimits(0.5, 1.5, 0.6, 2.5, deadman=0.5, lidar_stale=stale_after))
    zeroed = [0]

    def control(t: float) -> None:
        if round(t / CONTROL_PERIOD, 6) % 1:
            return
        gate.teleop(0.3, 0.0, t)
        if not rig.scans:
            return
        arrived, scan = rig.scans[-1]
        if gate.update(t, GateInputs(False, arrived, t, scan.scan_time)) == Twist() and t > 1.0:
            zeroed[0] += 1

    try:
        rig.run(1.0 + TELEOP_S, control)
    finally:
        rig.emu.close()
    return zeroed[0] * CONTROL_PERIOD


def gate_figures(sim: Simulator) -> None:
    print(f"2. Drive-zeroed time in {TELEOP_S:.0f} s of teleop on that A1 (lockstep, 20 Hz control):")
    for stale in (0.5, 0.6):
        print(f"   stale_after {stale} s: {gate_zeroed(sim, stale):.2f} s zeroed")


async def hil_zeroed() -> tuple[float, int, dict]:
    """The daemon on config/hil.toml with garbage bursts on the emulated A1: zeroed control periods in teleop."""
    import tempfile

    from mobika_server.runtime import Robot

    with tempfile.TemporaryDirectory() as tmp:
        text = (PACKAGE_ROOT / "config" / "hil.toml").read_text()
        text = text.replace('data_dir = "../var/hil"', f'data_dir = "{tmp}"').replace("generate = true", "generate = false")
        text = text.replace('"worlds/', f'"{PACKAGE_ROOT}/config/worlds/')
        path = Path(tmp) / "hil.toml"
        path.write_text(text)
        robot = Robot(load_config(path), environ={"MOBIKA_TOKEN_OPERATOR": "figures-operator-token"})
        await robot.start()
        try:
            emu = robot.backends.emulators.items["rplidar"]
            emu.garbage_every = 7
            loop = asyncio.get_running_loop()
            async with asyncio.timeout(WAIT):
                while robot.hub.latest("scan") is None or robot.hub.latest("odom") is None:
                    await asyncio.sleep(0.05)
            for _ in range(10):  # past the acceleration ramp
                robot.teleop(0.05, 0.3)
                await asyncio.sleep(CONTROL_PERIOD)
            zeroed, modes, end = 0, {}, loop.time() + TELEOP_S
            while loop.time() < end:
                robot.teleop(0.05, 0.3)  # turning on the spot-ish: stays clear of the walls
                await asyncio.sleep(CONTROL_PERIOD)
                if robot.command == Twist():
                    zeroed += 1
                    modes[robot.gate.mode] = modes.get(robot.gate.mode, 0) + 1
            health = robot.backends.lidar.health()
            return zeroed * CONTROL_PERIOD, health["lost_turns"], modes
        finally:
            await robot.stop()


async def alarm_cause(code: int) -> tuple[str | None, bool, str]:
    cfg = load_config()
    sim = Simulator.from_config(cfg)
    clock = Clock()
    kw = {"homing_fail": 9} if code == 9 else {}
    emu = GrblEmulator(sim, clock, z_at_min=-850.0, **kw)
    axis = GrblAxis(lambda t, m: None, cfg.grbl.model_copy(update={"port": emu.port, "z_at_min": -850.0}),
                    cfg.axis.min_height, cfg.axis.max_height, clock)
    background = [asyncio.create_task(emu.run()), asyncio.create_task(SimPhysics(sim, clock, 0.01).run())]
    task = asyncio.create_task(axis.run())
    try:
        async with asyncio.timeout(WAIT):
            while not axis.connected:
                await asyncio.sleep(0.01)
            if code == 1:
                await axis.home(wait=True)
                await axis.move_to(0.6)
                await asyncio.sleep(0.2)
                emu.hard_limit()
            elif code == 6:
                sim._axis.height = 0.8
                await axis.home()
                while not emu.homing:
                    await asyncio.sleep(0.01)
                await asyncio.sleep(0.1)
                await axis.halt()
            else:
                await axis.home()
            while axis.fault is None or f"ALARM:{code}" not in axis.fault:
                await asyncio.sleep(0.01)
        await asyncio.sleep(1.5)  # beyond the 1.5 s status timeout
        return axis.fault, not task.done(), axis.status
    finally:
        for t in (task, *background):
            t.cancel()
        with contextlib.suppress(Exception):
            await asyncio.gather(task, *background, return_exceptions=True)
        await axis.close()
        emu.close()


async def arduino_figures() -> tuple[float, int, int]:
    from mobika_server.hardware.base.arduino import build_arduino
    from mobika_server.hardware.base.config import ArduinoConfig
    from mobika_server.hardware.base.emulator import ArduinoEmulator

    cfg = load_config()
    sim = Simulator.from_config(cfg)
    clock = Clock()
    emu = ArduinoEmulator(sim, clock, boot_delay=0.02)
    topics: dict[str, object] = {}
    dev = build_arduino(ArduinoConfig(port=emu.port, reset_wait=0.05), topics.__setitem__, clock,
                        cfg.robot.wheel_radius, cfg.robot.wheel_base, 21.0, 29.4)
    background = [asyncio.create_task(emu.run()), asyncio.create_task(SimPhysics(sim, clock, 0.01).run())]
    tasks = {n: asyncio.create_task(getattr(dev, n).run()) for n in ("drive", "bumper", "battery")}
    loop = asyncio.get_running_loop()
    try:
        async with asyncio.timeout(WAIT):
            while "odom" not in topics:
                await asyncio.sleep(0.01)
        for i in range(300):  # 6 s of a 50 Hz control loop changing its command every other period
            await dev.drive.set_velocity(0.05 * ((i // 2) % 4), 0.0)
            await asyncio.sleep(0.02)
        sent = [(t, c) for t, c in emu.received if c.startswith(b"m")]
        repeats = sum(1 for (ta, a), (tb, b) in pairwise(sent) if a == b and tb - ta < 0.2)
        if tasks["drive"].done():
            raise RuntimeError(f"the drive stopped: {tasks['drive'].exception()!r}")
        t0 = loop.time()
        emu.set_silent(True)
        await asyncio.wait({tasks["drive"]}, timeout=WAIT)
        return loop.time() - t0, repeats, len(sent)
    finally:
        for t in (*tasks.values(), *background):
            t.cancel()
        await asyncio.gather(*tasks.values(), *background, return_exceptions=True)
        for d in (dev.drive, dev.bumper, dev.battery):
            await d.close()
        emu.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hil", action="store_true", help=f"also {TELEOP_S:.0f} s of teleop on the whole HIL daemon")
    args = ap.parse_args()
    logging.basicConfig(level=logging.ERROR)
    cfg = load_config()
    quiet = cfg.sim.model_copy(update={"lidar_range_noise": 0.0, "lidar_dropout": 0.0})
    sim = Simulator.from_config(cfg.model_copy(update={"sim": quiet}))
    lidar_figures(sim)
    gate_figures(sim)
    if args.hil:
        zeroed, lost, modes = asyncio.run(hil_zeroed())
        print(f"   whole HIL daemon, real time, garbage bursts on: {zeroed:.2f} s zeroed {modes or ''}, "
              f"lost turns {lost}")
    print("3. GRBL alarm causes (1.5 s after the alarm):")
    for code in (1, 6, 9):
        fault, alive, status = asyncio.run(alarm_cause(code))
        print(f"   ALARM:{code}: fault {fault!r}; device task {'running' if alive else 'ended'}, status {status!r}")
    hang, repeats, sent = asyncio.run(arduino_figures())
    print(f"4. ros_arduino_bridge: hung board detected by the drive after {hang:.3f} s (hang_timeout 0.2 s); "
          f"{repeats} of {sent} motor commands sent twice")


if __name__ == "__main__":
    main()
