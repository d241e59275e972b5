"""The GRBL tablet-axis driver against the GRBL emulator on a real pty (short real timeouts)."""

from __future__ import annotations

import asyncio
import contextlib
import os
import termios
from collections.abc import AsyncIterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from conftest import write_sim_config
from ptyclient import exchange, open_at

from mobika_server.clock import Clock
from mobika_server.config import AxisConfig, load_config
from mobika_server.errors import DeviceError
from mobika_server.hardware.axis.config import GrblConfig
from mobika_server.hardware.axis.emulator import GrblEmulator
from mobika_server.hardware.axis.grbl import AxisRefused, GrblAxis
from mobika_server.hardware.sim_physics import SimPhysics
from mobika_server.messages import AxisState
from mobika_server.sim.simulator import Simulator

Z_AT_MIN = -850.0  # [mm] stock GRBL homed to Z min: machine space is negative
AXIS = '[axis]\nspeed = 1.0\npresets = { lying = 0.1, sitting = 0.2, standing = 0.4 }\n'


@dataclass
class Rig:
    sim: Simulator
    emu: GrblEmulator
    axis: GrblAxis
    cfg: AxisConfig
    states: list[AxisState] = field(default_factory=list)
    task: asyncio.Task[None] | None = None

    def start(self) -> None:
        self.task = asyncio.create_task(self.axis.run())

    async def until(self, cond, timeout: float = 3.0) -> None:
        for _ in range(int(timeout / 0.01)):
            if cond():
                return
            await asyncio.sleep(0.01)
        raise AssertionError(f"condition not met in time; last state {self.axis.state()}")

    async def homed(self) -> None:
        await self.until(lambda: self.axis.connected)
        await self.axis.home()
        await self.until(lambda: self.axis.homed and not self.axis.state().moving)

    def lines(self) -> list[bytes]:
        return [line for _, line in self.emu.received]


@contextlib.asynccontextmanager
async def rig(tmp_path: Path, grbl: dict | None = None, **emu_kw: Any) -> AsyncIterator[Rig]:
    cfg = load_config(write_sim_config(tmp_path, extra=AXIS))
    sim = Simulator.from_config(cfg)
    clock = Clock()
    emu = GrblEmulator(sim, clock, z_at_min=Z_AT_MIN, **emu_kw)
    fast = {"banner_timeout": 0.2, "reply_timeout": 0.3, "status_timeout": 0.5, **(grbl or {})}
    gcfg = GrblConfig(port=emu.port, z_at_min=Z_AT_MIN, **fast)
    r = Rig(sim, emu, None, cfg.axis)  # type: ignore[arg-type]
    r.axis = GrblAxis(lambda t, m: r.states.append(m), gcfg, cfg.axis.min_height, cfg.axis.max_height, clock)
    background = [asyncio.create_task(emu.run()), asyncio.create_task(SimPhysics(sim, clock, 0.01).run())]
    try:
        yield r
    finally:
        for t in [r.task, *background]:
            if t is not None:
                t.cancel()
        await asyncio.gather(*[t for t in (r.task, *background) if t is not None], return_exceptions=True)
        await r.axis.close()
        emu.close()


def test_home_then_move_to_a_preset_in_metres(tmp_path: Path) -> None:
    async def main() -> None:
        async with rig(tmp_path) as r:
            await r.axis.home()  # requested before the port is open: sent once connected
            r.start()
            await r.until(lambda: r.axis.homed)
            assert b"$H" in r.lines() and r.axis.fault is None
            await r.until(lambda: not r.axis.state().moving)
            state = r.axis.state()
            assert state.height == pytest.approx(r.cfg.min_height) and state.lower_limit and not state.upper_limit
            await r.axis.move_to(r.cfg.presets.standing)
            assert r.lines()[-1] == b"$J=G53 G90 G21 Z-450.000 F4800"
            assert r.axis.state().moving and r.axis.state().target == pytest.approx(0.4)
            await r.until(lambda: not r.axis.state().moving)
            assert r.axis.height == pytest.approx(0.4, abs=1e-3) and r.sim.axis_state().height == pytest.approx(0.4)
            assert r.states[-1].height == pytest.approx(0.4, abs=1e-3) and r.states[-1].homed
            assert r.axis.health()["grbl_state"] == "Idle"
            await r.axis.move_to(5.0)  # clamped to the travel
            assert r.lines()[-1] == b"$J=G53 G90 G21 Z0.000 F4800"
            await r.until(lambda: r.axis.state().upper_limit)

    asyncio.run(main())


def test_moving_before_homing_is_a_fault_not_a_motion(tmp_path: Path) -> None:
    async def main() -> None:
        async with rig(tmp_path) as r:
            r.start()
            await r.until(lambda: r.axis.connected and r.axis.grbl_state is not None)
            assert r.axis.grbl_state.state == "Alarm"  # GRBL's homing lock after power-up
            assert r.axis.state().height is None and r.states[-1].height is None  # unknown, not made up
            with pytest.raises(AxisRefused, match="not homed"):
                await r.axis.move_to(0.3)
            assert r.axis.fault == "not homed" and r.states[-1].fault == "not homed"
            assert not any(line.startswith(b"$J") for line in r.lines())
            assert b"$X" not in r.lines()  # never unlocked without homing

    asyncio.run(main())


