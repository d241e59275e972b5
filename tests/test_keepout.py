"""Keep-out zones and virtual walls: rasterised, saved as a Nav2 keepout mask beside the map, lethal in the costmap."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mobika_server.errors import MapError
from mobika_server.mapping.costmap import LayeredCostmap
from mobika_server.mapping.costmap_grid import LETHAL
from mobika_server.mapping.grid import OccupancyGrid
from mobika_server.mapping.keepout import KeepOut, load_keepout, paths, rasterise, save_keepout
from mobika_server.mapping.map_io import load_map, save_map
from mobika_server.messages import LaserScan, Pose2D


def _grid() -> OccupancyGrid:
    return OccupancyGrid(np.zeros((100, 120), dtype=np.int8), 0.05, (-1.0, -2.0, 0.0))


def test_rasterise_zone_and_wall() -> None:
    g = _grid()
    k = KeepOut(zones=[[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]], walls=[[(2.0, -1.0), (2.0, 2.0)]])
    mask = rasterise(k, g)
    zone_cells = mask[40:60, 20:40]  # rows y 0..1 m, cols x 0..1 m
    assert zone_cells.all() and mask[:, :19].sum() == 0
    assert mask[20:80, 60].all()  # the wall at x = 2.0 m ...
    assert not mask[85:, 60].any()  # ... ends at y = 2.0 m
    assert int(mask.sum()) == 400 + 62 * 2  # 20 x 20 zone cells; the wall 2 cells wide over 3 m and its round ends


def test_saved_beside_the_map_and_lethal_in_the_costmap(tmp_path: Path) -> None:
    g = _grid()
    yaml = tmp_path / "home.yaml"
    save_map(g, yaml)
    assert load_keepout(yaml, g) == (KeepOut(), None)
    k = KeepOut(zones=[[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]])
    mask = save_keepout(k, g, yaml)
    mask_yaml, zones_json = paths(yaml)
    assert mask_yaml.name == "home.keepout.yaml" and zones_json.name == "home.keepout.json"
    stored = load_map(mask_yaml)  # a plain map_server mask: keep-out cells occupied
    assert np.array_equal(stored.data == 100, mask) and stored.origin == g.origin
    zones, loaded = load_keepout(yaml, g)
    assert zones == k and np.array_equal(loaded, mask)

    cm = LayeredCostmap(g, 0.2)
    cm.set_keepout(loaded)
    assert cm.global_costmap().data[50, 30] == LETHAL
    # a lidar beam through the zone clears the obstacle layer, never the keep-out
    scan = LaserScan(0.0, 0.0, 0.01, 0.05, 10.0, np.full(3, 2.5))
    cm.update(Pose2D(-0.5, 0.5, 0.0), scan, None)
    cm.clear_obstacles()
    assert cm.global_costmap().data[50, 30] == LETHAL
    cm.set_keepout(None)
    assert cm.global_costmap().data[50, 30] < LETHAL
    with pytest.raises(ValueError, match="shape"):
        cm.set_keepout(np.zeros((3, 3), dtype=bool))


def test_a_mask_of_another_map_is_refused(tmp_path: Path) -> None:
    g = _grid()
    yaml = tmp_path / "home.yaml"
    save_keepout(KeepOut(zones=[[(0.0, 0.0), (1.0, 0.0), (0.5, math.sqrt(0.75))]]), g, yaml)
    other = OccupancyGrid(np.zeros((10, 10), dtype=np.int8), 0.05)
    with pytest.raises(MapError, match="keep-out mask"):
        load_keepout(yaml, other)


def test_a_configured_map_outside_data_dir_keeps_its_mask_in_data_dir(tmp_path: Path) -> None:
    data = tmp_path / "data"
    inside = paths(data / "maps" / "flat.yaml", data)
    assert inside[0] == (data / "maps" / "flat.keepout.yaml").resolve()
    a = paths(tmp_path / "etc" / "home.yaml", data)
    b = paths(tmp_path / "other" / "home.yaml", data)
    assert a[0].parent == data / "keepout" and a[0].name.startswith("home-") and a[0].name.endswith(".keepout.yaml")
    assert a[0] != b[0]  # two maps of the same name do not share a mask
    g = _grid()
    save_keepout(KeepOut(walls=[[(0.0, 0.0), (1.0, 1.0)]]), g, tmp_path / "etc" / "home.yaml", data)
    zones, mask = load_keepout(tmp_path / "etc" / "home.yaml", g, data)
    assert zones.walls == [[(0.0, 0.0), (1.0, 1.0)]] and mask.any()
    assert not (tmp_path / "etc").exists()
