"""Approach planner (paper §IV): search areas per posture, the four costs, the one-shot wavefront, hysteresis."""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest
from pydantic import ValidationError

from mobika_server.config import PACKAGE_ROOT
from mobika_server.geometry import wrap_angle
from mobika_server.mapping.costmap import LayeredCostmap
from mobika_server.mapping.costmap_grid import (
    INSCRIBED,
    LETHAL,
    NO_INFORMATION,
    Costmap,
)
from mobika_server.mapping.map_io import load_map
from mobika_server.messages import Pose2D
from mobika_server.planning.approach import (
    NO_FREE_CELL,
    NO_REACHABLE_CELL,
    ROBOT_OUTSIDE,
    ApproachConfig,
    ApproachPlan,
    ApproachTracker,
    plan_approach,
)
from mobika_server.planning.wavefront import path_lengths

RES = 0.05
CFG = ApproachConfig(visibility=False)  # the paper's four terms; the line of sight: test_approach_visibility.py
CARE_HOME = PACKAGE_ROOT / "config" / "worlds" / "care_home.yaml"
_spec = importlib.util.spec_from_file_location("approach_bench", PACKAGE_ROOT / "bench" / "approach_bench.py")
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


def flat(width: float = 6.0, height: float = 6.0) -> Costmap:
    """An empty costmap of width × height [m] at 5 cm, origin (0, 0)."""
    return Costmap(np.zeros((round(height / RES), round(width / RES)), dtype=np.uint8), RES, (0.0, 0.0))


def block(costmap: Costmap, x0: float, x1: float, y0: float, y1: float, value: int = LETHAL) -> None:
    """Set the cells whose centres lie in [x0, x1] × [y0, y1] [m] to ``value``."""
    rows, cols = np.mgrid[0 : costmap.height, 0 : costmap.width]
    x, y = costmap.cell_to_world(rows, cols)
    costmap.data[(x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)] = value


def bearing(plan: ApproachPlan) -> tuple[float, float]:
    """Distance [m] of the goal from the person's centre and its bearing from the facing direction [deg]."""
    g, (cx, cy) = plan.goal, plan.center
    r = math.hypot(g.x - cx, g.y - cy)
    return r, math.degrees(wrap_angle(math.atan2(g.y - cy, g.x - cx) - plan.person.theta))


def assert_faces_center(plan: ApproachPlan) -> None:
    g, (cx, cy) = plan.goal, plan.center
    assert g.theta == pytest.approx(math.atan2(cy - g.y, cx - g.x), abs=1e-12)


def best_cell(plan: ApproachPlan) -> tuple[int, int] | None:
    return None if plan.best is None else (int(plan.rows[plan.best]), int(plan.cols[plan.best]))


@pytest.fixture(scope="module")
def care_home() -> Costmap:
    return LayeredCostmap(load_map(CARE_HOME), 0.25).global_costmap()


@pytest.mark.parametrize("robot", [Pose2D(0.5, 3.0), Pose2D(5.5, 3.0), Pose2D(3.0, 5.5), Pose2D(5.5, 0.5)])
def test_standing_goal_in_front_within_alpha1_at_range_and_facing(robot: Pose2D) -> None:
    plan = plan_approach(flat(), robot, Pose2D(3.0, 3.0, 0.4), "standing", CFG)
    r, alpha = bearing(plan)
    assert CFG.r_min - 1e-9 <= r <= CFG.r_max + 1e-9
    assert abs(alpha) <= CFG.alpha_front_deg / 2 + 1e-9
    assert np.all(np.abs(np.degrees(plan.alpha)) <= CFG.alpha_front_deg / 2 + 1e-9)
    assert_faces_center(plan)
    assert plan.reason is None and plan.reachable == plan.candidates == plan.area


