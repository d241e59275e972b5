"""The daemon with its real serial drivers against device emulators on pseudo-terminals (config/hil.toml)."""

import asyncio
import math
from pathlib import Path

from conftest import TOKEN_ENV

from mobika_server.config import PACKAGE_ROOT, load_config
from mobika_server.runtime import Robot


def hil_config(tmp_path: Path):
    text = (PACKAGE_ROOT / "config" / "hil.toml").read_text()
    text = text.replace('data_dir = "../var/hil"', f'data_dir = "{tmp_path}"').replace("generate = true", "generate = false")
    text = text.replace('world = "worlds/', f'world = "{PACKAGE_ROOT}/config/worlds/')
    text = text.replace('file = "worlds/', f'file = "{PACKAGE_ROOT}/config/worlds/')
    # the simulated carriage at 0.3 m/s (0.08 shipped): the drivers' moves and homing are under test, not their pace
    text = text.replace('[axis]\nbackend = "grbl"\n', '[axis]\nbackend = "grbl"\nspeed = 0.3\n')
    path = tmp_path / "hil.toml"
    path.write_text(text)
    return load_config(path)


async def wait_for(predicate, timeout: float, step: float = 0.02) -> bool:
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    while loop.time() < end:
        if predicate():
            return True
        await asyncio.sleep(step)
    return predicate()


async def drive(robot: Robot, linear: float, seconds: float) -> None:
    loop = asyncio.get_running_loop()
    end = loop.time() + seconds
    while loop.time() < end:
        robot.teleop(linear, 0.0)
        await asyncio.sleep(0.1)


def test_hil_robot_drives_scans_and_moves_its_tablet_and_survives_the_base_vanishing(tmp_path: Path) -> None:
    cfg = hil_config(tmp_path)

    async def main() -> dict:
        robot = Robot(cfg, environ=TOKEN_ENV)
        await robot.start()
        try:
            sim = robot.backends.simulator
            emu = robot.backends.emulators.items["arduino"]
            out: dict = {}
            out["connected"] = await wait_for(
                lambda: robot.hub.latest("odom") is not None and robot.hub.latest("scan") is not None
                and bool(robot.axis_state() and robot.axis_state().homed), 10.0)
            out["scan_beams"] = len(robot.hub.latest("scan").ranges)
            x0 = sim.truth().x
            await drive(robot, 0.3, 1.5)
            out["moved"] = sim.truth().x - x0
            out["odom_vs_truth"] = abs((robot.pose().x - x0) - (sim.truth().x - x0))
            await robot.set_axis_height(cfg.axis.presets.standing)
            out["axis_up"] = await wait_for(lambda: abs(robot.axis_state().height - cfg.axis.presets.standing) < 0.01, 15.0)
            robot.teleop(0.3, 0.0)
            await asyncio.sleep(0.3)
            emu.vanish()
            out["detected"] = await wait_for(lambda: robot.backends.drive.status == "error", 3.0, 0.005)
            t_detect = robot.now()
            out["zeroed_after_detect"] = await wait_for(lambda: robot.command.linear == 0.0, 0.1, 0.005)
            out["zero_delay"] = robot.now() - t_detect
            out["sim_cmd_zero"] = await wait_for(lambda: abs(sim.truth_twist().linear) < 1e-6, 1.0)
            diag = robot.diagnostics()
            out["diag_error"] = diag["tasks"]["device.drive"]["last_error"]
            emu.reappear()
            out["reconnected"] = await wait_for(lambda: robot.backends.drive.status == "ok", 10.0)
            x1 = sim.truth().x
            await asyncio.sleep(1.0)
            out["idle_after_reconnect"] = abs(sim.truth().x - x1)
            await drive(robot, 0.2, 1.0)
            out["moves_on_request"] = sim.truth().x - x1
            out["restarts"] = robot.diagnostics()["tasks"]["device.drive"]["restarts"]
            return out
        finally:
            await robot.stop()

    out = asyncio.run(main())
    assert out["connected"], out
    assert out["scan_beams"] == 360
    assert 0.2 < out["moved"] < 0.5
    assert out["odom_vs_truth"] < 0.1
    assert out["axis_up"]
    assert out["detected"] and out["zeroed_after_detect"], out
    assert out["sim_cmd_zero"]
    assert "DeviceError" in out["diag_error"]
    assert out["reconnected"] and out["restarts"] >= 1
    assert out["idle_after_reconnect"] < 1e-3
    assert out["moves_on_request"] > 0.05
    assert math.isfinite(out["zero_delay"])


def test_hil_put_axis_answers_409_with_grbls_refusal(tmp_path: Path) -> None:
    import httpx
    from conftest import auth

    from mobika_server.api.app import create_app

    cfg = hil_config(tmp_path)

    async def main() -> tuple[bool, int, dict, int]:
        app = create_app(cfg, robot_factory=lambda c: Robot(c, environ=TOKEN_ENV))
        async with app.router.lifespan_context(app):
            robot: Robot = app.state.robot
            transport = httpx.ASGITransport(app=app)
            async with httpx.AsyncClient(transport=transport, base_url="http://localhost") as client:
                homed = await wait_for(lambda: bool(robot.axis_state() and robot.axis_state().homed), 15.0)
                emu = robot.backends.emulators.items["grbl"]
                emu.axis = emu.axis.model_copy(update={"max_height": 0.5})  # the board's travel ends below 0.8 m
                refused = await client.put("/api/v1/axis", json={"preset": "standing"}, headers=auth("operator"))
                ok = await client.put("/api/v1/axis", json={"height": 0.3}, headers=auth("operator"))
                return homed, refused.status_code, refused.json(), ok.status_code

    homed, code, body, ok = asyncio.run(main())
    assert homed and ok == 200
    assert code == 409 and body["error"]["code"] == "conflict"
    assert "error:15 (jog target exceeds machine travel)" in body["error"]["message"]
