"""The map a lidar-based SLAM run would produce of a world: walls and object parts at the lidar height."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from ..config import LidarConfig
from ..errors import MapError, WorldError
from ..grid_transforms import distance_transform_edt, label
from ..localization.likelihood_field import LikelihoodField
from ..mapping.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from ..mapping.map_io import load_map, save_map
from .shapes import rasterise
from .world import World, load_world

DEFAULT_LIDAR_Z = LidarConfig().mount.z  # [m]


def lidar_map(world: World, lidar_z: float = DEFAULT_LIDAR_Z) -> OccupancyGrid:
    """Walls plus every object part spanning ``lidar_z`` [m] occupied; cells connected (4-neighbour) to the
    grid border without crossing an occupied cell unknown; the rest free. Persons are not mapped."""
    g = world.structure
    occ = world.wall_mask().copy()
    rasterise(occ, g.resolution, g.origin[:2], [p for o in world.objects if o.spans(lidar_z) for p in o.polygons])
    labels, _ = label(~occ)
    border = np.unique(np.concatenate((labels[0], labels[-1], labels[:, 0], labels[:, -1])))
    outside = np.isin(labels, border[border > 0])
    data = np.where(occ, OCCUPIED, np.where(outside, UNKNOWN, FREE)).astype(np.int8)
    return OccupancyGrid(data, g.resolution, g.origin)


def generate_map(world: World, out_yaml: str | Path, lidar_z: float = DEFAULT_LIDAR_Z) -> OccupancyGrid:
    """Write :func:`lidar_map` of ``world`` as a trinary map_server YAML + PGM; returns the grid."""
    grid = lidar_map(world, lidar_z)
    save_map(grid, out_yaml, mode="trinary")
    return grid


def world_from_map(map_yaml: str | Path, out_toml: str | Path) -> Path:
    """Write a world whose walls are the occupied cells of a ROS map, started in the most open free cell.

    The map is referenced from the world (``[structure] map``) and copied beside it as OUT.yaml when it lives
    elsewhere, so that ``eval --world OUT.toml`` finds the robot's map beside the world, as for every world.
    """
    src, out = Path(map_yaml), Path(out_toml)
    grid = load_map(src)
    free = np.asarray(grid.data) == FREE
    if not free.any():
        raise MapError(f"{src}: the map has no free cell to start the robot in")
    clearance = distance_transform_edt(free)
    row, col = np.unravel_index(int(np.argmax(clearance)), clearance.shape)
    x, y = grid.cell_to_world(row, col)
    beside = out.with_suffix(".yaml")
    if beside.resolve() != src.resolve():
        save_map(grid, beside, mode="trinary")
    out.write_text(
        f"# A simulated world made from the ROS map {src} by `mobika-server world from-map`:\n"
        "# every occupied cell is a full-height wall; add [[objects]] and [[persons]] as in the bundled worlds.\n"
        f"name = {json.dumps(out.stem)}\n\n[start]\nx = {float(x):.3f}\ny = {float(y):.3f}\ntheta_deg = 0.0\n\n"
        f"[structure]\nmap = {json.dumps(beside.name)}\n",
        encoding="utf-8",
    )
    return out


def world_map_agreement(world: World, grid: OccupancyGrid, lidar_z: float = DEFAULT_LIDAR_Z) -> tuple[float, float]:
    """(share of the world's structure at the lidar height on the map's, share of the map's in the world), within
    two map cells: both near 1 when the map was made of this world."""
    made = lidar_map(world, lidar_z)
    tol = 2.0 * grid.resolution + made.resolution  # [m]
    world_pts = np.column_stack(made.cell_to_world(*np.nonzero(made.occupied_mask())))
    map_pts = np.column_stack(grid.cell_to_world(*np.nonzero(grid.occupied_mask())))
    if len(world_pts) == 0 or len(map_pts) == 0:
        return (0.0, 0.0)
    on_map = LikelihoodField(grid, 1.0).distance_at(world_pts) <= tol
    in_world = LikelihoodField(made, 1.0).distance_at(map_pts) <= tol
    return float(on_map.mean()), float(in_world.mean())


def main(argv: list[str] | None = None) -> int:
    """``python -m mobika_server.sim.mapgen WORLD.toml OUT.yaml [--lidar-z Z]``."""
    parser = argparse.ArgumentParser(prog="mobika-server map generate", description=__doc__)
    parser.add_argument("world", type=Path, help="TOML world file")
    parser.add_argument("out", type=Path, help="map YAML to write (the PGM is written beside it)")
    parser.add_argument("--lidar-z", type=float, default=DEFAULT_LIDAR_Z, help="lidar height [m]")
    args = parser.parse_args(argv)
    try:
        grid = generate_map(load_world(args.world), args.out, args.lidar_z)
    except (WorldError, MapError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    f = grid.fractions()
    print(
        f"{args.out}: {grid.width}x{grid.height} cells at {grid.resolution} m, "
        f"free {f['free']:.1%}, occupied {f['occupied']:.1%}, unknown {f['unknown']:.1%}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
