"""Simulated lidar and depth camera against closed-form geometry."""

import math
from pathlib import Path

import numpy as np
import pytest
from simworlds import TABLE_ROOM

from mobika_server.config import load_config
from mobika_server.messages import Pose2D
from mobika_server.sim.raycast import PrismSet, RayFan, WallGrid, prism_hits
from mobika_server.sim.shapes import local_box
from mobika_server.sim.simulator import Simulator
from mobika_server.sim.world import SimPerson, load_world

QUIET = {"lidar_range_noise": 0.0, "lidar_dropout": 0.0, "depth_noise": 0.0, "wheel_noise": 0.0}

BOX = """
[start]
x = 1.3
y = 1.1
theta_deg = 17.0
[structure]
extent = [-0.5, -0.5, 4.5, 3.5]
[[structure.walls]]
points = [[-0.1, -0.1], [4.1, -0.1], [4.1, 3.1], [-0.1, 3.1], [-0.1, -0.1]]
thickness = 0.2
"""


HALL = """
[start]
x = 0.0
y = 0.0
[structure]
extent = [-7.0, -7.0, 7.0, 7.0]
[[structure.walls]]
points = [[-6.0, -6.0], [6.0, -6.0], [6.0, 6.0], [-6.0, 6.0], [-6.0, -6.0]]
"""


def sim_for(tmp_path: Path, text: str, **sim) -> Simulator:
    path = tmp_path / "w.toml"
    path.write_text(text, encoding="utf-8")
    cfg = load_config()
    return Simulator(cfg.model_copy(update={"sim": cfg.sim.model_copy(update=sim)}), load_world(path))


def ray_boxes(ox, oy, angles, boxes, inside_box):
    """Reference: slab-method distances to axis-aligned boxes (x0, y0, x1, y1) and to the walls of inside_box."""
    dx, dy = np.cos(angles), np.sin(angles)
    with np.errstate(divide="ignore", invalid="ignore"):
        bx0, by0, bx1, by1 = inside_box
        tx = np.where(dx > 0, (bx1 - ox) / dx, (bx0 - ox) / dx)
        ty = np.where(dy > 0, (by1 - oy) / dy, (by0 - oy) / dy)
        best = np.minimum(np.where(dx != 0, tx, np.inf), np.where(dy != 0, ty, np.inf))
        for x0, y0, x1, y1 in boxes:
            ta, tb = (x0 - ox) / dx, (x1 - ox) / dx
            tc, td = (y0 - oy) / dy, (y1 - oy) / dy
            t_in = np.maximum(np.minimum(ta, tb), np.minimum(tc, td))
            t_out = np.minimum(np.maximum(ta, tb), np.maximum(tc, td))
            best = np.where((t_in <= t_out) & (t_in > 0), np.minimum(best, t_in), best)
    return best


def test_lidar_box_room_exact_without_noise(tmp_path):
    sim = sim_for(tmp_path, BOX, **QUIET)
    scan = sim.scan()
    assert len(scan.ranges) == 360 and scan.angle_min == -math.pi
    assert scan.angle_increment == pytest.approx(2 * math.pi / 360)
    pose = sim.truth()
    expected = ray_boxes(pose.x, pose.y, scan.angles() + pose.theta, [], (0.0, 0.0, 4.0, 3.0))
    assert np.allclose(scan.ranges, expected, rtol=1e-9, atol=1e-12)
    assert scan.ranges[180] == pytest.approx((4.0 - 1.3) / math.cos(math.radians(17)))  # straight ahead
    pts = scan.points_base()
    world = np.column_stack(
        (
            pose.x + np.cos(pose.theta) * pts[:, 0] - np.sin(pose.theta) * pts[:, 1],
            pose.y + np.sin(pose.theta) * pts[:, 0] + np.cos(pose.theta) * pts[:, 1],
        )
    )
    on_wall = np.minimum.reduce(
        [np.abs(world[:, 0]), np.abs(world[:, 0] - 4), np.abs(world[:, 1]), np.abs(world[:, 1] - 3)]
    )
    assert on_wall.max() < 1e-9


