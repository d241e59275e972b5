"""Localization through the API: quality in status, kidnap → lost → relocalized by itself or by POST
/localization/pose, and a map that does not fit the robot's surroundings said so in status and diagnostics."""

from pathlib import Path

from apiharness import Harness, run_app
from conftest import WORLDS, write_sim_config

from mobika_server.config import Config, load_config
from mobika_server.messages import Pose2D

NO_RELOCALIZATION = "[localization.relocalization]\nenabled = false\n"


def test_kidnap_is_reported_lost_and_a_set_pose_recovers(tmp_path: Path) -> None:
    cfg = load_config(write_sim_config(tmp_path, NO_RELOCALIZATION))

    async def scenario(h: Harness) -> tuple:
        await h.sleep(2.0)
        before = (await h.status())["localization"]
        sim = h.robot.backends.simulator
        start = sim.truth()
        sim.set_truth(Pose2D(start.x + 3.0, start.y, start.theta))
        await h.sleep(3.0)
        lost = (await h.status())["localization"]
        bad = await h.post("/api/v1/localization/pose", {"x": 99.0, "y": 0.0, "theta": 0.0})
        fix = await h.post("/api/v1/localization/pose", {"x": start.x + 3.0, "y": start.y, "theta": start.theta})
        await h.sleep(2.0)
        after = await h.status()
        return before, lost, bad, fix, after

    before, lost, bad, fix, after = run_app(cfg, scenario)
    assert before["quality"] == "ok"
    assert lost["quality"] == "lost"
    assert bad.status_code == 422 and "outside the map" in bad.json()["error"]["message"]
    assert fix.status_code == 200
    assert after["localization"]["quality"] == "ok"


def test_a_kidnapped_robot_relocalizes_by_itself_and_says_so(sim_config: Config) -> None:
    async def scenario(h: Harness) -> tuple:
        await h.sleep(2.0)
        sim = h.robot.backends.simulator
        sim.set_truth(Pose2D(7.0, 2.5, 2.0))  # carried into the lounge, unannounced
        seen = []
        for _ in range(100):
            await h.sleep(0.1)
            seen.append((await h.status())["localization"]["quality"])
            if seen[-1] == "ok" and "lost" in seen:
                break
        diag = (await h.get("/api/v1/diagnostics")).json()["localization"]
        return seen, await h.status(), diag

    seen, status, diag = run_app(sim_config, scenario)
    assert "lost" in seen and seen[-1] == "ok"
    assert abs(status["pose"]["x"] - 7.0) < 0.1 and abs(status["pose"]["y"] - 2.5) < 0.1
    reloc = diag["relocalization"]
    assert reloc["relocalized"] == 1 and reloc["message"].startswith("relocalized at (7.0")


def test_a_map_that_does_not_fit_is_reported_within_seconds(tmp_path: Path) -> None:
    path = write_sim_config(tmp_path)
    path.write_text(path.read_text().replace(str(WORLDS / "care_home.yaml"), str(WORLDS / "lab.yaml")))
    cfg = load_config(path)

    async def scenario(h: Harness) -> tuple:
        for _ in range(50):
            await h.sleep(0.1)
            loc = (await h.status())["localization"]
            if loc["message"] and "does not fit the map here" in loc["message"]:
                break
        return h.robot.now(), loc, (await h.get("/api/v1/diagnostics")).json()["localization"]

    t, loc, diag = run_app(cfg, scenario)
    assert loc["quality"] == "lost" and "the scan does not fit the map here" in loc["message"], diag
    assert t <= 5.0
    assert diag["relocalization"]["fits_map"] is False and "does not fit" in diag["relocalization"]["message"]
