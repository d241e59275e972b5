"""Mapping over the API in virtual time: record a drive, live map, build, activate the new map, keep-out zones."""

from __future__ import annotations

from pathlib import Path

from apiharness import Harness, run_app
from conftest import WORLDS, write_sim_config

from mobika_server.config import load_config
from mobika_server.mapping.costmap_grid import LETHAL
from mobika_server.slam.recording import read_recording

BUILD_TIMEOUT = 600.0  # [s] virtual; the build runs in a worker thread that takes no virtual time


async def _wait_built(h: Harness) -> dict:
    waited = 0.0
    while waited < BUILD_TIMEOUT:
        st = (await h.get("/api/v1/mapping")).json()
        if st["state"] == "idle":
            return st
        await h.sleep(0.5)
        waited += 0.5
    raise AssertionError(f"no map built within {BUILD_TIMEOUT} s: {st}")


def test_record_build_activate(tmp_path: Path) -> None:
    cfg = load_config(write_sim_config(tmp_path))

    async def scenario(h: Harness) -> dict:
        out: dict = {}
        out["busy_stop"] = await h.post("/api/v1/mapping/stop")
        out["tablet"] = await h.post("/api/v1/mapping/start", role="tablet")
        out["bad_name"] = await h.post("/api/v1/mapping/start", {"name": "../x"})
        out["start"] = await h.post("/api/v1/mapping/start", {"name": "lounge"})
        out["again"] = await h.post("/api/v1/mapping/start")
        await h.drive(0.3, 0.0, 4.0)
        await h.drive(0.0, 0.8, 3.0)
        await h.drive(0.3, 0.2, 4.0)
        out["live"] = (await h.get("/api/v1/mapping/live")).json()
        out["live_png"] = await h.get("/api/v1/mapping/live.png", role="app")
        out["stop"] = (await h.post("/api/v1/mapping/stop")).json()
        out["built"] = await _wait_built(h)
        out["map_png"] = await h.get("/api/v1/mapping/maps/lounge.png")
        out["unknown_map"] = await h.post("/api/v1/mapping/activate", {"map": "nowhere"})
        before = h.robot.pose()
        out["activate"] = await h.post("/api/v1/mapping/activate", {"map": "lounge"})
        out["map"] = (await h.get("/api/v1/map")).json()
        await h.sleep(2.0)
        out["loc"] = (await h.get("/api/v1/localization")).json()
        out["pose_before"], out["robot"] = before, h.robot
        return out

    out = run_app(cfg, scenario)
    assert out["busy_stop"].status_code == 409
    assert out["tablet"].status_code == 403
    assert out["bad_name"].status_code == 422 and "name" in out["bad_name"].json()["error"]["message"]
    assert out["start"].status_code == 200 and out["start"].json()["state"] == "recording"
    assert out["again"].status_code == 409
    live = out["live"]
    assert live["version"] > 10 and live["width"] > 50 and live["height"] > 50
    assert out["live_png"].content.startswith(b"\x89PNG")
    counts = out["stop"]["recording"]["counts"]
    assert counts["/scan"] > 50 and counts["/odom"] > counts["/scan"] and counts["/virtual_scan"] > 10
    built = out["built"]
    assert built["build"]["stage"] == "done" and built["build"]["result"]["map"] == "lounge"
    assert built["maps"] == ["lounge"]
    assert out["map_png"].content.startswith(b"\x89PNG")
    assert out["unknown_map"].status_code == 422 and "map" in out["unknown_map"].json()["error"]["message"]
    assert out["activate"].status_code == 200, out["activate"].text
    rec = read_recording(tmp_path / "data" / "recordings" / "lounge.mcap")
    assert counts["/scan"] - 2 <= len(rec.scans) <= counts["/scan"]  # scans before the first odometry are dropped
    robot = out["robot"]
    assert robot.map_path == tmp_path / "data" / "maps" / "lounge.yaml"
    assert out["map"]["width"] == robot.grid.width and out["map"]["resolution"] == 0.05
    assert out["loc"]["quality"] == "ok", out["loc"]


def test_keepout_zones_are_saved_and_lethal(tmp_path: Path) -> None:
    cfg = load_config(write_sim_config(tmp_path))  # the bundled map, outside data_dir
    zone = [[2.0, 2.0], [3.0, 2.0], [3.0, 3.0], [2.0, 3.0]]

    async def first(h: Harness) -> tuple:
        empty = (await h.get("/api/v1/mapping/keepout")).json()
        off = await h.put("/api/v1/mapping/keepout", {"zones": [[[2.0, 2.0], [300.0, 2.0], [3.0, 3.0]]]})
        short = await h.put("/api/v1/mapping/keepout", {"zones": [[[2.0, 2.0], [3.0, 2.0]]]})
        tablet = await h.put("/api/v1/mapping/keepout", {"zones": [zone]}, role="tablet")
        ok = await h.put("/api/v1/mapping/keepout", {"zones": [zone], "walls": [[[5.0, 1.0], [5.0, 3.0]]]})
        cost = h.robot.costmap.global_costmap()
        return empty, off, short, tablet, ok, cost

    empty, off, short, tablet, ok, cost = run_app(cfg, first)
    assert empty == {"zones": [], "walls": [], "wall_width": 0.1}
    assert off.status_code == 422 and "zones.0.1" in off.json()["error"]["message"]
    assert short.status_code == 422 and tablet.status_code == 403
    assert ok.status_code == 200 and ok.json()["cells"] > 400
    r, c = int((2.5 - cost.origin[1]) / cost.resolution), int((2.5 - cost.origin[0]) / cost.resolution)
    assert cost.data[r, c] == LETHAL
    # the configured map lies outside data_dir (its folder may be read-only): the mask goes to data_dir/keepout
    assert sorted(p.suffix for p in (tmp_path / "data" / "keepout").iterdir()) == [".json", ".pgm", ".yaml"]
    assert not list(WORLDS.glob("*.keepout.*"))

    async def second(h: Harness) -> tuple:  # a restart loads the mask with the map
        return (await h.get("/api/v1/mapping/keepout")).json(), h.robot.costmap.global_costmap()

    zones, cost = run_app(cfg, second)
    assert zones["zones"] == [zone]
    assert cost.data[r, c] == LETHAL
