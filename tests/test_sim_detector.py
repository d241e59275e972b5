"""The camera detector model: line of sight, field of view and range, rates of misses, phantoms, id switches."""

import math

import numpy as np
import pytest
from pydantic import ValidationError

from mobika_server.errors import WorldError
from mobika_server.messages import Pose2D
from mobika_server.sim.detector import SimDetector, SimDetectorConfig
from mobika_server.sim.entities import SimObject, SimPerson
from mobika_server.sim.shapes import local_box
from mobika_server.sim.world import World, wall_grid

ROBOT = Pose2D(1.0, 5.0, 0.0)  # facing +x along y = 5
QUIET = {"false_positive_rate": 0.0, "id_switch_rate": 0.0, "posture_error_rate": 0.0, "far_detection": 1.0}


def room(walls=(), objects=(), persons=()) -> World:
    """A 12 x 10 m room with an outer wall and the given inner walls."""
    outer = ([(0.0, 0.0), (12.0, 0.0), (12.0, 10.0), (0.0, 10.0), (0.0, 0.0)], 0.1)
    return World(wall_grid((-0.5, -0.5, 12.5, 10.5), [outer, *walls]), objects, persons)


def detector(world: World, seed: int = 3, **options) -> SimDetector:
    return SimDetector(world, SimDetectorConfig(**{**QUIET, **options}), np.random.default_rng(seed))


def run(det: SimDetector, batches: int, robot: Pose2D = ROBOT, period: float = 0.2) -> list[list[dict]]:
    return [det.batch(robot, k * period)["persons"] for k in range(batches)]


def ids(reports: list[list[dict]]) -> list[str]:
    return [p["id"] for batch in reports for p in batch]


def test_a_person_behind_a_wall_is_never_reported() -> None:
    wall = ([(3.0, 0.0), (3.0, 10.0)], 0.1)
    world = room([wall], persons=[SimPerson("anna", 4.5, 5.0, math.pi, "standing")])
    assert ids(run(detector(world, miss_rate=0.0), 300)) == []
    open_world = room(persons=[SimPerson("anna", 4.5, 5.0, math.pi, "standing")])
    assert len(ids(run(detector(open_world, miss_rate=0.0), 50))) == 50


def test_a_one_cell_diagonal_wall_hides_the_person_from_every_side_and_range() -> None:
    # a wall drawn at 45 deg in a real map is one cell thick: its cells meet at their corners only, and sampling
    # each sight line every half cell let 217 of 300 of these views through
    from mobika_server.mapping.grid import FREE, OCCUPIED, OccupancyGrid
    from mobika_server.sim.visibility import View, Visibility

    data = np.full((200, 200), FREE, dtype=np.int8)
    data[np.arange(200), np.arange(200)] = OCCUPIED
    grid = OccupancyGrid(data, 0.05, (0.0, 0.0, 0.0))
    rng = np.random.default_rng(0)
    views = 0
    for _ in range(300):
        px = rng.uniform(2.0, 8.0)
        py = px - rng.uniform(0.3, 1.0)  # below the diagonal, 0.2-0.7 m from it
        cx, cy = px - 1.5, py + 1.5 + rng.uniform(-0.5, 0.5)  # the camera above it
        if cy - cx < 0.2:
            continue
        world = World(grid, (), (SimPerson("anna", px, py, rng.uniform(-math.pi, math.pi), "standing"),))
        _, visible = Visibility(world).observe(View(cx, cy, 1.0, math.atan2(py - cy, px - cx), 1.0, 0.1, 10.0))
        views += 1
        assert visible[0] == 0.0, (px, py, cx, cy)
    assert views > 250


def test_in_view_in_open_space_reported_at_the_configured_rate() -> None:
    world = room(persons=[SimPerson("anna", 4.0, 5.0, math.pi, "sitting")])
    det = detector(world, miss_rate=0.1, far_detection=0.5)
    view, cam = det.camera.views(ROBOT)[0]
    dist, visible = det.camera.visibility.observe(view)
    assert visible[0] == 1.0
    expected = 0.9 * (1.0 - 0.5 * (dist[0] - cam.range_min) / (cam.range_max - cam.range_min))
    n = 4000
    rate = len(ids(run(det, n))) / n
    assert abs(rate - expected) < 4 * math.sqrt(expected * (1 - expected) / n), (rate, expected)


