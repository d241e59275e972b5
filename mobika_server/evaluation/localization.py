"""Localization scenarios of `mobika-server eval navigation`: seeded kidnaps, a lying person, a loaded loop."""

from __future__ import annotations

import asyncio
import math
from typing import Any

import numpy as np

from ..geometry import wrap_angle
from ..grid_transforms import distance_transform_edt
from ..mapping.costmap_grid import Costmap
from ..messages import Pose2D
from ..planning.global_planner import PlannerConfig
from ..sim.shapes import rasterise
from ..sim.world import SimPerson, World
from .harness import EvalRobot
from .world_goals import body_distance, reachable

FALSE_LOCK_M = 0.3  # [m] "ok" this far from the truth is a false lock
RELOCALIZED_M = 0.1  # [m] "ok" this close to the truth is a relocalization
KIDNAP_TIMEOUT = 40.0  # [s] robot time allowed per kidnap
PERSON_REACH = 0.9  # [m] from a person's reported (x, y) their body may reach (a lying one's 1.7 m: 0.85)
LYING_ID = "resident_lying"
LYING = SimPerson(LYING_ID, 9.7, 4.85, 0.0, "lying")  # in the corridor along its south wall, head east
LYING_GOALS = [  # beside the person (dwelling there), past them, and back beside them
    (Pose2D(8.9, 5.65, math.pi), 30.0), (Pose2D(13.5, 5.3, 0.0), 0.0), (Pose2D(10.6, 5.6, math.pi), 30.0),
    (Pose2D(1.5, 5.3, math.pi), 0.0),
]
LOADED_ROUTE = [Pose2D(4.7, 3.0, -math.pi / 2), Pose2D(7.0, 3.6, 0.0), Pose2D(13.5, 5.3, 0.0), Pose2D(1.5, 5.3, 0.0)]


def free_poses(world: World, clearance: float) -> np.ndarray:
    """(x, y) [m] of cells at least ``clearance`` [m] from walls and every object part (any height), and from every
    person's body (within PERSON_REACH of where they are: a robot set down inside a person is blind)."""
    g = world.structure
    occ = world.wall_mask().copy()
    rasterise(occ, g.resolution, g.origin[:2], [p for o in world.objects for p in o.polygons])
    free = distance_transform_edt(~occ) * g.resolution >= clearance
    rows, cols = np.nonzero(free)
    xs, ys = g.cell_to_world(rows, cols)
    clear = np.ones(len(xs), dtype=bool)
    for p in world.persons:
        clear &= np.hypot(xs - p.x, ys - p.y) >= clearance + PERSON_REACH
    return np.column_stack((xs[clear], ys[clear]))


def on_the_map(spots: np.ndarray, costmap: Costmap, planner: PlannerConfig, start: Pose2D) -> np.ndarray:
    """The ``spots`` (x, y) [m] in the mapped part of the building the robot can drive to from ``start`` (the
    planner's cost model on the static costmap): a robot carried off the map (beyond its unknown border, as around
    a ROS map's arena) cannot find itself on it."""
    part = reachable(costmap, start.x, start.y, planner)
    r, c = costmap.world_to_cell(spots[:, 0], spots[:, 1])
    inside = costmap.in_bounds(r, c)
    keep = np.zeros(len(spots), dtype=bool)
    keep[inside] = part[r[inside], c[inside]]
    return spots[keep]


def _error(ev: EvalRobot) -> float:
    p, t = ev.robot.pose(), ev.sim.truth()
    return math.hypot(p.x - t.x, p.y - t.y)


def kidnaps(
    world: Any, seed: int, count: int = 20, start: Pose2D = Pose2D(1.5, 5.3, 0.0), overrides: str = ""
) -> dict[str, Any]:
    """``count`` seeded kidnaps to random free poses and headings on the map, unannounced; the robot must find
    itself."""
    ev = EvalRobot(world, seed, overrides)
    rng = np.random.default_rng(seed + 900)
    try:
        spots = on_the_map(free_poses(ev.sim.world, 0.45), ev.robot.costmap.costmap.global_costmap(), ev.cfg.planner,
                           start)
        ev.place(start)
        times, false_locks, failures, searches = [], 0, [], []
        for _ in range(count):
            here = ev.sim.truth()
            while True:
                x, y = spots[rng.integers(len(spots))]
                if math.hypot(x - here.x, y - here.y) >= 2.0:
                    break
            ev.sim.set_truth(Pose2D(float(x), float(y), wrap_angle(float(rng.uniform(-math.pi, math.pi)))))
            t0, was_lost, done, false = ev.robot.now(), False, None, False
            while ev.robot.now() - t0 < KIDNAP_TIMEOUT:
                ev.run.advance(0.1)
                q, err, dt = ev.robot.localization.quality, _error(ev), ev.robot.now() - t0
                was_lost |= q == "lost"
                if q == "ok" and err > FALSE_LOCK_M and (was_lost or dt > 5.0):
                    false = True
                if q == "ok" and was_lost and err <= RELOCALIZED_M:
                    done = dt
                    break
            false_locks += false
            status = ev.robot.relocalization.status()
            if status["last_search_s"] is not None:
                searches.append(status["last_search_s"])
            if done is None:
                failures.append(status["message"])
                ev.robot.set_pose(ev.sim.truth())  # an operator's help, so that the next kidnap starts known
                ev.run.advance(1.0)
            else:
                times.append(done)
        return {
            "kidnaps": count,
            "relocalized": len(times),
            "time_p50_s": None if not times else round(float(np.percentile(times, 50)), 2),
            "time_max_s": None if not times else round(max(times), 2),
            "false_locks": false_locks,
            "search_wall_p50_s": None if not searches else round(float(np.percentile(searches, 50)), 3),
            "search_wall_max_s": None if not searches else round(max(searches), 3),
            "not_relocalized": failures,
        }
    finally:
        ev.close()