def test_halt_cancels_a_jog_where_it_is(tmp_path: Path) -> None:
    async def main() -> None:
        async with rig(tmp_path) as r:
            r.start()
            await r.homed()
            await r.axis.move_to(0.8)
            await r.until(lambda: r.sim.axis_state().height > 0.2)
            await r.axis.halt()
            await r.until(lambda: not r.axis.state().moving)
            h = r.sim.axis_state().height
            assert 0.2 < h < 0.8 and not r.sim.axis_state().moving
            assert r.axis.homed and r.axis.fault is None and r.axis.state().target is None
            await r.axis.move_to(0.1)  # still usable
            await r.until(lambda: abs(r.sim.axis_state().height - 0.1) < 1e-6)

    asyncio.run(main())


def test_retargeting_a_moving_axis(tmp_path: Path) -> None:
    async def main() -> None:
        async with rig(tmp_path) as r:
            r.start()
            await r.homed()
            await r.axis.move_to(0.8)
            await r.until(lambda: r.sim.axis_state().height > 0.1)
            await r.axis.move_to(0.05)  # cancels the first jog, then jogs back down
            await r.until(lambda: not r.axis.state().moving)
            assert r.axis.height == pytest.approx(0.05, abs=1e-3)

    asyncio.run(main())


def test_errors_and_alarms_are_reported_without_crashing(tmp_path: Path) -> None:
    async def main() -> None:
        async with rig(tmp_path) as r:
            r.start()
            await r.homed()
            r.emu.inject(b"ALARM:1\r\n[MSG:Reset to continue]\r\n")
            await r.until(lambda: r.axis.fault is not None)
            assert r.axis.fault.startswith("ALARM:1") and not r.axis.homed
            assert r.states[-1].fault == r.axis.fault and r.axis.error == r.axis.fault
            assert r.axis.status == "alarm" and not r.task.done()
            r.emu.inject(b"error:20\r\n")
            await r.until(lambda: "error:20" in (r.axis.fault or ""))
            await r.axis.home(wait=True)  # a critical alarm: soft reset first, then $H
            assert r.axis.homed and r.axis.fault is None and r.axis.status == "ok"
            assert not r.task.done()

    asyncio.run(main())


def test_homing_refused_by_the_controller(tmp_path: Path) -> None:
    async def main() -> None:
        async with rig(tmp_path, homing_enabled=False) as r:
            r.start()
            await r.until(lambda: r.axis.connected)
            with pytest.raises(DeviceError, match="error:5"):
                await r.axis.home(wait=True)
            assert "homing is not enabled" in r.axis.fault and not r.task.done()

    asyncio.run(main())


def test_halt_during_homing_is_a_homing_alarm(tmp_path: Path) -> None:
    async def main() -> None:
        async with rig(tmp_path) as r:
            r.sim._axis.height = 0.8  # high up, so homing takes a while
            r.start()
            await r.until(lambda: r.axis.connected)
            await r.axis.home()
            await r.until(lambda: r.emu.homing and r.sim.axis_state().moving)
            await r.axis.halt()
            await r.until(lambda: r.axis.fault is not None and "ALARM:6" in r.axis.fault)
            assert not r.axis.homed and not r.sim.axis_state().moving
            assert "interrupted" in r.axis.fault

    asyncio.run(main())


def test_vanishing_port_raises_and_reconnects_unhomed(tmp_path: Path) -> None:
    async def main() -> None:
        async with rig(tmp_path) as r:
            r.start()
            await r.homed()
            r.emu.vanish()
            with pytest.raises(DeviceError):
                await asyncio.wait_for(r.task, 1.0)
            assert not r.axis.connected and not r.axis.homed and r.states[-1].fault is not None
            with pytest.raises(DeviceError):
                await r.axis.move_to(0.3)
            r.emu.reappear()
            r.start()
            await r.until(lambda: r.axis.connected and r.axis.status == "ok")
            assert not r.axis.homed  # the board restarted: the position is unknown
            await r.homed()

    asyncio.run(main())


def test_silent_controller_is_a_lost_link(tmp_path: Path) -> None:
    async def main() -> None:
        async with rig(tmp_path) as r:
            r.start()
            await r.until(lambda: r.axis.connected and r.axis.grbl_state is not None)
            r.emu.set_silent(True)
            with pytest.raises(DeviceError, match="no status report"):
                await asyncio.wait_for(r.task, 2.0)

    asyncio.run(main())




def test_a_hard_limit_keeps_its_cause_while_grbl_is_silent_and_homing_recovers(tmp_path: Path) -> None:
    async def main() -> None:
        async with rig(tmp_path) as r:
            r.start()
            await r.homed()
            await r.axis.move_to(0.4)
            r.emu.hard_limit()
            await r.until(lambda: r.axis.fault is not None)
            await asyncio.sleep(1.5)  # three status timeouts of GRBL's critical-event silence
            assert r.axis.fault.startswith("ALARM:1 (hard limit") and r.axis.status == "alarm"
            assert not r.task.done() and r.axis.health()["awaiting_reset"]  # not "no status report", no restart
            assert r.axis.state().height is None
            with pytest.raises(AxisRefused, match="ALARM:1"):
                await r.axis.move_to(0.2)
            await r.axis.home(wait=True)  # soft reset, then $H
            assert r.axis.homed and r.axis.fault is None and not r.task.done()

    asyncio.run(main())