@pytest.mark.parametrize("side_mean", [60.0, 90.0])
def test_sitting_goal_in_a_side_sector(side_mean: float) -> None:
    cfg = ApproachConfig(side_mean_deg=side_mean, visibility=False)
    plan = plan_approach(flat(), Pose2D(3.0, 0.5), Pose2D(3.0, 3.0, math.pi / 2), "sitting", cfg)
    r, alpha = bearing(plan)
    assert CFG.r_min - 1e-9 <= r <= CFG.r_max + 1e-9
    assert side_mean - 45.0 - 1e-9 <= abs(alpha) <= side_mean + 45.0 + 1e-9
    spans = np.abs(np.degrees(plan.alpha))
    assert spans.min() >= side_mean - 45.0 - 1e-9 and spans.max() <= side_mean + 45.0 + 1e-9
    assert_faces_center(plan)


def test_lying_goal_beside_the_upper_body() -> None:
    head = Pose2D(3.0, 3.0, 0.0)  # head at (3, 3), pointing +x: the feet lie towards −x
    plan = plan_approach(flat(), Pose2D(0.5, 5.5), head, "lying", CFG)
    assert plan.center == pytest.approx((3.0 - CFG.lying_offset, 3.0))
    r, alpha = bearing(plan)
    assert CFG.r_min - 1e-9 <= r <= CFG.r_max + 1e-9
    assert abs(abs(alpha) - CFG.lying_mean_deg) <= CFG.lying_alpha_deg / 2 + 1e-9
    along = plan.goal.x - plan.center[0]
    assert abs(along) <= CFG.r_max * math.sin(math.radians(CFG.lying_alpha_deg / 2)) + 1e-9
    assert plan.goal.y > 3.0  # the robot comes from +y, so it stays on that side of the body
    assert_faces_center(plan)


def test_occupied_and_unknown_cells_are_dropped_but_costly_free_cells_kept() -> None:
    costmap = flat()
    block(costmap, 3.3, 4.0, 2.5, 3.0, LETHAL)
    block(costmap, 3.3, 4.0, 3.0, 3.2, INSCRIBED)
    block(costmap, 3.3, 4.0, 3.2, 3.4, NO_INFORMATION)
    block(costmap, 3.3, 4.0, 3.4, 3.6, 252)
    plan = plan_approach(costmap, Pose2D(5.5, 3.0), Pose2D(3.0, 3.0, 0.0), "standing", CFG)
    values = costmap.data[plan.rows, plan.cols]
    assert plan.candidates < plan.area
    assert values.max() == 252 and not np.isin(values, [INSCRIBED, LETHAL, NO_INFORMATION]).any()
    assert costmap.cost_at(plan.goal.x, plan.goal.y) < INSCRIBED


def test_candidates_walled_off_are_dropped_by_the_one_shot_wavefront() -> None:
    costmap = flat()
    block(costmap, 3.45, 4.2, 2.0, 2.05)  # a closed box over the right half of the front sector
    block(costmap, 3.45, 4.2, 2.95, 3.0)
    block(costmap, 3.45, 3.5, 2.0, 3.0)
    block(costmap, 4.15, 4.2, 2.0, 3.0)
    plan = plan_approach(costmap, Pose2D(5.5, 1.0), Pose2D(3.0, 3.0, 0.0), "standing", CFG)
    boxed = (plan.x > 3.5) & (plan.x < 4.15) & (plan.y > 2.05) & (plan.y < 2.95)
    assert boxed.any() and not plan.reached[boxed].any() and np.isinf(plan.total[boxed]).all()
    assert plan.reached[~boxed].all()
    assert not ((3.5 < plan.goal.x < 4.15) and (2.05 < plan.goal.y < 2.95))


@pytest.mark.usefixtures("grid_search")
def test_wavefront_equals_scipy_on_the_whole_grid_when_paths_detour() -> None:
    costmap = flat(8.0, 8.0)
    block(costmap, 1.0, 7.0, 4.0, 4.1)  # a long wall between the robot and the person: the path goes round
    block(costmap, 6.9, 7.0, 4.0, 7.5)
    robot, person = Pose2D(4.0, 2.0), Pose2D(4.0, 6.0, -math.pi / 2)
    plan = plan_approach(costmap, robot, person, "standing", CFG)
    peer = plan_approach(costmap, robot, person, "standing", CFG, wavefront=bench.scipy_wavefront)
    assert plan.passes >= 2
    np.testing.assert_allclose(plan.path_length, peer.path_length, rtol=0, atol=1e-9)
    assert best_cell(plan) == best_cell(peer)
    assert plan.path_length[plan.best] > 2 * 3.0  # around the wall's west end, not through it