def test_lidar_noise_and_dropouts(tmp_path):
    sim = sim_for(tmp_path, BOX, lidar_range_noise=0.01, lidar_dropout=0.05)
    ranges = np.concatenate([sim.scan().ranges for _ in range(20)])
    pose = sim.truth()
    angles = np.tile(sim.scan().angles(), 20) + pose.theta
    expected = ray_boxes(pose.x, pose.y, angles, [], (0.0, 0.0, 4.0, 3.0))
    lost = np.isinf(ranges)
    assert 0.03 < lost.mean() < 0.07
    rel = ranges[~lost] / expected[~lost] - 1.0
    assert abs(rel.mean()) < 0.002 and 0.009 < rel.std() < 0.011


def test_lidar_sees_table_legs_but_passes_under_the_top(tmp_path):
    sim = sim_for(tmp_path, TABLE_ROOM, **QUIET)
    legs = [(x, y, x + 0.05, y + 0.05) for x in (2.2, 3.75) for y in (1.55, 2.4)]
    for pose in (Pose2D(1.0, 2.0, 0.0), Pose2D(1.0, 2.0, math.atan2(-0.425, 1.225)), Pose2D(4.6, 3.3, 2.0)):
        sim.set_truth(pose)
        scan = sim.scan()
        expected = ray_boxes(pose.x, pose.y, scan.angles() + pose.theta, legs, (0.0, 0.0, 6.0, 4.0))
        assert np.allclose(scan.ranges, expected, rtol=1e-9)
    sim.set_truth(Pose2D(1.0, 2.0, 0.0))
    assert sim.scan().ranges[180] == pytest.approx(5.0)  # under the table top to the far wall
    sim.set_truth(Pose2D(1.0, 2.0, math.atan2(-0.425, 1.225)))
    assert sim.scan().ranges[180] < 1.3  # straight at a leg


def test_lidar_sees_person_legs(tmp_path):
    sim = sim_for(tmp_path, BOX, **QUIET)
    sim.set_truth(Pose2D(1.0, 1.5, 0.0))
    sim.world.add_person(SimPerson("p", 2.5, 1.5, 0.0, "standing"))  # legs at (2.5, 1.5 -+ 0.1), r = 0.06
    scan = sim.scan()
    assert scan.ranges[180] == pytest.approx(3.0)  # between the legs to the wall at x = 4
    i = int(np.argmin(np.abs(scan.angles() - math.atan2(0.1, 1.5))))
    d = np.array([math.cos(scan.angles()[i]), math.sin(scan.angles()[i])])
    rel = np.array([1.0 - 2.5, 1.5 - 1.6])
    b, c = float(d @ rel), float(rel @ rel) - 0.06**2
    assert scan.ranges[i] == pytest.approx(-b - math.sqrt(b * b - c), rel=1e-9)
    sim.world.move_person("p", 2.5, 1.5, theta=math.pi / 2, posture="lying")  # body x 2.3..2.7, y 0.65..2.35
    assert sim.scan().ranges[180] == pytest.approx(1.3)


def expected_floor_depth(k, pitch, height):
    """Depth along the optical axis of the floor plane for a camera pitched down, no roll: closed form."""
    v = np.arange(k.height)[:, None] * np.ones((1, k.width))
    return height / (math.sin(pitch) + math.cos(pitch) * (v - k.cy) / k.fy)


def test_depth_floor_only_matches_closed_form(tmp_path):
    sim = sim_for(tmp_path, HALL, **QUIET)
    frame = sim.depth_frame()
    k, m = frame.intrinsics, frame.mount
    assert frame.depth.shape == (60, 80) and (k.width, k.height) == (80, 60)
    assert m.pitch == pytest.approx(math.radians(45)) and m.z == pytest.approx(0.95)
    assert np.allclose(frame.depth, expected_floor_depth(k, m.pitch, m.z), rtol=1e-6)
    pts = frame.to_point_cloud().points
    assert pts.shape == (80 * 60, 3)
    assert np.abs(pts[:, 2]).max() < 1e-5
    ground = np.hypot(pts[:, 0] - m.x, pts[:, 1])
    assert ground.min() == pytest.approx(m.z / math.tan(m.pitch + math.atan(k.cy / k.fy)), rel=0.02)
    centre = pts[np.abs(pts[:, 1]).argsort()[:80]]
    assert centre[:, 0].min() > m.x + 0.2 and centre[:, 0].max() < m.x + 3.4


