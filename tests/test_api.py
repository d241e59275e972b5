"""API v1 against the real app and simulator in virtual time: status, teleop, e-stop, axis, map, auth."""

import math

import pytest
from apiharness import Harness, run_app
from conftest import TOKENS

from mobika_server.config import Config


def test_status_has_the_documented_shape(sim_config: Config) -> None:
    async def scenario(h: Harness) -> dict:
        await h.sleep(0.5)
        return await h.status()

    s = run_app(sim_config, scenario)
    assert set(s["pose"]) == {"x", "y", "theta"}
    assert set(s["velocity"]) == {"linear", "angular"}
    assert 0.0 < s["battery"]["percentage"] <= 1.0 and s["battery"]["voltage"] > 20.0
    assert s["axis"]["homed"] is True or s["axis"]["moving"] is True
    assert s["bumper"] is False and s["estop"] is False and s["mode"] == "idle"
    assert s["simulated"] is True
    assert s["map"] == {"name": "care_home", "level": "L1"}  # [map] name defaults to the file's, level to L1


def test_the_status_time_is_the_robot_clock_the_reminders_run_on(sim_config: Config) -> None:
    epoch = 1792907990.0  # 2026-10-25T05:59:50Z

    async def scenario(h: Harness) -> str:
        await h.sleep(3.0)
        return (await h.status())["time"]

    assert run_app(sim_config, scenario, epoch=epoch).startswith("2026-10-25T05:59:5")


def test_teleop_moves_the_robot_and_the_deadman_stops_it(sim_config: Config) -> None:
    async def scenario(h: Harness) -> tuple:
        await h.sleep(0.5)
        before = (await h.status())["pose"]
        truth0 = h.robot.sim_truth()["robot"]
        await h.drive(0.3, 0.0, 2.0, role="tablet")
        moving = await h.status()
        await h.sleep(0.6)
        stopped = await h.status()
        await h.sleep(1.0)
        truth1 = h.robot.sim_truth()["robot"]
        await h.sleep(1.0)
        truth2 = h.robot.sim_truth()["robot"]
        return before, truth0, moving, stopped, truth1, truth2

    before, truth0, moving, stopped, truth1, truth2 = run_app(sim_config, scenario)
    travelled = math.hypot(truth1["x"] - truth0["x"], truth1["y"] - truth0["y"])
    assert 0.4 < travelled < 0.75
    after = stopped["pose"]
    estimated = math.hypot(after["x"] - before["x"], after["y"] - before["y"])
    assert estimated == pytest.approx(travelled, abs=0.05)
    assert moving["mode"] == "teleop" and moving["command"]["linear"] == pytest.approx(0.3)
    assert stopped["mode"] == "idle" and stopped["command"] == {"linear": 0.0, "angular": 0.0}
    assert math.hypot(truth2["x"] - truth1["x"], truth2["y"] - truth1["y"]) < 1e-6


def test_estop_latches_blocks_teleop_and_release_allows_motion(sim_config: Config) -> None:
    async def scenario(h: Harness) -> tuple:
        await h.sleep(0.5)
        r = await h.post("/api/v1/stop", {"reason": "resident fell"})
        assert r.status_code == 200 and r.json()["estop"] is True
        t0 = h.robot.sim_truth()["robot"]
        await h.drive(0.3, 0.0, 1.0)
        latched = await h.status()
        t1 = h.robot.sim_truth()["robot"]
        r = await h.post("/api/v1/stop/release")
        assert r.status_code == 200
        await h.drive(0.3, 0.0, 1.0)
        t2 = h.robot.sim_truth()["robot"]
        return latched, t0, t1, t2

    latched, t0, t1, t2 = run_app(sim_config, scenario)
    assert latched["estop"] is True and latched["estop_reason"] == "resident fell" and latched["mode"] == "estop"
    assert (t0["x"], t0["y"]) == (t1["x"], t1["y"])
    assert math.hypot(t2["x"] - t1["x"], t2["y"] - t1["y"]) > 0.1


def test_axis_moves_to_presets_and_heights_at_finite_speed(sim_config: Config) -> None:
    async def scenario(h: Harness) -> tuple:
        await h.sleep(15.0)
        r = await h.put("/api/v1/axis", {"preset": "standing"}, role="tablet")
        assert r.status_code == 200, r.text
        await h.sleep(1.0)
        mid = (await h.status())["axis"]
        await h.sleep(15.0)
        top = (await h.status())["axis"]
        r = await h.put("/api/v1/axis", {"height": 0.3})
        await h.sleep(15.0)
        low = (await h.status())["axis"]
        return mid, top, low

    mid, top, low = run_app(sim_config, scenario)
    assert mid["moving"] is True and 0.0 < mid["height"] < 0.8
    assert top["height"] == pytest.approx(0.80, abs=0.005) and top["moving"] is False
    assert low["height"] == pytest.approx(0.30, abs=0.005)