@pytest.mark.usefixtures("grid_search")
def test_wavefront_is_exact_on_random_grids() -> None:
    rng = np.random.default_rng(3)
    for _ in range(40):
        h, w = (int(v) for v in rng.integers(20, 70, size=2))
        free = rng.random((h, w)) > rng.uniform(0.0, 0.35)
        source = (int(rng.integers(h)), int(rng.integers(w)))
        rows, cols = (rng.integers(0, n, size=30) for n in (h, w))
        rows, cols = rows[free[rows, cols]], cols[free[rows, cols]]
        limit, slack = float(rng.uniform(10, 120)), float(rng.uniform(0, 6))
        ours = path_lengths(free, source, rows, cols, limit, slack).lengths
        ref = bench.scipy_wavefront(free, source, rows, cols, limit, slack).lengths
        np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-9)


@pytest.mark.parametrize(("robot_x", "left"), [(0.5, True), (5.5, False)])
def test_path_cost_picks_the_side_the_robot_comes_from(robot_x: float, left: bool) -> None:
    person = Pose2D(3.0, 3.0, math.pi / 2)  # sitting, facing +y: its left side is −x
    plan = plan_approach(flat(), Pose2D(robot_x, 3.0), person, "sitting", CFG)
    _, alpha = bearing(plan)
    assert (alpha > 0) == left
    assert (plan.goal.x < 3.0) == left


