"""Layered costmap: static, obstacle and depth layers, raytrace clearing, inflation, windows; simulator scenarios."""

import math
from pathlib import Path

import numpy as np
import pytest
from conftest import write_sim_config
from pydantic import ValidationError

from mobika_server.config import load_config
from mobika_server.mapping.costmap import CostmapConfig, LayeredCostmap, bresenham_cells
from mobika_server.mapping.costmap_grid import (
    FREE_SPACE,
    INSCRIBED,
    LETHAL,
    NO_INFORMATION,
)
from mobika_server.mapping.grid import OccupancyGrid
from mobika_server.mapping.inflation import compute_cost, inflate, inflate_costmap
from mobika_server.mapping.map_io import load_map
from mobika_server.messages import LaserScan, MountPose, Pose2D
from mobika_server.perception.virtual_scan import pointcloud_to_laserscan
from mobika_server.sim.simulator import Simulator

RES = 0.05
R_ROBOT = 0.25


def empty_grid(rows: int = 60, cols: int = 80) -> OccupancyGrid:
    """x in [-1, 3), y in [-1.5, 1.5) [m]; the robot at (0, 0) is in cell (row 30, col 20)."""
    return OccupancyGrid(np.zeros((rows, cols), dtype=np.int8), RES, (-1.0, -1.5, 0.0))


def beams(angles_deg: list[float], ranges: list[float], mount: MountPose = MountPose()) -> LaserScan:
    """A scan with one beam per (angle, range); beams need not be evenly spaced, so build one per call."""
    assert len(angles_deg) == len(ranges)
    if len(angles_deg) == 1:
        return LaserScan(0.0, math.radians(angles_deg[0]), 1.0, 0.05, 10.0, np.array(ranges, float), mount)
    inc = math.radians(angles_deg[1] - angles_deg[0])
    return LaserScan(0.0, math.radians(angles_deg[0]), inc, 0.05, 10.0, np.array(ranges, float), mount)


def cell(x: float, y: float) -> tuple[int, int]:
    return (int(math.floor((y + 1.5) / RES)), int(math.floor((x + 1.0) / RES)))


def single(shape: tuple[int, int], *cells: tuple[int, int]) -> np.ndarray:
    m = np.zeros(shape, dtype=bool)
    for rc in cells:
        m[rc] = True
    return inflate(m, RES, R_ROBOT, 0.55, 3.0)


def assert_matches_full_inflation(cm: LayeredCostmap, local_at: Pose2D | None = None, whole: bool = True) -> None:
    expected = inflate_costmap(cm.combined().data, RES, R_ROBOT, cm.cfg.inflation_radius, cm.cfg.cost_scaling_factor)
    if local_at is not None:  # a local read inflates its window only, the rest waits for a read of it
        local = cm.local_costmap(local_at)
        n = len(local.data)
        c0, r0 = round((local.origin[0] - cm.origin[0]) / RES), round((local.origin[1] - cm.origin[1]) / RES)
        padded = np.full((cm.shape[0] + 2 * n, cm.shape[1] + 2 * n), NO_INFORMATION)
        padded[n:-n, n:-n] = expected
        assert np.array_equal(local.data, padded[r0 + n : r0 + 2 * n, c0 + n : c0 + 2 * n])
    if whole:
        assert np.array_equal(cm.global_costmap().data, expected)


def test_config_defaults_and_validation():
    c = CostmapConfig()
    assert (c.inflation_radius, c.cost_scaling_factor, c.obstacle_max_range, c.raytrace_max_range) == (0.55, 3, 3, 3.5)
    assert (c.depth_max_range, c.local_size, c.track_unknown, c.depth_layer) == (0.9, 4.0, True, True)
    assert c.virtual_scan.max_height == 1.25
    with pytest.raises(ValidationError):
        CostmapConfig(inflation_radius=-1.0)
    with pytest.raises(ValidationError):
        CostmapConfig(inflate_unknown=True)


def test_rotated_map_is_refused():
    g = empty_grid()
    with pytest.raises(ValueError):
        LayeredCostmap(OccupancyGrid(g.data, RES, (0.0, 0.0, 0.1)), R_ROBOT)