def test_position_noise_grows_with_range() -> None:
    def spread(x: float) -> float:
        world = room(persons=[SimPerson("anna", x, 5.0, 0.0, "standing")])
        det = detector(world, miss_rate=0.0, position_noise=0.02, position_noise_per_m=0.05)
        xs = np.array([p["x"] for batch in run(det, 800) for p in batch])
        return float(xs.std())

    near, far = spread(2.0), spread(6.5)
    assert abs(near - (0.02 + 0.05 * 0.88)) < 0.01 and abs(far - (0.02 + 0.05 * 5.38)) < 0.03, (near, far)


def test_a_person_hidden_behind_another_is_not_reported() -> None:
    front, back = SimPerson("front", 3.5, 5.0, math.pi, "standing"), SimPerson("back", 5.5, 5.0, math.pi, "standing")
    det = detector(room(persons=[front, back]), miss_rate=0.0)
    _, visible = det.camera.visibility.observe(det.camera.views(ROBOT)[0][0])
    assert visible[0] == 1.0 and visible[1] < 0.3, visible
    assert set(ids(run(det, 200))) == {"front"}
    aside = SimPerson("back", 5.5, 6.0, math.pi, "standing")
    assert set(ids(run(detector(room(persons=[front, aside]), miss_rate=0.0), 50))) == {"front", "back"}


def test_tall_furniture_hides_and_a_low_table_does_not() -> None:
    person = SimPerson("anna", 5.0, 5.0, math.pi, "standing")
    cabinet = SimObject("cabinet", "cabinet", [local_box(3.5, 5.0, 0.0, -0.3, 0.3, -0.6, 0.6)], 0.0, 2.0)
    table = SimObject("table", "table", [local_box(3.5, 5.0, 0.0, -0.3, 0.3, -0.6, 0.6)], 0.68, 0.72)
    hidden = detector(room(objects=[cabinet], persons=[person]), miss_rate=0.0)
    assert ids(run(hidden, 200)) == []
    seen = detector(room(objects=[table], persons=[person]), miss_rate=0.0, far_detection=1.0)
    _, visible = seen.camera.visibility.observe(seen.camera.views(ROBOT)[0][0])
    assert 0.3 <= visible[0] < 1.0, visible  # the table top hides the body's points just behind it
    n, expected = 2000, visible[0]
    rate = len(ids(run(seen, n))) / n
    assert abs(rate - expected) < 4 * math.sqrt(expected * (1 - expected) / n), (rate, expected)


def test_out_of_the_field_of_view_or_the_range_is_not_reported() -> None:
    persons = [
        SimPerson("behind", 0.2, 5.0, 0.0, "standing"),  # 0.92 m behind the camera
        SimPerson("aside", 2.0, 7.5, 0.0, "standing"),  # 68 deg off the axis, outside 90 deg
        SimPerson("far", 7.9, 5.0, math.pi, "standing"),  # 6.78 m, beyond range_max 6 m
        SimPerson("close", 1.45, 5.25, math.pi, "standing"),  # 0.41 m, nearer than range_min 0.5 m
        SimPerson("seen", 4.0, 4.0, math.pi, "standing"),
    ]
    assert set(ids(run(detector(room(persons=persons), miss_rate=0.0), 100))) == {"seen"}
    wide = detector(room(persons=persons), miss_rate=0.0, robot_camera={"hfov_deg": 360.0, "range_max": 8.0,
                                                                         "range_min": 0.2})
    assert set(ids(run(wide, 100))) == {"behind", "aside", "far", "close", "seen"}


def test_a_room_camera_sees_what_the_robot_cannot() -> None:
    wall = ([(3.0, 0.0), (3.0, 10.0)], 0.1)
    world = room([wall], persons=[SimPerson("anna", 6.0, 5.0, math.pi, "standing")])
    cams = [{"name": "hall", "x": 10.0, "y": 9.0, "yaw_deg": -135.0, "hfov_deg": 100.0}]
    assert len(ids(run(detector(world, miss_rate=0.0, room_cameras=cams), 40))) == 40
    only_room = detector(world, miss_rate=0.0, room_cameras=cams, robot_camera={"enabled": False})
    assert len(ids(run(only_room, 40, robot=Pose2D(6.0, 3.0, math.pi / 2)))) == 40


def test_false_positives_at_their_rate_in_plausible_spots() -> None:
    n, rate = 3000, 0.1
    reports = run(detector(room(), false_positive_rate=rate), n)
    phantoms = [p for batch in reports for p in batch]
    assert all(len(batch) <= 1 for batch in reports)
    assert abs(len(phantoms) / n - rate) < 4 * math.sqrt(rate * (1 - rate) / n), len(phantoms)
    for p in phantoms:
        r, bearing = math.hypot(p["x"] - 1.12, p["y"] - 5.0), math.atan2(p["y"] - 5.0, p["x"] - 1.12)
        assert 0.5 <= r <= 6.0 and abs(bearing) <= math.pi / 4 + 1e-9 and 0.0 < p["x"] < 12.0 - 0.3, p
        assert p["posture"] in ("standing", "sitting") and p["id"].startswith("phantom-")
    assert len({p["id"] for p in phantoms}) == len(phantoms)


