"""The map made active survives a restart (a new robot over the same data dir); a record or map that no longer
loads falls back to the configured map with a log line and a diagnostics entry, never a crash."""

from __future__ import annotations

import logging
from pathlib import Path

from conftest import WORLDS, write_sim_config

from mobika_server.config import load_config
from mobika_server.lockstep import LockstepRunner
from mobika_server.mapping.active import ACTIVE_FILE, save_active
from mobika_server.mapping.grid import OccupancyGrid
from mobika_server.mapping.map_io import load_map, save_map
from mobika_server.messages import Pose2D

MARK = (slice(3, 6), slice(3, 6))  # cells of the "built" map's corner that tell it from the bundled map


def _start(cfg) -> LockstepRunner:
    run = LockstepRunner(cfg, components=()).start()
    run.advance(1.0)
    return run


def _built(cfg) -> Path:
    """A built map: the bundled one, in its frame as the simulated world needs, with a marked corner."""
    truth = load_map(WORLDS / "care_home.yaml")
    data = truth.data.copy()
    data[MARK] = 100
    built = cfg.data_dir() / "maps" / "home.yaml"
    built.parent.mkdir(parents=True)
    save_map(OccupancyGrid(data, truth.resolution, truth.origin), built)
    return built


def test_a_restart_comes_up_on_the_activated_map_until_the_config_names_another(tmp_path: Path) -> None:
    cfg = load_config(write_sim_config(tmp_path))
    built = _built(cfg)
    run = _start(cfg)
    try:
        p = run.sim.truth()
        run.run(run.robot.activate_map(built, Pose2D(p.x, p.y, p.theta)))
        run.advance(3.0)
        assert run.robot.localization.quality == "ok"
    finally:
        run.close()
    run = _start(cfg)  # the restart: a new robot over the same data dir
    try:
        robot = run.robot
        assert robot.map_path == built.resolve()
        assert (robot.grid.data[MARK] == 100).all()
        d = robot.diagnostics()["map"]
        assert d["activated"]["map"] == str(built.resolve()) and d["fallback"] is None
        run.advance(2.0)
        pose, truth = robot.pose(), run.sim.truth()
        assert abs(pose.x - truth.x) < 0.05 and abs(pose.y - truth.y) < 0.05
        assert robot.localization.quality == "ok"
    finally:
        run.close()
    other = tmp_path / "other.yaml"
    save_map(load_map(WORLDS / "care_home.yaml"), other)
    cfg = cfg.model_copy(update={"map": cfg.map.model_copy(update={"file": str(other)})})
    run = _start(cfg)
    try:
        assert run.robot.map_path == other and run.robot.diagnostics()["map"]["fallback"] is None
        assert not (cfg.data_dir() / ACTIVE_FILE).exists()
    finally:
        run.close()


def test_an_unusable_activated_map_falls_back_to_the_configured_one(tmp_path: Path, caplog) -> None:
    cfg = load_config(write_sim_config(tmp_path))
    built = _built(cfg)
    data = cfg.data_dir()
    run = _start(cfg)  # a first run saves a pose
    run.close()
    pgm = built.with_suffix(".pgm").read_bytes()
    damages = {
        "corrupt image": lambda: built.with_suffix(".pgm").write_bytes(b"P5\n3 3\n255\n\x00"),
        "missing map": lambda: built.unlink(),
        "corrupt record": lambda: (data / ACTIVE_FILE).write_text('{"map": 3', encoding="utf-8"),
    }
    for damage, apply in damages.items():
        built.with_suffix(".pgm").write_bytes(pgm)
        if not built.exists():
            save_map(load_map(WORLDS / "care_home.yaml"), built)
        save_active(data, built, WORLDS / "care_home.yaml")
        apply()
        caplog.clear()
        with caplog.at_level(logging.WARNING, logger="mobika_server.mapping.active"):
            run = _start(cfg)
        try:
            robot = run.robot
            assert robot.map_path == WORLDS / "care_home.yaml", damage
            fallback = robot.diagnostics()["map"]["fallback"]
            assert fallback is not None and (ACTIVE_FILE if damage == "corrupt record" else "home") in fallback["error"]
            assert any("falling back to the configured map" in r.message for r in caplog.records), damage
            assert any("not restored" in r.message for r in caplog.records), damage  # the pose was the other map's
            assert robot.localization.quality == "ok", damage  # the simulated robot starts where the world puts it
        finally:
            run.close()


def test_the_status_names_the_map_and_its_level_and_an_activated_map_by_its_file(tmp_path: Path) -> None:
    cfg = load_config(write_sim_config(tmp_path, extra='name = "ground_floor"\nlevel = "L0"\n'))
    built = _built(cfg)
    run = _start(cfg)
    try:
        before = run.robot.status()["map"]
        p = run.sim.truth()
        run.run(run.robot.activate_map(built, Pose2D(p.x, p.y, p.theta)))
        after = run.robot.status()["map"]
    finally:
        run.close()
    assert before == {"name": "ground_floor", "level": "L0"}
    assert after == {"name": "home", "level": "L0"}