def test_cost_terms_equal_hand_computed_values() -> None:
    costmap = flat()
    costmap.data[:] = (np.arange(costmap.width) % 40).astype(np.uint8)[None, :]
    robot, person = Pose2D(1.0, 1.0), Pose2D(3.0, 3.0, 0.3)
    plan = plan_approach(costmap, robot, person, "standing", CFG)
    rr, rc = 20, 20  # the robot's cell
    for i in (0, plan.candidates // 3, plan.candidates - 1, plan.best):
        row, col = int(plan.rows[i]), int(plan.cols[i])
        x, y = (col + 0.5) * RES, (row + 0.5) * RES
        r = math.hypot(x - 3.0, y - 3.0)
        alpha = wrap_angle(math.atan2(y - 3.0, x - 3.0) - 0.3)
        dr, dc = abs(row - rr), abs(col - rc)
        octile = (max(dr, dc) - min(dr, dc) + math.sqrt(2.0) * min(dr, dc)) * RES
        assert (plan.x[i], plan.y[i]) == pytest.approx((x, y))
        assert plan.c_cm[i] == pytest.approx((col % 40) * CFG.m_cm)
        assert plan.c_dist[i] == pytest.approx(r * CFG.m_dist)
        assert plan.c_angle[i] == pytest.approx(abs(alpha) * CFG.m_angle)
        assert plan.c_path[i] == pytest.approx(octile * CFG.m_path)
        assert plan.total[i] == pytest.approx(plan.c_cm[i] + plan.c_path[i] + plan.c_dist[i] + plan.c_angle[i])
    assert plan.total[plan.best] == plan.total.min()


def test_preferred_distance_shifts_the_goal_radius() -> None:
    robot, person = Pose2D(0.5, 0.5), Pose2D(3.0, 3.0, -2.0)
    near, _ = bearing(plan_approach(flat(), robot, person, "standing", CFG))
    far, _ = bearing(plan_approach(flat(), robot, person, "standing", CFG, preferred_distance=0.8))
    assert near <= CFG.r_min + RES
    assert far == pytest.approx(0.8, abs=RES)
    plan = plan_approach(flat(), robot, person, "standing", CFG, preferred_distance=0.8)
    np.testing.assert_allclose(plan.c_dist, np.abs(plan.r - 0.8) * CFG.m_dist)
    everyone = ApproachConfig(preferred_distance=0.7, visibility=False)
    assert bearing(plan_approach(flat(), robot, person, "standing", everyone))[0] == pytest.approx(0.7, abs=RES)
    own = plan_approach(flat(), robot, person, "standing", everyone, preferred_distance=0.8)
    assert bearing(own)[0] == pytest.approx(0.8, abs=RES)


def test_no_free_cell_no_reachable_cell_and_robot_outside_have_clear_reasons() -> None:
    costmap = flat()
    block(costmap, 1.5, 4.5, 1.5, 4.5)
    plan = plan_approach(costmap, Pose2D(0.5, 0.5), Pose2D(3.0, 3.0), "standing", CFG)
    assert plan.goal is None and plan.reason == NO_FREE_CELL and plan.area > 0 and plan.candidates == 0
    caged = flat()
    block(caged, 0.0, 1.0, 0.95, 1.0)
    block(caged, 0.95, 1.0, 0.0, 1.0)
    plan = plan_approach(caged, Pose2D(0.3, 0.3), Pose2D(3.0, 3.0), "sitting", CFG)
    assert plan.goal is None and plan.reason == NO_REACHABLE_CELL and plan.candidates > 0 and plan.reachable == 0
    plan = plan_approach(flat(), Pose2D(-1.0, 3.0), Pose2D(3.0, 3.0), "standing", CFG)
    assert plan.goal is None and plan.reason == ROBOT_OUTSIDE


def test_bad_input_is_rejected() -> None:
    with pytest.raises(ValueError, match="posture"):
        plan_approach(flat(), Pose2D(0.5, 0.5), Pose2D(3.0, 3.0), "kneeling", CFG)
    with pytest.raises(ValueError, match="preferred_distance"):
        plan_approach(flat(), Pose2D(0.5, 0.5), Pose2D(3.0, 3.0), "standing", CFG, preferred_distance=-1.0)
    with pytest.raises(ValueError, match="finite"):
        plan_approach(flat(), Pose2D(math.nan, 0.5), Pose2D(3.0, 3.0), "standing", CFG)
    with pytest.raises(ValidationError):
        ApproachConfig(r_min=0.9, r_max=0.45)


def test_hysteresis_keeps_the_goal_across_near_equal_recomputes_and_switches_on_a_real_improvement() -> None:
    costmap, person = flat(), Pose2D(3.0, 3.0, math.pi / 2)  # sitting, facing +y; the robot comes from behind
    behind = [Pose2D(3.0 + dx, 5.5) for dx in (0.0, -0.04, 0.04, -0.02, 0.03)]
    flips = {best_cell(plan_approach(costmap, robot, person, "sitting", CFG)) for robot in behind}
    assert len(flips) == 2  # the two side sectors tie: without hysteresis the goal would flicker between them
    tracker = ApproachTracker(CFG)
    first = tracker.update(plan_approach(costmap, behind[0], person, "sitting", CFG))
    assert tracker.reason == "first goal"
    for robot in behind[1:]:
        assert tracker.update(plan_approach(costmap, robot, person, "sitting", CFG)) == first
        assert tracker.reason == "kept"
    side = 1.0 if first.x < 3.0 else -1.0  # drive round to the other side: its sector becomes clearly cheaper
    plan = plan_approach(costmap, Pose2D(3.0 + 2.5 * side, 3.0), person, "sitting", CFG)
    goal = tracker.update(plan)
    assert tracker.reason == "improved" and goal == plan.goal and (goal.x - 3.0) * side > 0


def test_tracker_drops_the_goal_when_it_becomes_invalid_or_the_person_moves() -> None:
    costmap, person = flat(), Pose2D(3.0, 3.0, 0.0)
    tracker = ApproachTracker(CFG)
    goal = tracker.update(plan_approach(costmap, Pose2D(5.5, 3.0), person, "standing", CFG))
    block(costmap, goal.x - 0.01, goal.x + 0.01, goal.y - 0.01, goal.y + 0.01)
    tracker.update(plan_approach(costmap, Pose2D(5.5, 3.0), person, "standing", CFG))
    assert tracker.reason == "held goal invalid" and (tracker.goal.x, tracker.goal.y) != (goal.x, goal.y)
    tracker.update(plan_approach(costmap, Pose2D(5.5, 3.0), Pose2D(3.5, 3.0, 0.0), "standing", CFG))
    assert tracker.reason == "person moved"
    tracker.update(plan_approach(costmap, Pose2D(5.5, 3.0), Pose2D(3.5, 3.0, 0.0), "sitting", CFG))
    assert tracker.reason == "person moved"
    assert tracker.update(plan_approach(costmap, Pose2D(-1.0, 3.0), person, "standing", CFG)) is None
    assert tracker.goal is None and tracker.reason == ROBOT_OUTSIDE


@pytest.mark.usefixtures("grid_search")
def test_care_home_residents_and_nurse(care_home: Costmap) -> None:
    robot = Pose2D(4.7, 5.3)  # in the corridor, by the lounge door
    nurse = plan_approach(care_home, robot, Pose2D(8.5, 4.95, 0.0), "standing", CFG)
    r, alpha = bearing(nurse)
    assert abs(alpha) <= 45.0 + 1e-9 and CFG.r_min - 1e-9 <= r <= CFG.r_max + 1e-9
    for x in (2.5, 3.5):  # Anna and Bernd on the sofa, facing +y
        plan = plan_approach(care_home, robot, Pose2D(x, 0.62, math.pi / 2), "sitting", CFG)
        r, alpha = bearing(plan)
        assert 15.0 - 1e-9 <= abs(alpha) <= 105.0 + 1e-9 and CFG.r_min - 1e-9 <= r <= CFG.r_max + 1e-9
        assert care_home.cost_at(plan.goal.x, plan.goal.y) < INSCRIBED and plan.candidates < plan.area
        assert_faces_center(plan)
    lying = plan_approach(care_home, Pose2D(1.5, 5.3), Pose2D(8.0, 8.0, 0.0), "lying", CFG)
    assert lying.goal is not None and abs(abs(bearing(lying)[1]) - 90.0) <= 30.0 + 1e-9


@pytest.mark.usefixtures("grid_search")
@pytest.mark.parametrize(
    ("robot", "person", "posture"),
    [
        (Pose2D(1.5, 5.3), Pose2D(8.5, 4.95, 0.0), "standing"),
        (Pose2D(6.5, 5.3), Pose2D(2.5, 0.62, math.pi / 2), "sitting"),
        (Pose2D(6.0, 3.6), Pose2D(11.6, 1.3, math.pi / 2), "sitting"),
        (Pose2D(1.5, 5.3), Pose2D(7.8, 8.0, 0.0), "lying"),
    ],
)
def test_paper_transcription_and_scipy_choose_the_same_cell(
    care_home: Costmap, robot: Pose2D, person: Pose2D, posture: str
) -> None:
    plan = plan_approach(care_home, robot, person, posture, CFG)
    peer = plan_approach(care_home, robot, person, posture, CFG, wavefront=bench.scipy_wavefront)
    cell, goal = bench.paper_plan(care_home, robot, person, posture, CFG)
    assert best_cell(plan) == best_cell(peer) == cell
    assert (plan.goal.x, plan.goal.y, plan.goal.theta) == pytest.approx(goal.as_tuple(), abs=1e-12)
    np.testing.assert_allclose(plan.path_length, peer.path_length, rtol=0, atol=1e-9)


def test_deterministic(care_home: Costmap) -> None:
    args = (care_home, Pose2D(6.0, 3.6), Pose2D(11.6, 1.3, math.pi / 2), "sitting", CFG)
    a, b = plan_approach(*args), plan_approach(*args)
    assert a.goal == b.goal and a.best == b.best
    np.testing.assert_array_equal(a.total, b.total)


def test_with_the_search_area_blocked_the_fallback_searches_all_round_but_never_behind() -> None:
    costmap, person = flat(), Pose2D(3.0, 3.0, 0.0)  # standing, facing +x
    block(costmap, 3.3, 4.2, 2.0, 4.0)  # a cupboard fills the whole front sector
    strict = plan_approach(costmap, Pose2D(0.5, 3.0), person, "standing", CFG, relax=False)
    assert strict.goal is None and not strict.relaxed
    plan = plan_approach(costmap, Pose2D(0.5, 3.0), person, "standing", CFG)
    assert plan.relaxed and plan.goal is not None
    r, alpha = bearing(plan)
    assert CFG.r_min - RES <= r <= CFG.fallback_r_max + RES and abs(alpha) <= CFG.fallback_max_bearing_deg + 1.0
    assert (np.abs(np.degrees(plan.alpha)) <= CFG.fallback_max_bearing_deg + 1e-6).all()  # never from behind
    off = ApproachConfig(visibility=False, fallback_r_max=0.0)
    assert plan_approach(costmap, Pose2D(0.5, 3.0), person, "standing", off).goal is None
    lying = plan_approach(costmap, Pose2D(0.5, 3.0), person, "lying", CFG)
    assert not lying.relaxed or (np.abs(np.degrees(lying.alpha)) > CFG.fallback_max_bearing_deg).any()
    with pytest.raises(ValidationError, match="fallback_r_max"):
        ApproachConfig(fallback_r_max=0.6)


def test_a_cheaper_cell_replaces_the_held_goal_only_after_switch_after_without_a_break() -> None:
    costmap, person, far = flat(), Pose2D(3.0, 3.0, 0.0), Pose2D(5.5, 3.0)
    tracker = ApproachTracker(CFG)
    goal = tracker.update(plan_approach(costmap, far, person, "standing", CFG), far, 0.0)
    level = plan_approach(costmap, far, person, "standing", CFG)
    block(costmap, goal.x - 0.01, goal.x + 0.01, goal.y - 0.01, goal.y + 0.01, 200)  # its cell gets dearer by 1.0
    dearer = plan_approach(costmap, far, person, "standing", CFG)
    half = 0.6 * CFG.switch_after
    assert tracker.update(dearer, far, 1.0) == goal  # cheaper cells for a moment (a recompute's noise): kept
    assert tracker.update(level, far, 1.0 + half) == goal and tracker.reason == "kept"  # the break
    assert tracker.update(dearer, far, 1.0 + 2 * half) == goal  # found again: the wait starts afresh
    assert tracker.update(dearer, far, 1.0 + 3 * half) == goal and tracker.reason.startswith("kept (a cheaper")
    moved = tracker.update(dearer, far, 1.0 + 2 * half + CFG.switch_after)
    assert tracker.reason == "improved" and (moved.x, moved.y) != (goal.x, goal.y)


def test_near_its_goal_the_tracker_locks_it_and_holds_a_cell_that_flickers_unusable() -> None:
    costmap, person = flat(), Pose2D(3.0, 3.0, 0.0)
    tracker = ApproachTracker(CFG)
    goal = tracker.update(plan_approach(costmap, Pose2D(5.5, 3.0), person, "standing", CFG), Pose2D(5.5, 3.0), 0.0)
    block(costmap, goal.x - 0.01, goal.x + 0.01, goal.y - 0.01, goal.y + 0.01, 200)  # its cell gets dearer by 1.0
    far, near = Pose2D(5.5, 3.0), Pose2D(goal.x + 0.2, goal.y + 0.1)  # near: within lock_distance
    plan = plan_approach(costmap, near, person, "standing", CFG)
    assert (plan.goal.x, plan.goal.y) != (goal.x, goal.y)
    assert tracker.update(plan, near, 0.1) == goal and tracker.reason == "locked"
    away = ApproachTracker(CFG)
    away.update(plan_approach(flat(), far, person, "standing", CFG), far, 0.0)
    dearer = plan_approach(costmap, far, person, "standing", CFG)
    assert away.update(dearer, far, 0.1) == goal and away.reason.startswith("kept (a cheaper cell")
    assert away.update(dearer, far, 0.1 + CFG.switch_after) != goal  # cheaper cells all along switch_after: improved
    assert away.reason == "improved"
    block(costmap, goal.x - 0.01, goal.x + 0.01, goal.y - 0.01, goal.y + 0.01)  # a mark flickers onto the cell
    flicker = plan_approach(costmap, near, person, "standing", CFG)
    assert tracker.update(flicker, near, 0.2) == goal and tracker.reason == "held goal briefly unusable"
    assert tracker.update(flicker, near, 0.2 + CFG.hold_invalid - 0.05) == goal
    moved = tracker.update(flicker, near, 0.2 + CFG.hold_invalid + 0.05)
    assert tracker.reason == "held goal invalid" and (moved.x, moved.y) != (goal.x, goal.y)


def test_a_robot_on_an_inscribed_cell_beside_the_bed_still_finds_a_goal() -> None:
    """Issue 12's fall 10: the robot beside the bed and the person's marks stood on an inscribed cell whose neighbours
    were inscribed too; the wavefront must leave through them (not through lethal cells) to reach the candidates."""
    costmap, person = flat(), Pose2D(3.0, 3.0, 0.0)  # lying along +x
    block(costmap, 1.5, 4.5, 3.55, 4.5)  # the bed, north of her
    block(costmap, 1.5, 4.5, 3.3, 3.55, INSCRIBED)  # its inscribed band, up to the bed
    robot = Pose2D(2.4, 3.4)  # in the band, 0.15 m from free space
    rr, rc = (int(v) for v in costmap.world_to_cell(robot.x, robot.y))
    assert (costmap.data[rr - 1 : rr + 2, rc - 1 : rc + 2] == INSCRIBED).all()
    stuck = plan_approach(costmap, robot, person, "lying", ApproachConfig(visibility=False, start_escape=0.0))
    assert stuck.goal is None and stuck.reason == NO_REACHABLE_CELL
    plan = plan_approach(costmap, robot, person, "lying", CFG)
    assert plan.goal is not None and costmap.cost_at(plan.goal.x, plan.goal.y) < INSCRIBED
    assert plan.c_path[plan.best] / CFG.m_path < 2.0  # the short way out of the band, not around the bed
    walled = flat()
    block(walled, 1.5, 4.5, 3.55, 4.5)
    block(walled, 1.5, 4.5, 3.3, 3.55)  # the band is lethal: no way out through it
    assert plan_approach(walled, robot, person, "lying", CFG).goal is None
    marked = flat()
    block(marked, 1.5, 4.5, 3.55, 4.5)
    block(marked, 1.5, 4.5, 3.3, 3.55, INSCRIBED)
    marked.data[rr, rc] = LETHAL  # a lethal mark on its own cell
    assert plan_approach(marked, robot, person, "lying", CFG).goal is None  # as the global planner: no escape


def test_far_from_its_goal_the_tracker_hands_on_a_goal_that_turns_unusable_at_once() -> None:
    """The hold of a flickering cell is for the last approach (issue 11's sofa pocket); from afar, keeping a cell
    through flicker kept a goal chosen 5 m away all the way (a sofa approached at 25° instead of 0-2°)."""
    costmap, person = flat(), Pose2D(3.0, 3.0, 0.0)
    far = Pose2D(5.5, 3.0)
    tracker = ApproachTracker(CFG)
    goal = tracker.update(plan_approach(costmap, far, person, "standing", CFG), far, 0.0)
    block(costmap, goal.x - 0.01, goal.x + 0.01, goal.y - 0.01, goal.y + 0.01)  # a mark flickers onto the cell
    moved = tracker.update(plan_approach(costmap, far, person, "standing", CFG), far, 0.1)
    assert tracker.reason == "held goal invalid" and (moved.x, moved.y) != (goal.x, goal.y)