def test_static_layer_thresholds_and_unknown():
    g = empty_grid()
    g.data[10, 10], g.data[10, 60], g.data[50, 10] = 100, 65, 64
    g.data[50, 60] = -1
    cm = LayeredCostmap(g, R_ROBOT)
    d = cm.global_costmap().data
    assert d[10, 10] == d[10, 60] == LETHAL
    assert d[50, 10] == FREE_SPACE  # 64 is below the occupied threshold
    assert d[50, 60] == NO_INFORMATION
    assert d[10, 10 + 8] == 160
    free = LayeredCostmap(g, R_ROBOT, CostmapConfig(track_unknown=False)).global_costmap().data
    assert free[50, 60] == FREE_SPACE
    assert np.array_equal(np.delete(free.ravel(), 50 * 80 + 60), np.delete(d.ravel(), 50 * 80 + 60))


def test_a_return_marks_one_cell_and_inflates_it():
    cm = LayeredCostmap(empty_grid(), R_ROBOT)
    cm.update(Pose2D(0.0, 0.0, 0.0), beams([0.0], [1.02]), None)
    d = cm.global_costmap().data
    assert cm.combined().data[cell(1.02, 0.0)] == LETHAL
    assert np.array_equal(d, np.where(single(d.shape, cell(1.02, 0.0)) > 0, single(d.shape, cell(1.02, 0.0)), 0))
    r, c = cell(1.02, 0.0)
    assert (d[r, c], d[r, c - 5], d[r, c - 6], d[r, c - 8], d[r, c - 11], d[r, c - 12]) == (254, 253, 216, 160, 102, 0)


def test_raytrace_clears_the_old_return_and_marks_the_new_one():
    cm = LayeredCostmap(empty_grid(), R_ROBOT)
    pose = Pose2D(0.0, 0.0, 0.0)
    cm.update(pose, beams([0.0], [1.02]), None)
    cm.update(pose, beams([0.0], [2.02]), None)
    d = cm.global_costmap().data
    assert d[cell(1.02, 0.0)] == FREE_SPACE  # 20 cells from the new return
    assert d[cell(2.02, 0.0)] == LETHAL
    assert np.array_equal(d, single(d.shape, cell(2.02, 0.0)))


def test_unknown_static_space_becomes_known_along_rays_only():
    g = empty_grid()
    g.data[:, 30:36] = -1
    cm = LayeredCostmap(g, R_ROBOT)
    cm.update(Pose2D(0.0, 0.0, 0.0), beams([0.0], [0.77]), None)  # return in cell (30, 35)
    d = cm.global_costmap().data
    assert d[30, 35] == LETHAL
    assert d[30, 30:35].tolist() == [253] * 5  # seen free, then inflated: no longer unknown
    assert d[30 + 4, 33] == INSCRIBED  # unknown within the inscribed radius takes 253 (4.47 cells)
    assert np.all(d[30 + 6, 30:36] == NO_INFORMATION)  # unknown never takes a lower inflated cost
    assert d[30 + 6, 36] == compute_cost(math.hypot(6, 1), RES, R_ROBOT, 3.0) == 214  # known free cells do


def test_no_return_clears_up_to_raytrace_max_range_only():
    cm = LayeredCostmap(empty_grid(), R_ROBOT, CostmapConfig(raytrace_max_range=1.5))
    pose = Pose2D(0.0, 0.0, 0.0)
    cm.update(pose, beams([0.0], [1.77]), None)  # lidar hits mark the obstacle layer
    cm.update(pose, beams([0.0], [1.02]), None)
    cm.update(pose, beams([0.0], [math.inf]), None)
    d = cm.global_costmap().data
    assert d[cell(1.02, 0.0)] != LETHAL  # 20 cells away: cleared
    assert d[cell(1.77, 0.0)] == LETHAL  # 35 cells > ceil(1.5 / 0.05) = 30: kept
    cm.update(pose, beams([0.0], [math.nan]), None)  # invalid beams neither mark nor clear
    assert cm.global_costmap().data[cell(1.77, 0.0)] == LETHAL