def test_depth_noise_grows_with_depth(tmp_path):
    sim = sim_for(tmp_path, HALL, depth_noise=0.01)
    frames = np.stack([sim.depth_frame().depth for _ in range(10)])
    k, m = sim.depth_frame().intrinsics, sim.depth_frame().mount
    truth = expected_floor_depth(k, m.pitch, m.z)
    err = (frames - truth) / (0.01 * truth**2)
    assert 0.9 < err.std() < 1.1


def test_depth_sees_table_top_and_floor(tmp_path):
    sim = sim_for(tmp_path, TABLE_ROOM, **QUIET)
    sim.set_truth(Pose2D(1.95, 2.0, 0.0))  # touching the table edge at x = 2.2
    pts = sim.depth_frame().to_point_cloud().points
    top = pts[np.abs(pts[:, 2] - 0.72) < 1e-4]
    assert len(top) > 100 and top[:, 0].min() >= 0.25 - 1e-6  # on the top, beyond its edge
    edge = pts[(pts[:, 2] > 0.68 - 1e-6) & (pts[:, 2] < 0.72 - 1e-4)]
    assert len(edge) > 0 and np.allclose(edge[:, 0], 0.25)  # the edge face at x = 2.2
    floor = pts[np.abs(pts[:, 2]) < 1e-6]
    assert len(floor) > 100
    inner = pts[np.abs(pts[:, 1]) < 1.99]  # not the side walls at y = 0 and 4
    legs = inner[(inner[:, 2] > 1e-3) & (inner[:, 2] < 0.68 - 1e-6)]
    assert len(legs) > 0  # the near legs, at x 2.2..2.25 and y 1.55..1.6 / 2.4..2.45 in the map
    assert np.all((legs[:, 0] > 0.25 - 1e-6) & (legs[:, 0] < 0.30 + 1e-6))
    assert np.all((np.abs(legs[:, 1]) > 0.40 - 1e-6) & (np.abs(legs[:, 1]) < 0.45 + 1e-6))


def test_depth_sees_a_person(tmp_path):
    sim = sim_for(tmp_path, HALL, **QUIET)
    sim.world.add_person(SimPerson("p", 1.2, 0.0, math.pi, "standing"))
    pts = sim.depth_frame().to_point_cloud().points
    body = pts[pts[:, 2] > 0.01]
    assert len(body) > 100
    assert body[:, 0].min() >= 1.2 - 0.13 - 0.061


def test_determinism_and_seed(tmp_path):
    def run(seed):
        sim = sim_for(tmp_path, BOX, seed=seed)
        sim.set_velocity_command(0.2, 0.3)
        out = []
        for _ in range(10):
            sim.step(0.1)
            out.append((sim.scan().ranges, sim.depth_frame().depth, sim.odometry().pose.as_tuple()))
        return out

    a, b, c = run(7), run(7), run(8)
    for (ra, da, oa), (rb, db, ob) in zip(a, b):
        assert np.array_equal(ra, rb) and np.array_equal(da, db) and oa == ob
    assert not np.array_equal(a[-1][0], c[-1][0]) and a[-1][2] != c[-1][2]


def test_scan_and_frame_metadata(tmp_path):
    sim = sim_for(tmp_path, BOX)
    cfg = load_config()
    sim.step(0.5)
    scan, frame = sim.scan(), sim.depth_frame()
    assert scan.stamp == frame.stamp == pytest.approx(0.5)
    assert scan.mount == cfg.lidar.mount.pose() and frame.mount == cfg.camera.mount.pose()
    assert (scan.range_min, scan.range_max) == (cfg.lidar.range_min, cfg.lidar.range_max)
    finite = scan.ranges[np.isfinite(scan.ranges)]
    assert finite.min() >= cfg.lidar.range_min and finite.max() <= cfg.lidar.range_max
    assert frame.depth.dtype == np.float32 and frame.depth.max() <= cfg.camera.range_max * 1.1