def test_roles_and_tokens(sim_config: Config) -> None:
    async def scenario(h: Harness) -> dict:
        c = h.client
        out = {
            "none": (await c.get("/api/v1/status")).status_code,
            "bad": (await c.get("/api/v1/status", headers={"Authorization": "Bearer nope"})).status_code,
            "app_status": (await h.get("/api/v1/status", role="app")).status_code,
            "detector_status": (await h.get("/api/v1/status", role="detector")).status_code,
            "detector_teleop": (await h.post("/api/v1/teleop", {"linear": 0.1, "angular": 0}, role="detector")),
            "app_stop": (await h.post("/api/v1/stop", role="app")).status_code,
            "tablet_diag": (await h.get("/api/v1/diagnostics", role="tablet")).status_code,
            "whoami": (await h.get("/api/v1/auth/whoami", role="tablet")).json(),
            "truth_tablet": (await h.get("/api/v1/sim/truth", role="tablet")).status_code,
        }
        out["estop_after"] = (await h.status())["estop"]
        return out

    out = run_app(sim_config, scenario)
    assert out["none"] == 401 and out["bad"] == 401
    assert out["app_status"] == 200 and out["detector_status"] == 403
    assert out["detector_teleop"].status_code == 403
    assert out["detector_teleop"].json()["error"]["code"] == "forbidden"
    assert out["app_stop"] == 403 and out["tablet_diag"] == 403 and out["truth_tablet"] == 403
    assert out["whoami"] == {"role": "tablet", "session": False}  # a role token, not a staff login
    assert out["estop_after"] is False


def test_map_metadata_png_diagnostics_and_truth(sim_config: Config) -> None:
    async def scenario(h: Harness) -> tuple:
        await h.sleep(1.0)
        return (
            (await h.get("/api/v1/map")).json(),
            await h.get("/api/v1/map.png"),
            (await h.get("/api/v1/diagnostics")).json(),
            (await h.get("/api/v1/sim/truth")).json(),
        )

    meta, png, diag, truth = run_app(sim_config, scenario)
    assert meta["resolution"] == pytest.approx(0.05) and meta["width"] > 200 and meta["height"] > 150
    assert png.headers["content-type"] == "image/png" and png.content[:8] == b"\x89PNG\r\n\x1a\n"
    assert {"control", "sim.physics", "device.lidar", "device.drive", "loop_lag"} <= set(diag["tasks"])
    assert all(t["state"] == "running" for t in diag["tasks"].values())
    assert diag["loop_lag"]["samples"] > 0 and diag["topics"]["scan"] >= 9
    assert set(truth) >= {"robot", "persons", "objects"} and truth["objects"]


def test_ws_ticket_is_issued_to_any_role(sim_config: Config) -> None:
    async def scenario(h: Harness) -> dict:
        return (await h.post("/api/v1/auth/ws-ticket", role="app")).json()

    out = run_app(sim_config, scenario)
    assert out["role"] == "app" and len(out["ticket"]) > 20 and out["expires_in"] == 30.0
    assert TOKENS["app"] not in out["ticket"]


def test_estop_during_homing_then_release_homes_again(sim_config: Config) -> None:
    async def scenario(h: Harness) -> tuple:
        await h.sleep(0.3)
        await h.post("/api/v1/stop")
        await h.sleep(0.5)
        interrupted = (await h.status())["axis"]
        refused = await h.put("/api/v1/axis", {"preset": "sitting"})
        await h.post("/api/v1/stop/release")
        await h.sleep(15.0)
        rehomed = (await h.status())["axis"]
        moved = await h.put("/api/v1/axis", {"preset": "sitting"})
        return interrupted, refused, rehomed, moved

    interrupted, refused, rehomed, moved = run_app(sim_config, scenario)
    assert interrupted["homed"] is False and interrupted["moving"] is False
    assert refused.status_code == 409 and "e-stop" in refused.json()["error"]["message"]
    assert rehomed["homed"] is True and rehomed["lower_limit"] is True
    assert moved.status_code == 200


def test_after_a_bump_teleop_answers_what_it_will_not_do_and_what_is_allowed(sim_config: Config) -> None:
    async def scenario(h: Harness) -> tuple:
        await h.sleep(0.5)
        await h.drive(0.0, 0.8, 1.96)  # on the spot to face the corridor's north wall (π/2)
        answers = []
        for _ in range(100):  # forward into the wall, resent every 0.2 s as a client does
            r = await h.post("/api/v1/teleop", {"linear": 0.3, "angular": 0.0})
            answers.append(r.json())
            if not r.json()["accepted"]:
                break
            await h.sleep(0.2)
        turn = (await h.post("/api/v1/teleop", {"linear": 0.0, "angular": 0.5})).json()
        back = (await h.post("/api/v1/teleop", {"linear": -0.1, "angular": 0.0})).json()
        status = await h.status()
        return answers, turn, back, status

    answers, turn, back, status = run_app(sim_config, scenario)
    assert answers[0]["accepted"] is True and answers[0]["reason"] is None
    refused = answers[-1]
    assert refused["accepted"] is False and refused["reason"].startswith("bumper pressed: only backwards, straight")
    assert turn["accepted"] is False and "bumper pressed" in turn["reason"]
    assert back["accepted"] is True and back["reason"] is None
    assert status["mode"] in ("bumper", "teleop")