def test_far_returns_clear_but_do_not_mark():
    cm = LayeredCostmap(empty_grid(), R_ROBOT)
    pose = Pose2D(-0.6, 0.0, 0.0)
    cm.update(pose, beams([0.0], [2.0]), None)  # a hit at (1.4, 0) marks the obstacle layer
    assert cm.combined().data[cell(1.4, 0.0)] == LETHAL
    cm.update(pose, beams([0.0], [3.2]), None)  # 3.2 m > obstacle_max_range 3.0, < raytrace_max_range 3.5
    d = cm.combined().data
    assert d[cell(1.4, 0.0)] == FREE_SPACE
    assert d[cell(2.6, 0.0)] == FREE_SPACE
    assert not np.any(d == LETHAL)


def test_static_obstacles_are_never_cleared():
    g = empty_grid()
    g.data[:, 40] = 100
    cm = LayeredCostmap(g, R_ROBOT)
    cm.update(Pose2D(0.0, 0.0, 0.0), beams([0.0, 5.0, 10.0], [2.5, 2.5, math.inf]), None)
    assert np.all(cm.global_costmap().data[:, 40] == LETHAL)


def test_mount_and_pose_transform_the_beam():
    cm = LayeredCostmap(empty_grid(), R_ROBOT)
    mount = MountPose(x=0.1, yaw=math.pi / 2)  # laser ahead of the centre, turned to the left
    cm.update(Pose2D(0.5, 0.2, math.pi / 2), beams([0.0], [1.02], mount), None)
    # sensor at (0.5, 0.3) in the map, beam 0 points along -x: the return is at (-0.52, 0.3)
    lethal = np.argwhere(cm.combined().data == LETHAL)
    assert lethal.tolist() == [list(cell(-0.52, 0.3))]


def reference_raytrace(x0: int, y0: int, x1: int, y1: int, max_length: int) -> list[tuple[int, int]]:
    """costmap_2d raytraceLine + bresenham2D, cell by cell (returns (row, col))."""
    dx, dy = x1 - x0, y1 - y0
    dist = math.hypot(dx, dy)
    scale = 1.0 if dist == 0.0 else min(1.0, max_length / dist)
    sx, sy = (1 if dx > 0 else -1), (1 if dy > 0 else -1)
    if abs(dx) >= abs(dy):
        da, db, step_a, step_b = abs(dx), abs(dy), (0, sx), (sy, 0)
    else:
        da, db, step_a, step_b = abs(dy), abs(dx), (sy, 0), (0, sx)
    err, r, c, out = da // 2, y0, x0, []
    for _ in range(min(int(scale * da), da)):
        out.append((r, c))
        r, c = r + step_a[0], c + step_a[1]
        err += db
        if err >= da:
            r, c = r + step_b[0], c + step_b[1]
            err -= da
    out.append((r, c))
    return out


def test_vectorised_bresenham_matches_costmap_2d():
    rng = np.random.default_rng(5)
    for _ in range(300):
        x0, y0 = (int(v) for v in rng.integers(-50, 50, 2))
        x1, y1 = (int(v) for v in rng.integers(-120, 120, 2))
        max_len = int(rng.integers(0, 100))
        rows, cols = bresenham_cells(x0, y0, np.array([x1]), np.array([y1]), max_len)
        assert list(zip(rows.tolist(), cols.tolist())) == reference_raytrace(x0, y0, x1, y1, max_len)
    assert bresenham_cells(3, 4, np.array([3]), np.array([4]), 10)[0].tolist() == [4]


