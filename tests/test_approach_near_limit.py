"""The approach keeps the person beyond the robot camera's near limit and its goal clear of the pillars' edges:
the turtlebot3 arena's resident by the east wall between two pillars is reached and stays in view (issue 24)."""

import math

import numpy as np
from conftest import WORLDS

from mobika_server.config import parse_config
from mobika_server.evaluation import approach
from mobika_server.evaluation.harness import EvalRobot
from mobika_server.mapping.costmap_grid import LETHAL, Costmap
from mobika_server.mapping.map_io import load_map
from mobika_server.messages import Pose2D
from mobika_server.planning.approach import ApproachConfig, near_blocked, plan_approach
from mobika_server.tasks.approach import approach_config

NEAR = 0.12 + 0.5  # [m] the simulated robot camera: mount 0.12 m ahead of the centre, range_min 0.5 m


def test_near_limit_from_the_simulated_camera_else_none() -> None:
    assert approach_config(parse_config('[sim]\n[sim.detector]\nmodel = "camera"\n')).detector_near == NEAR
    assert approach_config(parse_config('[sim]\n[sim.detector]\nmodel = "omniscient"\n')).detector_near == 0.0
    assert approach_config(parse_config("[sim]\n[approach]\ndetector_near = 0.3\n")).detector_near == 0.3
    real = parse_config('[lidar]\nbackend = "none"\n[camera]\nbackend = "none"\n')  # no [sim]: a real detector
    assert approach_config(real).detector_near == 0.0


def test_goal_cells_beyond_the_near_limit_and_clear_of_obstacle_edges() -> None:
    data = np.zeros((60, 60), dtype=np.uint8)
    data[28:31, 44:47] = LETHAL  # a pillar ahead of the person, 0.15 m square
    costmap = Costmap(data, 0.05, (-1.5, -1.5))
    person, robot = Pose2D(0.0, 0.0, 0.0), Pose2D(1.2, 1.0, 0.0)
    walls = data == LETHAL
    wx, wy = costmap.cell_to_world(*np.nonzero(walls))

    def usable(plan) -> tuple[np.ndarray, np.ndarray]:
        ok = np.isfinite(plan.total)
        dx = np.maximum(np.abs(plan.x[ok, None] - wx[None]) - 0.025, 0.0)
        dy = np.maximum(np.abs(plan.y[ok, None] - wy[None]) - 0.025, 0.0)
        return np.hypot(plan.x[ok], plan.y[ok]), np.sqrt(dx * dx + dy * dy).min(axis=1)

    plain = plan_approach(costmap, robot, person, "standing", ApproachConfig(), walls=walls, relax=False)
    r, edge = usable(plain)
    assert r.min() < NEAR and edge.min() < 0.3  # before: cells the camera cannot see from, and touching the pillar
    cfg = ApproachConfig(detector_near=NEAR)
    kept = plan_approach(costmap, robot, person, "standing", cfg, walls=walls, relax=False, clearance=0.3)
    r, edge = usable(kept)
    assert kept.goal is not None and r.min() >= NEAR + cfg.detector_margin - 1e-9 and edge.min() >= 0.3 - 1e-9


def _approach_east(overrides: str) -> dict:
    ev = EvalRobot(WORLDS / "turtlebot3_world.toml", 1, '[sim.detector]\nmodel = "camera"\n' + overrides)
    try:
        ev.place(Pose2D(-0.55, -0.55, 0.0))  # between the west pillars, looking east at her
        out = approach.approach_once(ev, "east", "front", 90.0, "test", 1)
        ev.run.advance(5.0)  # longer than [persons] timeout: still tracked only if the camera sees her from there
        out["tracked_after"] = ev.robot.persons.tracker.get("east", ev.robot.epoch_now()) is not None
        return out
    finally:
        ev.close()


def test_the_resident_between_two_pillars_is_reached_in_view_without_touching_a_pillar() -> None:
    f = _approach_east("")
    assert f["state"] == "succeeded" and f["collisions"] == 0, f
    assert NEAR <= f["distance_m"] <= 0.9 + 0.05 and f["line_of_sight"] and f["tracked_after"], f
    assert math.isclose(f["goal_error_m"], 0.0, abs_tol=0.05), f


def test_near_blocked_finds_exactly_the_cells_within_the_clearance_of_an_obstacle_edge() -> None:
    grid = load_map(WORLDS / "care_home.yaml")
    blocked = grid.data >= 50
    rng = np.random.default_rng(5)
    for clearance in (0.05, 0.25, 0.28, 0.3, 0.337):
        r0, c0 = int(rng.integers(0, grid.height - 40)), int(rng.integers(0, grid.width - 40))
        rows, cols = (a.ravel() for a in np.mgrid[r0:r0 + 40, c0:c0 + 40])
        br, bc = np.nonzero(blocked)
        dx = np.maximum(np.abs(cols[:, None] - bc[None, :]) * grid.resolution - 0.5 * grid.resolution, 0.0)
        dy = np.maximum(np.abs(rows[:, None] - br[None, :]) * grid.resolution - 0.5 * grid.resolution, 0.0)
        expected = (dx * dx + dy * dy).min(axis=1) < clearance * clearance - 1e-9  # every cell against every wall
        got = near_blocked(blocked, rows, cols, clearance, grid.resolution)
        assert expected.any() and not expected.all(), clearance  # the window holds both
        assert np.array_equal(got, expected), clearance