def test_id_switches_at_their_rate_and_held_until_reidentified() -> None:
    world = room(persons=[SimPerson("anna", 4.0, 5.0, math.pi, "standing")])
    n, rate = 4000, 0.05
    got = ids(run(detector(world, miss_rate=0.0, id_switch_rate=rate, id_switch_duration=0.01), n))
    switched = [i for i in got if i != "anna"]
    assert len(got) == n and len(set(switched)) == len(switched)
    assert abs(len(switched) / n - rate) < 4 * math.sqrt(rate * (1 - rate) / n), len(switched)
    held = ids(run(detector(world, miss_rate=0.0, id_switch_rate=0.2, id_switch_duration=1.0), 400))
    first = next(k for k, i in enumerate(held) if i != "anna")
    assert held[first:first + 5] == [held[first]] * 5 and held[first].startswith("anna~")


def test_posture_errors_swap_sitting_and_standing_at_their_rate() -> None:
    world = room(persons=[SimPerson("anna", 4.0, 5.0, math.pi, "standing")])
    n, rate = 3000, 0.05
    postures = [p["posture"] for b in run(detector(world, miss_rate=0.0, posture_error_rate=rate), n) for p in b]
    assert set(postures) == {"standing", "sitting"}
    share = postures.count("sitting") / n
    assert abs(share - rate) < 4 * math.sqrt(rate * (1 - rate) / n), share


def test_a_lying_person_in_bed_is_seen_on_the_mattress_and_reported_by_the_head() -> None:
    bed = [SimObject("bed/mattress", "bed", [local_box(4.0, 5.0, 0.0, -1.0, 1.0, -0.45, 0.45)], 0.35, 0.6),
           SimObject("bed/legs", "bed", [local_box(4.0, 5.0, 0.0, -1.0, -0.9, -0.45, -0.35)], 0.0, 0.35)]
    world = room(objects=bed, persons=[SimPerson("dora", 4.0, 5.0, math.pi / 2, "lying")])
    reports = run(detector(world, miss_rate=0.0), 30)
    assert len(ids(reports)) == 30
    assert all(abs(p["y"] - 5.75) < 0.2 and p["posture"] == "lying" for b in reports for p in b)


def test_a_lying_person_is_seen_from_beside_the_chest_when_the_body_centre_is_out_of_view() -> None:
    # the arena's east fall: the robot settled 0.66 m from Bernd's chest facing it, his body's centre 66 deg off
    # its axis (half the FOV: 45 deg); judged by the centre he was never in view there and the approach lost him
    world = room(persons=[SimPerson("bernd", 5.0, 5.0, math.pi / 2, "lying")])
    beside = Pose2D(4.43, 5.07, math.radians(48.0))
    reports = run(detector(world, miss_rate=0.0), 30, robot=beside)
    assert len(ids(reports)) >= 25 and all(p["posture"] == "lying" for b in reports for p in b)
    away = Pose2D(4.43, 5.07, math.radians(-132.0))
    assert ids(run(detector(world, miss_rate=0.0), 30, robot=away)) == []


def test_the_same_seed_gives_the_same_batches() -> None:
    def batches(seed: int) -> list:
        world = room(persons=[SimPerson("anna", 4.0, 5.0, math.pi, "standing"),
                              SimPerson("bernd", 5.0, 4.0, 0.0, "sitting")])
        det = detector(world, seed, false_positive_rate=0.1, id_switch_rate=0.05, posture_error_rate=0.05)
        return run(det, 200)

    assert batches(5) == batches(5)
    assert batches(5) != batches(6)


def test_options_are_validated() -> None:
    with pytest.raises(ValidationError, match="range_min"):
        SimDetectorConfig(robot_camera={"range_min": 6.0, "range_max": 5.0})
    with pytest.raises(ValidationError, match="room_cameras"):
        SimDetectorConfig(robot_camera={"enabled": False})
    with pytest.raises(ValidationError, match="hfov_deg"):
        SimDetectorConfig(robot_camera={"hfov_deg": 400})
    with pytest.raises(ValidationError, match="model"):
        SimDetectorConfig(model="psychic")
    with pytest.raises(WorldError, match="'hall'.*wall"):
        detector(room(), room_cameras=[{"name": "hall", "x": 0.0, "y": 5.0}])
    assert SimDetectorConfig().model == "camera"