def test_incremental_inflation_equals_whole_map_inflation():
    rng = np.random.default_rng(11)
    g = empty_grid(70, 90)
    g.data[5:8, 10:80] = 100
    g.data[40:50, 60:70] = -1
    cm = LayeredCostmap(g, R_ROBOT)
    for i in range(25):
        pose = Pose2D(float(rng.uniform(-0.5, 3.0)), float(rng.uniform(-1.0, 1.5)), float(rng.uniform(-3, 3)))
        n = 72
        ranges = rng.uniform(0.2, 4.0, n)
        ranges[rng.random(n) < 0.2] = math.inf
        vs = LaserScan(0.0, -0.7, 0.02, 0.1, 4.0, rng.uniform(0.3, 3.0, n))
        cm.update(pose, LaserScan(0.0, -math.pi, 2 * math.pi / n, 0.05, 10.0, ranges), vs)
        if i % 7 == 3:
            cm.mark_lethal(pose.x + 0.3, pose.y, 0.1)
        if i == 15:
            cm.enable_depth(False)
        assert_matches_full_inflation(cm, local_at=pose, whole=i % 5 == 4)


def test_a_global_snapshot_finished_later_is_the_grid_of_its_moment():
    """The planner's snapshot: copies on the loop, the stale cells inflated later in the worker, while scans keep
    changing the costmap; the costmap's own stale cells stay stale until read."""
    rng = np.random.default_rng(12)
    g = empty_grid(70, 90)
    g.data[5:8, 10:80] = 100
    cm = LayeredCostmap(g, R_ROBOT)
    for i in range(12):
        pose = Pose2D(float(rng.uniform(-0.5, 3.0)), float(rng.uniform(-1.0, 1.5)), float(rng.uniform(-3, 3)))
        ranges = rng.uniform(0.2, 4.0, 72)
        expected = inflate_costmap(cm.combined().data, RES, R_ROBOT, cm.cfg.inflation_radius,
                                   cm.cfg.cost_scaling_factor)
        snapshot = cm.global_snapshot()
        cm.update(pose, LaserScan(0.0, -math.pi, 2 * math.pi / 72, 0.05, 10.0, ranges), None)
        assert np.array_equal(snapshot().data, expected)
        assert_matches_full_inflation(cm, local_at=pose, whole=i % 3 == 2)


def test_bumper_marks_survive_lidar_clearing_until_a_recovery_clears_them():
    cm = LayeredCostmap(empty_grid(), R_ROBOT)
    pose = Pose2D(0.0, 0.0, 0.0)
    cm.mark_lethal(1.0, 0.0, 0.05)
    cm.update(pose, beams([0.0], [math.inf]), None)  # the lidar sees nothing there (e.g. a table top above it)
    assert cm.combined().data[cell(1.0, 0.0)] == LETHAL
    cm.clear_obstacles()
    assert cm.combined().data[cell(1.0, 0.0)] == FREE_SPACE


def test_mark_lethal_radius_and_clear_obstacles():
    g = empty_grid()
    g.data[0, :] = 100
    cm = LayeredCostmap(g, R_ROBOT)
    before = cm.global_costmap().data
    cm.mark_lethal(1.0, 0.5, 0.1)
    lethal = cm.combined().data == LETHAL
    rows, cols = np.nonzero(lethal[1:])
    xs, ys = -1.0 + (cols + 0.5) * RES, -1.5 + (rows + 1 + 0.5) * RES
    assert len(xs) == 12 and np.all(np.hypot(xs - 1.0, ys - 0.5) <= 0.1 + 1e-9)
    cm.mark_lethal(-0.98, -1.48)  # radius 0: the cell holding the point
    assert cm.combined().data[0, 0] == LETHAL
    cm.mark_lethal(50.0, 50.0, 0.3)  # off the map: ignored
    cm.clear_obstacles()
    assert np.array_equal(cm.global_costmap().data, before)


