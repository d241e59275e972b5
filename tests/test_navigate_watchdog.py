"""The navigate behaviour's overall progress watchdog and its goal-tolerance check, stepped with a fake controller."""

from __future__ import annotations

import math
from concurrent.futures import Future

import numpy as np

from mobika_server.mapping.costmap import CostmapConfig
from mobika_server.mapping.grid import OccupancyGrid
from mobika_server.messages import Pose2D, Twist
from mobika_server.navigation.config import NavigationConfig
from mobika_server.navigation.navigate import NavContext, NavigateBehaviour
from mobika_server.navigation.perception import CostmapUpdater
from mobika_server.planning.controller import (
    ControllerConfig,
    ControlResult,
    ProgressChecker,
)
from mobika_server.planning.global_planner import Path
from mobika_server.tasks.manager import Outcome

DT = 0.1


class Circling:  # a scripted controller: what it commands does not matter here, only its state
    """Always 'following' at 0.3 m/s on a circle around the goal: moving (the progress checker is happy), never
    getting closer."""

    cfg = ControllerConfig()

    def __init__(self, state: str = "following") -> None:
        self.state = state

    def compute(self, pose, velocity, path, costmap, persons, dt) -> ControlResult:
        return ControlResult(Twist(0.3, 0.3), self.state, "fake")


def empty_room() -> CostmapUpdater:
    """A real costmap of an empty 8 x 8 m room."""
    grid = OccupancyGrid(np.zeros((160, 160), dtype=np.int8), 0.05, (-4.0, -4.0, 0.0))
    return CostmapUpdater(grid, 0.25, CostmapConfig())


COSTMAP = empty_room()


def planned(path_end: tuple[float, float]) -> Future:
    f: Future = Future()
    pts = np.array([[0.0, 0.0], path_end])
    f.set_result(Path(pts, np.zeros(2), float(np.hypot(*pts[1])), 0.0))
    return f


def run(behaviour: NavigateBehaviour, seconds: float, radius: float = 2.0, path_end=(2.0, 0.0)):
    """Step with the robot on a circle of ``radius`` [m] around the origin goal; the outcome and when it came."""
    recoveries = []
    for k in range(int(seconds / DT)):
        t = k * DT
        a = 0.15 * t
        pose = Pose2D(radius * math.cos(a), radius * math.sin(a), a + math.pi / 2)
        ctx = NavContext(pose, Twist(), "ok", False, COSTMAP, 0.25, DT, lambda s, g, keepout=(), current=None: planned(path_end))
        out = behaviour.step(t, ctx)
        if behaviour.recovery is not None and (not recoveries or recoveries[-1][1] != behaviour.recovery.name):
            recoveries.append((t, behaviour.recovery.name))
        if isinstance(out, Outcome):
            return out, t, recoveries
    return None, seconds, recoveries


def test_no_progress_toward_the_goal_recovers_once_then_fails() -> None:
    cfg = NavigationConfig(watchdog_time=30.0)
    nav = NavigateBehaviour(Pose2D(0.0, 0.0, 0.0), cfg, Circling(), ProgressChecker(0.3, 12.0))
    out, t, recoveries = run(nav, 200.0)
    assert out is not None and out.state.value == "failed" and out.reason == "no progress"
    assert "no progress toward the goal for 30 s" in out.detail
    assert 60.0 <= t <= 75.0  # one watchdog period, a recovery, a second period
    assert len(recoveries) == 1 and 30.0 <= recoveries[0][0] <= 31.0


def test_a_robot_getting_closer_never_trips_the_watchdog() -> None:
    cfg = NavigationConfig(watchdog_time=5.0, watchdog_distance=0.1)
    nav = NavigateBehaviour(Pose2D(0.0, 0.0, 0.0), cfg, Circling(), ProgressChecker(0.3, 12.0))
    for k in range(300):  # 30 s spiralling in at 0.06 m/s
        r = 2.0 - 0.006 * k
        ctx = NavContext(Pose2D(r, 0.0, 0.0), Twist(), "ok", False, COSTMAP, 0.25, DT,
                         lambda s, g, keepout=(), current=None: planned((2.0, 0.0)))
        assert not isinstance(nav.step(k * DT, ctx), Outcome)


def test_arrived_at_a_plan_that_ends_away_from_the_goal_is_not_success() -> None:
    cfg = NavigationConfig()
    nav = NavigateBehaviour(Pose2D(0.0, 0.0, 0.0), cfg, Circling("arrived"), ProgressChecker(0.3, 12.0))
    out = None
    for k in range(5):  # the planner moved the goal 0.45 m (it was occupied); the robot arrives at the plan's end
        ctx = NavContext(Pose2D(0.45, 0.0, 0.0), Twist(), "ok", False, COSTMAP, 0.25, DT,
                         lambda s, g, keepout=(), current=None: planned((0.45, 0.0)))
        out = nav.step(k * DT, ctx)
        if isinstance(out, Outcome):
            break
    assert isinstance(out, Outcome) and out.state.value == "failed" and out.reason == "goal unreachable"
    assert "0.45 m from the goal" in out.detail


def arrive_short(nav: NavigateBehaviour, persons: list, steps: int) -> tuple[Outcome | None, int]:
    """Step a robot standing at a plan's end 0.45 m short of the goal (the planner moved the occupied goal)."""
    for k in range(steps):
        ctx = NavContext(Pose2D(0.45, 0.0, 0.0), Twist(), "ok", False, COSTMAP, 0.25, DT,
                         lambda s, g, keepout=(), current=None: planned((0.45, 0.0)), persons=list(persons))
        out = nav.step(k * DT, ctx)
        if isinstance(out, Outcome):
            return out, k
    return None, steps


def test_arrived_short_of_the_goal_plans_once_afresh_and_waits_for_a_person_standing_on_it() -> None:
    cfg = NavigationConfig(person_give_up=3.0)
    alone = NavigateBehaviour(Pose2D(0.0, 0.0, 0.0), cfg, Circling("arrived"), ProgressChecker(0.3, 12.0))
    out, k = arrive_short(alone, [], 10)
    assert out is not None and out.reason == "goal unreachable" and k >= 2  # a fresh plan first, then the failure
    waiting = NavigateBehaviour(Pose2D(0.0, 0.0, 0.0), cfg, Circling("arrived"), ProgressChecker(0.3, 12.0))
    out, k = arrive_short(waiting, [(0.1, 0.05)], 100)
    assert out is not None and out.reason == "blocked by person"  # waited (counted), not 'goal unreachable'
    assert 2.5 <= k * DT <= 3.5 and waiting.persons.seconds >= 2.9