@pytest.mark.parametrize("code", [8, 9])
def test_a_failed_homing_cycle_keeps_its_alarm_not_a_reset_unexpectedly(tmp_path: Path, code: int) -> None:
    async def main() -> None:
        async with rig(tmp_path, homing_fail=code) as r:
            r.start()
            await r.until(lambda: r.axis.connected)
            with pytest.raises(DeviceError, match=f"ALARM:{code}"):
                await r.axis.home(wait=True)
            await asyncio.sleep(0.3)  # GRBL's welcome after its own reset has arrived
            assert r.axis.fault.startswith(f"ALARM:{code} (homing failed") and "unexpectedly" not in r.axis.fault
            assert not r.task.done() and r.axis.state().height is None

    asyncio.run(main())


def test_homing_timeout_comes_from_the_boards_settings_and_does_not_restart_the_device(tmp_path: Path) -> None:
    async def main() -> tuple[float, float, str]:
        async with rig(tmp_path, seek_rate=500.0) as r:
            r.start()
            await r.until(lambda: r.axis.connected and 132 in r.axis.settings)
            derived = r.axis.homing_timeout
        async with rig(tmp_path, grbl={"homing_timeout": 1.1}) as r:
            r.sim._axis.height = 0.85
            r.sim._axis.cfg = r.sim._axis.cfg.model_copy(update={"speed": 0.2})  # 4.25 s down to the switch
            r.start()
            await r.until(lambda: r.axis.connected)
            await r.axis.home()
            await r.until(lambda: r.axis.fault is not None and "ALARM:6" in r.axis.fault, 5.0)
            await asyncio.sleep(0.8)  # more than the status timeout after the abort
            assert not r.task.done() and r.axis.status == "alarm"
            return derived, r.axis.homing_timeout, r.axis.fault

    derived, configured, fault = asyncio.run(main())
    assert derived == pytest.approx(1.25 * (1.5 * 850 / 500 * 60 + 2 * 5 * 1 / 25 * 60 + 1 / 500 * 60))
    assert configured == 1.1 and fault.startswith("homing did not finish within 1.1 s: ALARM:6")


def test_a_move_grbl_refuses_raises_its_reason(tmp_path: Path) -> None:
    async def main() -> None:
        async with rig(tmp_path) as r:
            r.start()
            await r.homed()
            r.emu.axis = r.emu.axis.model_copy(update={"max_height": 0.3})  # the board's travel is shorter
            with pytest.raises(AxisRefused, match=r"error:15 \(jog target exceeds machine travel\)"):
                await r.axis.move_to(0.35)
            assert r.axis.homed and not r.task.done()

    asyncio.run(main())


def test_emulator_speaks_grbl_byte_for_byte(tmp_path: Path) -> None:
    async def main() -> None:
        async with rig(tmp_path) as r:
            fd = open_at(r.emu.port, termios.B115200)
            await asyncio.sleep(0.05)
            with contextlib.suppress(BlockingIOError):
                os.read(fd, 4096)  # the welcome of the power-up
            try:
                welcome = b"\r\nGrbl 1.1h ['$' for help]\r\n[MSG:'$H'|'$X' to unlock]\r\n"
                assert await exchange(fd, b"\x18", 3) == welcome
                status = b"<Alarm|MPos:0.000,0.000,-650.000|FS:0,0|WCO:0.000,0.000,0.000>\r\n"
                assert await exchange(fd, b"?") == status
                assert await exchange(fd, b"$J=G91 G21 Z1 F100\n") == b"error:8\r\n"  # jogging needs Idle
                assert await exchange(fd, b"G1 Z1 F100\n") == b"error:9\r\n"  # G-code locked in alarm
                assert await exchange(fd, b"\n") == b"ok\r\n"
                assert await exchange(fd, b"$X\n", 2) == b"[MSG:Caution: Unlocked]\r\nok\r\n"
                assert await exchange(fd, b"$J=G53 Z100 F100\n") == b"error:15\r\n"  # beyond the travel
                assert await exchange(fd, b"$J=G53 Z-600\n") == b"error:22\r\n"  # no feed rate
                assert await exchange(fd, b"$J=G53 M3 Z-600 F100\n") == b"error:16\r\n"
                assert await exchange(fd, b"$Q\n") == b"error:3\r\n"
                assert await exchange(fd, b"$H\n") == b"ok\r\n"  # only once the carriage reached the switch
                assert r.sim.axis_state().homed
                assert await exchange(fd, b"?") == b"<Idle|MPos:0.000,0.000,-850.000|FS:0,0|Pn:Z>\r\n"
            finally:
                os.close(fd)

    asyncio.run(main())