def test_depth_layer_can_be_switched_off_and_on():
    cm = LayeredCostmap(empty_grid(), R_ROBOT)
    pose = Pose2D(0.0, 0.0, 0.0)
    vscan = LaserScan(0.0, 0.0, 0.01, 0.1, 4.0, np.array([0.72]), frame_id="base_link")
    cm.update(pose, None, vscan)
    assert cm.global_costmap().data[cell(0.72, 0.0)] == LETHAL
    cm.update(pose, beams([0.0], [2.02]), None)  # lidar sees under the table: the depth mark stays
    assert cm.global_costmap().data[cell(0.72, 0.0)] == LETHAL
    cm.enable_depth(False)
    assert not cm.depth_enabled
    assert cm.global_costmap().data[cell(0.72, 0.0)] == FREE_SPACE
    cm.update(pose, None, LaserScan(0.0, 0.0, 0.01, 0.1, 4.0, np.array([0.52])))  # ignored while off
    cm.enable_depth(True)
    d = cm.combined().data
    assert d[cell(0.72, 0.0)] == LETHAL and d[cell(0.52, 0.0)] == FREE_SPACE
    cm.update(pose, None, LaserScan(0.0, 0.0, 0.01, 0.1, 4.0, np.array([math.inf])))  # seen free within 0.9 m
    assert cm.combined().data[cell(0.72, 0.0)] == FREE_SPACE


def test_depth_layer_marks_only_what_it_could_clear():
    g = empty_grid()
    g.data[:] = -1  # unknown everywhere, to see which cells the ray made known
    cm = LayeredCostmap(g, R_ROBOT)
    pose = Pose2D(0.0, 0.0, 0.0)
    cm.update(pose, None, LaserScan(0.0, 0.0, 0.01, 0.1, 4.0, np.array([1.52])))  # beyond depth_max_range 0.9 m
    d = cm.combined().data
    assert not np.any(d == LETHAL)
    assert d[30, 20:39].tolist() == [FREE_SPACE] * 19  # cleared to ceil(0.9 / 0.05) = 18 cells from the robot
    assert np.all(d[30, 39:] == NO_INFORMATION)


def test_local_costmap_is_an_aligned_window_of_the_master():
    g = empty_grid()
    g.data[30, 50] = 100
    cm = LayeredCostmap(g, R_ROBOT)
    glob = cm.global_costmap()
    loc = cm.local_costmap(Pose2D(2.51, 1.02, 0.7))  # robot cell (50, 70): window rows 10..89, cols 30..109
    assert loc.data.shape == (80, 80) and loc.resolution == RES
    assert loc.origin == pytest.approx((-1.0 + 30 * RES, -1.5 + 10 * RES))
    assert np.array_equal(loc.data[:50, :50], glob.data[10:60, 30:80])
    assert loc.data[20, 20] == LETHAL and loc.cost_at(1.52, 0.02) == glob.cost_at(1.52, 0.02) == LETHAL
    assert np.all(loc.data[50:, :] == NO_INFORMATION) and np.all(loc.data[:, 50:] == NO_INFORMATION)  # off the map
    off = LayeredCostmap(g, R_ROBOT, CostmapConfig(track_unknown=False)).local_costmap(Pose2D(2.51, 1.02))
    assert off.data[-1, -1] == FREE_SPACE


# ---- the simulator: care home, dining table (top 0.68..0.72 m, legs seen by the lidar), a nurse ----


@pytest.fixture
def sim_and_map(tmp_path: Path) -> tuple[Simulator, OccupancyGrid]:
    cfg = load_config(write_sim_config(tmp_path))
    return Simulator.from_config(cfg), load_map(cfg.resolve(cfg.map.file))


def observe(sim: Simulator, cm: LayeredCostmap, pose: Pose2D, n: int = 3) -> LaserScan:
    sim.set_truth(pose)
    vs = None
    for _ in range(n):
        vs = pointcloud_to_laserscan(sim.depth_frame().to_point_cloud().points, cm.cfg.virtual_scan, sim.time)
        cm.update(pose, sim.scan(), vs)
    return vs


def table_top_strip(cm: LayeredCostmap) -> np.ndarray:
    """Costs of the table's west edge strip, cells x 11.15..11.30 m, y 1.70..2.30 m (legs end at 1.60 and 2.40)."""
    g = cm.global_costmap()
    (r0, c0), (r1, c1) = g.world_to_cell(11.175, 1.725), g.world_to_cell(11.275, 2.275)
    return g.data[r0 : r1 + 1, c0 : c1 + 1]


