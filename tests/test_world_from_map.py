"""`mobika-server world from-map`: a simulated world from any ROS map; check-config warns when world and map differ."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import TURTLEBOT3, WORLDS, write_sim_config

from mobika_server.cli import main
from mobika_server.config import load_config
from mobika_server.mapping.map_io import load_map
from mobika_server.sim.mapgen import world_map_agreement
from mobika_server.sim.simulator import Simulator
from mobika_server.sim.world import load_world


def test_every_occupied_cell_of_the_map_becomes_a_wall_and_the_robot_starts_free(tmp_path: Path) -> None:
    out = tmp_path / "tb3.toml"
    assert main(["world", "from-map", str(TURTLEBOT3), str(out)]) == 0
    world = load_world(out)
    grid = load_map(TURTLEBOT3)
    np.testing.assert_array_equal(world.wall_mask(), grid.occupied_mask())
    assert world.structure.resolution == grid.resolution and world.structure.origin == grid.origin
    assert (tmp_path / "tb3.yaml").is_file()  # the map beside the world, as eval --world expects
    r, c = grid.world_to_cell(world.start.x, world.start.y)
    assert grid.data[int(r), int(c)] == 0
    assert world_map_agreement(world, load_map(tmp_path / "tb3.yaml")) == (1.0, 1.0)
    cfg = load_config(write_sim_config(tmp_path))
    sim = Simulator(cfg, world)  # the simulator runs in it: the lidar sees the map's walls
    ranges = sim.scan().ranges
    assert np.isfinite(ranges).mean() > 0.5


def test_a_world_naming_a_missing_map_is_an_error_naming_the_key(tmp_path: Path) -> None:
    w = tmp_path / "w.toml"
    w.write_text('[start]\nx = 0.0\ny = 0.0\n[structure]\nmap = "nope.yaml"\n')
    with pytest.raises(Exception, match=r"structure\.map: .*nope\.yaml"):
        load_world(w)


def test_check_config_warns_when_the_simulated_world_and_the_map_disagree(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good = write_sim_config(tmp_path)
    assert main(["check-config", str(good)]) == 0
    assert "warning" not in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text(good.read_text().replace(str(WORLDS / "care_home.yaml"), str(WORLDS / "lab.yaml")))
    assert main(["check-config", str(bad)]) == 0
    err = capsys.readouterr().err
    assert "warning: the simulated world" in err and "lab.yaml disagree" in err and "% of the world's walls" in err