def test_wall_grid_cast_matches_dense_sampling():
    rng = np.random.default_rng(0)
    occ = rng.random((60, 80)) < 0.01
    grid = WallGrid(occ, 0.05, (-1.0, -2.0))
    x0, y0 = 0.987, -0.543
    occ[int((y0 + 2.0) / 0.05), int((x0 + 1.0) / 0.05)] = False
    a = rng.uniform(-math.pi, math.pi, 120)
    got = grid.first_hit(x0, y0, np.cos(a), np.sin(a), 3.0)
    ts = np.arange(0.0, 3.0, 2e-4)
    for i in range(len(a)):
        c = np.floor((x0 + ts * math.cos(a[i]) + 1.0) / 0.05).astype(int)
        r = np.floor((y0 + ts * math.sin(a[i]) + 2.0) / 0.05).astype(int)
        inside = (r >= 0) & (r < 60) & (c >= 0) & (c < 80)
        hit = np.zeros(len(ts), bool)
        hit[inside] = occ[r[inside], c[inside]]
        leaves = np.argmin(inside) if not inside.all() else len(ts)
        first = int(np.argmax(hit))
        expected = ts[first] if hit.any() and first < leaves else np.inf
        assert got[i] == pytest.approx(expected, abs=3e-4), i


def test_bearing_culling_keeps_every_prism_hit():
    rng = np.random.default_rng(1)
    centres = rng.uniform(-4.0, 4.0, (40, 2))
    prisms = [(local_box(cx, cy, rng.uniform(-3, 3), -0.2, 0.3, -0.1, 0.4), 0.0, 1.0) for cx, cy in centres]
    ps = PrismSet.pack(prisms)
    a = np.linspace(-math.pi, math.pi, 720, endpoint=False)
    fan = RayFan(np.cos(a), np.sin(a))
    heading = 2.5
    dx, dy = np.cos(a + heading), np.sin(a + heading)
    everything = (np.repeat(np.arange(720), len(ps)), np.tile(np.arange(len(ps)), 720))
    culled = fan.pairs(ps, 0.3, -0.2, heading, 6.0)
    assert len(culled[0]) < len(everything[0]) / 5
    dense = prism_hits(ps, (0.3, -0.2, 0.5), dx, dy, None, 6.0, everything)
    assert np.isfinite(dense).sum() > 100
    assert np.array_equal(prism_hits(ps, (0.3, -0.2, 0.5), dx, dy, None, 6.0, culled), dense)


def test_sensor_jobs_render_the_world_as_it_was_when_taken(tmp_path):
    # the runtime casts the rays in a worker thread while the world moves on: a job reads only its snapshot
    sim, twin = sim_for(tmp_path, BOX), sim_for(tmp_path, BOX)
    for s in (sim, twin):
        s.set_truth(Pose2D(1.0, 1.5, 0.0))
        s.world.add_person(SimPerson("p", 2.5, 1.5, 0.0, "standing"))
    scan_job, depth_job = sim.scan_job(), sim.depth_job()
    sim.world.move_person("p", 2.5, 1.5, theta=math.pi / 2, posture="lying")
    sim.set_velocity_command(0.3, 0.5)
    sim.step(0.2)
    scan, frame = scan_job(), depth_job()
    expected_scan, expected_frame = twin.scan(), twin.depth_frame()  # the same noise draws, the unmoved world
    assert scan.stamp == expected_scan.stamp and np.array_equal(scan.ranges, expected_scan.ranges, equal_nan=True)
    assert np.array_equal(frame.depth, expected_frame.depth)
    assert not np.array_equal(sim.scan().ranges, scan.ranges, equal_nan=True)  # the world did move


def test_a_sensor_job_says_when_it_only_draws_noise_on_the_still_render(tmp_path):
    # the device loop runs such a job inline instead of handing it to a worker thread: only new views cast rays
    sim = sim_for(tmp_path, BOX)
    first = sim.scan_job(), sim.depth_job()
    assert [job.still for job in first] == [False, False]
    [job() for job in first]
    again = sim.scan_job(), sim.depth_job()
    assert [job.still for job in again] == [True, True]
    assert not np.array_equal(again[0]().ranges, sim.scan().ranges, equal_nan=True)  # fresh noise on each
    sim.world.add_person(SimPerson("p", 2.5, 1.5, 0.0, "standing"))  # something the rays can hit moved
    assert [job.still for job in (sim.scan_job(), sim.depth_job())] == [False, False]