def test_the_table_top_is_lethal_with_the_depth_layer_only(sim_and_map):
    sim, grid = sim_and_map
    top = next(o for o in sim.truth_snapshot()["objects"] if o["name"] == "dining_table/top")
    assert (top["z_min"], top["z_max"]) == pytest.approx((0.68, 0.72))
    front = Pose2D(10.5, 2.0, 0.0)  # 0.7 m west of the table's short side, facing it
    with_depth = LayeredCostmap(grid, R_ROBOT)
    vs = observe(sim, with_depth, front)
    ahead = np.abs(vs.angles()) < math.radians(15.0)
    seen = np.isfinite(vs.ranges) & ahead
    x_ahead = vs.ranges[seen] * np.cos(vs.angles()[seen])
    assert np.count_nonzero(seen) > 20 and np.all((x_ahead > 0.68) & (x_ahead < 0.95))  # the top: edge and surface
    assert np.median(x_ahead) == pytest.approx(0.70, abs=0.01)  # mostly its edge, 0.7 m ahead
    strip = table_top_strip(with_depth)
    assert np.all((strip == LETHAL).any(axis=1))  # every row between the legs has a lethal cell at the edge
    assert with_depth.global_costmap().cost_at(11.0, 2.0) == INSCRIBED  # the footprint would touch the top

    lidar_only = LayeredCostmap(grid, R_ROBOT)
    lidar_only.enable_depth(False)
    observe(sim, lidar_only, front)
    g = lidar_only.global_costmap()
    assert not np.any(table_top_strip(lidar_only) == LETHAL)
    assert g.cost_at(11.0, 2.0) < INSCRIBED and g.cost_at(11.225, 2.0) < INSCRIBED  # it would drive under the top
    assert g.cost_at(11.225, 1.575) == g.cost_at(11.225, 2.425) == LETHAL  # the legs
    # only leg inflation: 8 cells (160) from the mapped leg, or 7 (186) from a lidar hit on its face at y = 2.40 m
    assert g.cost_at(11.225, 2.0) in (160, 186)


def test_the_table_top_stays_while_unseen_and_clears_once_seen_gone(sim_and_map):
    sim, grid = sim_and_map
    cm = LayeredCostmap(grid, R_ROBOT)
    observe(sim, cm, Pose2D(10.5, 2.0, 0.0))
    assert np.all((table_top_strip(cm) == LETHAL).any(axis=1))
    observe(sim, cm, Pose2D(10.5, 2.0, math.pi))  # turned away: the lidar sees under the table, the camera not
    observe(sim, cm, Pose2D(9.9, 2.0, 0.0))  # 1.3 m away: the camera no longer sees the top
    assert np.all((table_top_strip(cm) == LETHAL).any(axis=1))
    sim.world.remove_object("dining_table/top")
    observe(sim, cm, Pose2D(10.5, 2.0, 0.0))
    assert not np.any(table_top_strip(cm) == LETHAL)
    assert_matches_full_inflation(cm)


def test_a_person_who_left_is_cleared_by_raytracing(sim_and_map):
    sim, grid = sim_and_map
    cm = LayeredCostmap(grid, R_ROBOT)
    pose = Pose2D(6.5, 5.3, 0.0)  # in the corridor, nurse_clara stands 2 m ahead at (8.5, 4.95)
    observe(sim, cm, pose, n=2)
    g = cm.global_costmap()
    (r0, c0), (r1, c1) = g.world_to_cell(8.3, 4.7), g.world_to_cell(8.7, 5.2)
    assert grid.data[r0 : r1 + 1, c0 : c1 + 1].max() < 65  # the person is not in the static map
    assert np.count_nonzero(g.data[r0 : r1 + 1, c0 : c1 + 1] == LETHAL) >= 4  # her legs
    sim.world.move_person("nurse_clara", 13.5, 5.3)
    observe(sim, cm, pose, n=2)
    region = cm.global_costmap().data[r0 : r1 + 1, c0 : c1 + 1]
    assert not np.any(region == LETHAL)
    assert region[3:].max() < INSCRIBED  # y >= 4.85 m: farther than the inscribed radius from the wall (4.55 m)
