"""`mobika-server eval navigation --world`: seeded far goals among the cells the robot can reach, kidnaps, and the
world's lying person driven beside and past."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from ..messages import Pose2D
from ..sim.entities import SimPerson
from .harness import EvalRobot
from .localization import PERSON_REACH, kidnaps, lying_person
from .navigation import patrol
from .world_goals import beside_lying, clear_of_persons, far_goals, reachable_free, with_furniture

DETECTORS = {"camera": "", "omniscient": '[sim.detector]\nmodel = "omniscient"\n'}


BESIDE = (0.6, 1.0)  # [m] from a lying body's edge: where the robot's centre stops beside them
BESIDE_DWELL = 30.0  # [s] waited beside them
BESIDE_COST = 128  # beside a person the robot may stand in an obstacle's inflation, up to half its cost
Legs = list[tuple[Pose2D, float]]  # goals with the dwell [s] at each


def world_goals(world: Path, seed: int, n: int) -> tuple[Pose2D, list[Pose2D], tuple[SimPerson, Legs] | None]:
    """The world's start, ``n`` seeded far goals among the free cells reachable from it and PERSON_REACH from every
    person (the last: the start), and
    for its first lying person (if any) the person and goals beside their head, beside their feet (each with
    a dwell) and back at the start. Reachable: by the planner's cost model on the costmap as it will be once the
    robot has seen the furniture (no goal under a bed or a table: the depth camera marks them)."""
    ev = EvalRobot(world, seed)
    try:
        start = ev.sim.world.start
        cm, cc = ev.robot.costmap.costmap, ev.cfg.costmap
        polygons = [p for o in ev.sim.world.objects for p in o.polygons]
        seen = with_furniture(cm.combined(), polygons, cm.inscribed_radius, cc.inflation_radius, cc.cost_scaling_factor)
        persons = [(p.x, p.y, p.theta, p.posture) for p in ev.sim.world.persons]
        cells = clear_of_persons(reachable_free(seen, start.x, start.y, planner=ev.cfg.planner), persons, PERSON_REACH)
        near = reachable_free(seen, start.x, start.y, BESIDE_COST, ev.cfg.planner)
        lying = [p for p in ev.sim.world.persons if p.posture == "lying"]
    finally:
        ev.close()
    if len(cells) == 0:
        raise ValueError(f"{world}: the start ({start.x:.2f}, {start.y:.2f}) is not on a free cell of the costmap")
    beside = None
    if lying:
        p = lying[0]
        legs = [(g, BESIDE_DWELL) for g in beside_lying(near, (p.x, p.y, p.theta), *BESIDE)] + [(start, 0.0)]
        beside = (p, legs)
    return start, far_goals(cells, start, n, np.random.default_rng(seed + 700)), beside


def run_world(
    world: Path, seed: int, goals: int = 8, kidnap_count: int = 3, detector: str = "camera"
) -> dict[str, Any]:
    """A patrol through ``goals`` seeded far goals (5 s dwell each), ``kidnap_count`` seeded kidnaps, and if the
    world holds a lying person, goals beside and past them (localization and clearance measured)."""
    t0 = time.perf_counter()
    start, poses, beside = world_goals(world, seed, goals)
    overrides = DETECTORS[detector]
    out = {
        "world": world.stem,
        "detector": detector,
        "goals": [[round(p.x, 2), round(p.y, 2)] for p in poses],
        "patrol": patrol(world, seed, dwell=5.0, goals=poses, start=start, overrides=overrides),
        "kidnaps": kidnaps(world, seed, kidnap_count, start=start, overrides=overrides),
        "lying_person": None,
    }
    if beside is not None:
        out["lying_person"] = lying_person(world, seed, *beside, start, overrides)
    out["wall_seconds"] = round(time.perf_counter() - t0, 1)
    return out


def rows(r: dict[str, Any]) -> list[tuple[str, str, str]]:
    p, k = r["patrol"], r["kidnaps"]
    return [
        ("far goals: arrivals", f"{p['arrivals']}/{p['waypoints']}", f"{p['waypoints']}/{p['waypoints']}"),
        ("far goals: collisions", str(p["collisions"]), "0"),
        ("far goals: mean leg, simulated time", f"{p['mean_leg_s']} s, {p['sim_minutes']} min", ""),
        ("far goals: EKF RMS error", f"{p['ekf_rms_cm']} cm, {p['ekf_rms_deg']} deg", "<= 3 cm, <= 1 deg"),
        ("kidnaps: relocalized", f"{k['relocalized']}/{k['kidnaps']}", f"{k['kidnaps']}/{k['kidnaps']}"),
        ("kidnaps: time to relocalize p50 / max", f"{k['time_p50_s']} / {k['time_max_s']} s", "a few s"),
        ("kidnaps: false locks", str(k["false_locks"]), "0"),
        *_lying_rows(r["lying_person"]),
        ("wall-clock time of the evaluation", f"{r['wall_seconds']} s", ""),
    ]


def _lying_rows(ly: dict[str, Any] | None) -> list[tuple[str, str, str]]:
    if ly is None:
        return [("lying person", "none in the world", "")]
    n = ly["tasks"]
    return [
        ("lying person: goals beside and past them", f"{ly['succeeded']}/{n} succeeded", f"{n}/{n}"),
        ("lying person: smallest clearance to the body, collisions", f"{ly['min_clearance_m']} m, {ly['collisions']}",
         "> 0 m, 0"),
        ("lying person: lost samples, max error", f"{ly['lost_samples']} of {ly['samples']}, {ly['max_error_cm']} cm",
         "0, <= 5 cm"),
    ]