def lying_person(
    world: Any, seed: int, person: SimPerson | None = None, goals: list[tuple[Pose2D, float]] = LYING_GOALS,
    start: Pose2D = Pose2D(1.5, 5.3, 0.0), overrides: str = "",
) -> dict[str, Any]:
    """A person lies by the route (the care home's corridor, or the world's own ``person``); the robot drives to
    ``goals`` (pose, dwell [s]) beside and past them and waits there. Never over them: the robot's smallest
    clearance [m] to the body (truth) is measured, with the localization's quality and match all along."""
    ev = EvalRobot(world, seed, overrides)
    try:
        if person is None:
            person = LYING
            ev.sim.world.add_person(LYING)
        body = (person.x, person.y, person.theta)
        ev.place(start)
        seen = {"lost": 0, "min_inlier": 1.0, "min_consistency": 1.0, "samples": 0, "clearance": math.inf}
        radius = ev.cfg.robot.radius

        def watch() -> None:
            d = ev.robot.localization.diagnostics()
            seen["samples"] += 1
            seen["lost"] += d["quality"] == "lost"
            if d["inlier_fraction"] is not None:
                seen["min_inlier"] = min(seen["min_inlier"], d["inlier_fraction"])
            if d["consistency"] is not None:
                seen["min_consistency"] = min(seen["min_consistency"], d["consistency"])
            t = ev.sim.truth()
            seen["clearance"] = min(seen["clearance"], float(body_distance(t.x, t.y, body)) - radius)

        states, errors, failed = [], [], []
        for goal, dwell in goals:
            task = ev.navigate(goal, 120.0, every=0.1, on_tick=watch)
            states.append(task.state.value)
            if task.state.value != "succeeded":
                failed.append({"goal": [round(goal.x, 2), round(goal.y, 2)], "state": task.state.value,
                               "reason": task.reason})
            for _ in range(int(dwell / 0.1)):
                ev.run.advance(0.1)
                watch()
            errors.append(_error(ev))
        return {
            "person": [round(person.x, 2), round(person.y, 2)],
            "tasks": len(states),
            "succeeded": states.count("succeeded"),
            "lost_samples": seen["lost"],
            "samples": seen["samples"],
            "min_inlier_fraction": round(seen["min_inlier"], 3),
            "min_consistency": round(seen["min_consistency"], 3),
            "max_error_cm": round(max(errors) * 100, 1),
            "min_clearance_m": round(seen["clearance"], 3),
            "collisions": ev.sim.collisions,
            "failed": failed,
        }
    finally:
        ev.close()


async def _stalls(loop: Any, rng: np.random.Generator, log: list[float]) -> None:
    """A CPU hog on the event loop: every 0.3-1.5 s it holds the loop for 50-420 ms (virtual time jumps)."""
    while True:
        await asyncio.sleep(float(rng.uniform(0.3, 1.5)))
        stall = float(rng.uniform(0.05, 0.42))
        loop.advance(stall)
        log.append(stall)


def loaded_loop(world: Any, seed: int) -> dict[str, Any]:
    """A route at time_scale 3 while a hog stalls the event loop for up to 420 ms (1.26 s of robot time)."""
    ev = EvalRobot(world, seed, server="time_scale = 3.0")
    try:
        ev.place(Pose2D(1.5, 5.3, 0.0))
        stalls: list[float] = []
        hog = ev.run.loop.create_task(_stalls(ev.run.loop, np.random.default_rng(seed + 77), stalls))
        lost = [0]

        def watch() -> None:
            lost[0] += ev.robot.localization.quality == "lost"

        states = [ev.navigate(goal, 150.0, every=0.1, on_tick=watch).state.value for goal in LOADED_ROUTE]
        hog.cancel()
        ev.run.advance(0.1)
        lag = ev.robot.lag.stats()
        return {
            "time_scale": ev.cfg.server.time_scale,
            "tasks": len(states),
            "succeeded": states.count("succeeded"),
            "lost_samples": lost[0],
            "stalls": len(stalls),
            "max_stall_ms": round(max(stalls, default=0.0) * 1000, 0),
            "loop_lag_max_ms": lag["max_ms"],
            "collisions": ev.sim.collisions,
        }
    finally:
        ev.close()
