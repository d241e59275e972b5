"""`mobika-server eval approach`: the paper's lab evaluation (§V.B), and every person and mode of any world."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..config import PACKAGE_ROOT
from ..geometry import wrap_angle
from ..messages import Pose2D
from ..sim.shapes import convex_contains
from ..sim.camera_detector import robot_camera_view
from ..sim.visibility import Visibility
from .harness import EvalRobot
from .world_goals import reachable_free, stand_or_fallback

LAB = PACKAGE_ROOT / "config" / "worlds" / "lab.toml"
SEQUENCE = [  # (person id, mode): the sofa from the front, the table from the sides
    ("sofa_left", "front"), ("table_west", "sides"), ("sofa_right", "front"), ("table_south", "sides"),
    ("table_east", "sides"),
]
PAPER = {"distance_m": (0.57, 0.92), "front_deg": (0.0, 10.0), "sides_deg": (79.0, 103.0)}
MODES = {"standing": ("front", "sides"), "sitting": ("front", "sides"), "lying": ("auto",)}  # modes fitting a posture
UPPER_BODY_Z = {"standing": 1.3, "sitting": 0.9, "lying": 0.15}  # [m] the simulated bodies' upper-body centres
LYING_UPPER = 0.4  # [m] a simulated lying body's upper-body centre ahead of its centre, along theta (head side)
# the detector models: the robot's camera with its noise, misses and errors (the default), or exact detections of
# every person (the approach geometry alone, as measured before the camera model)
DETECTORS = {
    "camera": '[sim.detector]\nmodel = "camera"\n',
    "omniscient": (
        '[sim.detector]\nmodel = "omniscient"\nposition_noise = 0.0\nheading_noise_deg = 0.0\nmiss_rate = 0.0\n'
    ),
}
NOT_SEEN = "not seen"  # the state of an approach never submitted: the detector did not report the person
START_CLEARANCE = 1.0  # [m] a fallback start (the world's own is not free) lies at least this far from every person
VIEW_RANGE = (1.0, 2.5)  # [m] from a person not seen after a full turn: where the robot looks once more from
# (within the camera's reliable range: detection falls off towards its range_max)
VIEW_STRIDE = 2  # every so many of the free cells there, nearest the robot first, is tried for that view


def upper_body(body: Pose2D, posture: str) -> tuple[float, float]:
    """Where a simulated person (body pose) has their upper body (x, y) [m]: the centre, or a lying body's chest."""
    if posture == "lying":
        return (body.x + LYING_UPPER * math.cos(body.theta), body.y + LYING_UPPER * math.sin(body.theta))
    return (body.x, body.y)


def sight_blocked(world: Any, xy: tuple[float, float], body: Pose2D, posture: str, tablet_z: float,
                  exclude: str = "") -> bool:
    """Ground truth: does the simulated world block the segment from the tablet at ``xy`` [m], ``tablet_z`` [m]
    high, to the upper body of the person at ``body`` (walls, objects, other persons' bodies at its height)?"""
    tx, ty = upper_body(body, posture)
    n = max(2, int(math.hypot(tx - xy[0], ty - xy[1]) / 0.01))
    u = np.linspace(0.0, 1.0, n)
    x, y = xy[0] + (tx - xy[0]) * u, xy[1] + (ty - xy[1]) * u
    z = tablet_z + (UPPER_BODY_Z[posture] - tablet_z) * u
    r, c = world.structure.world_to_cell(x, y)
    h, w = world.structure.data.shape
    ok = (r >= 0) & (r < h) & (c >= 0) & (c < w)
    if world.wall_mask()[r[ok], c[ok]].any():
        return True
    prisms = [pr for o in world.objects for pr in o.prisms()]
    cylinders = []
    for p in world.persons:
        if p.id != exclude:
            pp, cc = p.primitives()
            prisms += pp
            cylinders += cc
    for poly, z0, z1 in prisms:
        band = (z >= z0) & (z <= z1)
        if band.any() and convex_contains(poly, x[band], y[band]).any():
            return True
    for cx, cy, radius, z0, z1 in cylinders:
        if (((x - cx) ** 2 + (y - cy) ** 2 <= radius * radius) & (z >= z0) & (z <= z1)).any():
            return True
    return False


def _bearing(robot_xy: tuple[float, float], centre: tuple[float, float], theta: float) -> float:
    """The robot's bearing seen from the person's centre, relative to where the person faces [deg], 0..180."""
    a = math.atan2(robot_xy[1] - centre[1], robot_xy[0] - centre[0])
    return abs(math.degrees(wrap_angle(a - theta)))


def start_pose(ev: EvalRobot) -> Pose2D:
    """The world's start if the robot can stand there; else the free cell nearest to it, START_CLEARANCE from the
    persons, from which the robot can reach every person (world_goals.stand_or_fallback)."""
    world = ev.sim.world
    persons = [upper_body(Pose2D(p.x, p.y, p.theta), p.posture) for p in world.persons]
    reach = max(ev.cfg.approach.r_max, ev.cfg.approach.fallback_r_max)
    return stand_or_fallback(ev.robot.costmap.global_costmap(), world.start, persons, START_CLEARANCE, reach)


def tablet_height(ev: EvalRobot, posture: str) -> float:
    """[m] where the axis puts the tablet for a person of ``posture``."""
    return ev.cfg.axis.tablet_offset + getattr(ev.cfg.axis.presets, posture)


def view_point(ev: EvalRobot, person_id: str) -> Pose2D | None:
    """Where an operator would drive the robot to look again for a person its full turn did not see: the reachable
    free cell nearest the robot (straight-line), VIEW_RANGE from the person's upper body, from which the robot's
    camera facing them sees enough of their body to detect them (the simulator's camera model, ground truth); None
    if none of those tried (every VIEW_STRIDE-th) has such a view, or the robot has no camera."""
    camera = ev.cfg.sim.detector.robot_camera
    if not camera.enabled:
        return None
    truth = ev.sim.truth()
    persons = ev.sim.world.persons
    index = next(i for i, p in enumerate(persons) if p.id == person_id)
    cx, cy = upper_body(Pose2D(persons[index].x, persons[index].y, persons[index].theta), persons[index].posture)
    cells = reachable_free(ev.robot.costmap.global_costmap(), truth.x, truth.y, planner=ev.cfg.planner)
    if len(cells) == 0:
        return None
    reach = np.hypot(cells[:, 0] - cx, cells[:, 1] - cy)
    near = cells[(reach >= VIEW_RANGE[0]) & (reach <= VIEW_RANGE[1])]
    order = np.argsort(np.hypot(near[:, 0] - truth.x, near[:, 1] - truth.y), kind="stable")
    visibility, enough = Visibility(ev.sim.world), max(ev.cfg.sim.detector.min_visible, 1e-9)
    for x, y in near[order[::VIEW_STRIDE]]:
        pose = Pose2D(float(x), float(y), math.atan2(cy - y, cx - x))
        if visibility.observe(robot_camera_view(camera, pose))[1][index] >= enough:
            return pose
    return None


def look(ev: EvalRobot, person_id: str, timeout: float) -> tuple[bool, bool]:
    """(seen, looked again): the robot turns on the spot; if that did not show the person, it is driven towards a
    view of them (``view_point``; ``timeout`` [s] for the drive) and turns once more where the drive ended (the
    costmap may have refused the last metres: the person's keep-out, a new obstacle)."""
    if ev.look_for(person_id):
        return True, False
    goal = view_point(ev, person_id)
    if goal is None:
        return False, False
    ev.navigate(goal, timeout)
    return ev.look_for(person_id), True


def approach_once(ev: EvalRobot, person_id: str, mode: str, timeout: float, part: str, rnd: int) -> dict[str, Any]:
    """One approach task from wherever the robot stands; the final pose against the person's true pose."""
    c0, n0 = ev.sim.collisions, len(ev.sim.contacts)  # a collision while looking for the person counts too
    t_look = ev.robot.now()
    task = None
    seen, looked_again = look(ev, person_id, timeout)
    t0, s0 = ev.robot.now(), ev.sim.time  # the approach's own time from here (a contact while looking: t < 0)
    if seen:
        task = ev.robot.submit_approach(person_id, mode, None, 50)
        while not task.state.final and ev.robot.now() - t0 < timeout:
            ev.run.advance(0.25)
        if not task.state.final:
            ev.robot.tasks.cancel(task.id, "evaluation timeout")
    truth = ev.sim.truth()
    person = ev.sim.world.person(person_id)
    body = Pose2D(person.x, person.y, person.theta)
    centre = upper_body(body, person.posture)
    heading_error = wrap_angle(math.atan2(centre[1] - truth.y, centre[0] - truth.x) - truth.theta)
    progress = {} if task is None else task.progress
    goal = progress.get("goal")
    axis = ev.robot.axis_state()
    tablet_z = tablet_height(ev, person.posture)
    return {
        "part": part,
        "round": rnd,
        "person": person_id,
        "posture": person.posture,
        "mode": mode,
        "state": NOT_SEEN if task is None else task.state.value,
        "reason": ("not reported after a full turn on the spot" + (" and another after a drive towards a view of them"
                   if looked_again else "")) if task is None else task.reason,
        "looked_again": looked_again,
        "look_s": round(t0 - t_look, 2),
        "distance_m": round(math.hypot(truth.x - centre[0], truth.y - centre[1]), 3),
        "orientation_deg": round(_bearing((truth.x, truth.y), centre, person.theta), 1),
        "facing_error_deg": round(abs(math.degrees(heading_error)), 1),
        "goal_error_m": None if goal is None else round(math.hypot(truth.x - goal["x"], truth.y - goal["y"]), 3),
        "line_of_sight": not sight_blocked(ev.sim.world, (truth.x, truth.y), body, person.posture, tablet_z,
                                           exclude=person_id),
        "tablet_target_m": None if axis is None else round(axis.height if axis.target is None else axis.target, 3),
        "time_s": round(ev.robot.now() - t0, 2),
        "wait_s": progress.get("person_wait_s", 0.0),
        "relaxed": bool(progress.get("relaxed")),
        "collisions": ev.sim.collisions - c0,
        "contacts": [dict(c.as_dict(), t=round(c.t - s0, 2)) for c in ev.sim.contacts[n0:]],  # t: into the task
        "recomputes": progress.get("recomputes", 0),
        "relocalized": relocalize(ev),
    }


def describe(contact: dict[str, Any]) -> str:
    """A contact in words: what was touched where, and the robot's true pose then."""
    what = {"person": f"person {contact['name']}'s {contact['part']}", "object": f"{contact['part']} {contact['name']}",
            "wall": "a wall"}.get(contact["kind"], "nothing found")
    (px, py), (x, y, th) = contact["point"], contact["pose"]
    return f"{what} at ({px:.2f}, {py:.2f}); robot at ({x:.2f}, {y:.2f}) facing {th:.0f} deg"


def relocalize(ev: EvalRobot) -> bool:
    """If the robot is lost, tell it where it is (POST /localization/pose with the truth); True if it was lost."""
    if ev.robot.localization.quality != "lost":
        return False
    ev.place(ev.sim.truth())
    return True


def run(
    world: Path | None, rounds: int, seed: int, timeout: float = 90.0, path_metric: str | None = None,
    extra: str = "", detector: str = "camera",
) -> dict[str, Any]:
    """The lab (no ``world``): the paper's sequence ``rounds`` times, each approach starting beside the previous
    person. Any other world: every person with every mode fitting their posture from the start pose, then
    ``rounds`` chains visiting every person in turn, each from beside the previously approached one.
    ``path_metric`` overrides [approach] path_metric; ``extra`` is more config (TOML) for the evaluated robot.
    After an approach that ended with the robot lost, the true pose is declared (as an operator would), so one
    failure does not fail every later approach; the result says so (``relocalized``). ``detector``: a key of
    DETECTORS; with the camera model a person not reported is looked for by turning on the spot, then once more from
    the nearest place with a view of them (``look``; counted as ``looked_again``), else not seen."""
    t_wall = time.perf_counter()
    paper = world is None or Path(world).resolve() == LAB.resolve()
    metric = "" if path_metric is None else f'[approach]\npath_metric = "{path_metric}"\n'
    ev = EvalRobot(LAB if paper else world, seed, DETECTORS[detector] + metric + extra)
    finals: list[dict[str, Any]] = []
    try:
        ev.run.advance(2.0)
        if paper:
            for rnd in range(rounds):
                for person_id, mode in SEQUENCE:
                    finals.append(approach_once(ev, person_id, mode, timeout, "sequence", rnd + 1))
        else:
            start = start_pose(ev)
            persons = list(ev.sim.world.persons)
            for p in persons:
                for mode in MODES[p.posture]:
                    ev.place(start)
                    finals.append(approach_once(ev, p.id, mode, timeout, "from start", 1))
            ev.place(start)
            for rnd in range(rounds):
                for p in persons:
                    finals.append(approach_once(ev, p.id, MODES[p.posture][0], timeout, "sequence", rnd + 1))
        cfg = ev.cfg
        name = ev.sim.world.name
    finally:
        ev.close()
    summary = summarize(finals, cfg)
    summary["world"], summary["detector"] = name, detector
    return {"approaches": finals, "summary": summary, "wall_seconds": round(time.perf_counter() - t_wall, 1)}


def _sectors(a: Any) -> dict[str, tuple[float, float]]:
    """Bearing ranges [deg] of each mode's search area: front, sides, and a lying person's (mode auto)."""
    def span(mean: float, width: float) -> tuple[float, float]:
        return (max(mean - width / 2.0, 0.0), min(mean + width / 2.0, 180.0))

    return {
        "front": span(0.0, a.alpha_front_deg),
        "sides": span(a.side_mean_deg, a.alpha_side_deg),
        "auto": span(a.lying_mean_deg, a.lying_alpha_deg),
    }


def _stats(every: list[dict[str, Any]]) -> dict[str, Any]:
    """Counts over every approach; the geometry over those submitted (a person not seen has none)."""
    sel = [f for f in every if f["state"] != NOT_SEEN] or every
    d = np.array([f["distance_m"] for f in sel])
    o = np.array([f["orientation_deg"] for f in sel])
    t = np.array([f["time_s"] for f in sel])
    e = np.array([f["goal_error_m"] for f in sel if f["goal_error_m"] is not None] or [math.nan])
    return {
        "n": len(every),
        "successes": sum(f["state"] == "succeeded" for f in every),
        "not_seen": sum(f["state"] == NOT_SEEN for f in every),
        "distance_min": float(d.min()), "distance_median": float(np.median(d)), "distance_max": float(d.max()),
        "orientation_min": float(o.min()), "orientation_max": float(o.max()),
        "facing_error_max": float(max(f["facing_error_deg"] for f in sel)),
        "goal_error_max_m": float(np.nanmax(e)) if np.isfinite(e).any() else None,
        "without_line_of_sight": sum(not f["line_of_sight"] for f in sel),
        "time_median_s": float(np.median(t)), "time_max_s": float(t.max()),
        "recomputes_per_s": round(sum(f["recomputes"] for f in sel) / max(t.sum(), 1e-9), 1),
    }


def summarize(finals: list[dict[str, Any]], cfg: Any) -> dict[str, Any]:
    out: dict[str, Any] = {
        "approaches": len(finals),
        "successes": sum(f["state"] == "succeeded" for f in finals),
        "not_seen": sum(f["state"] == NOT_SEEN for f in finals),
        "looked_again": sum(f["looked_again"] for f in finals),
        "relaxed": sum(f["relaxed"] for f in finals),
        "collisions": sum(f["collisions"] for f in finals),
        "without_line_of_sight": sum(not f["line_of_sight"] for f in finals),
        "relocalized": sum(f["relocalized"] for f in finals),
        "r_min": cfg.approach.r_min,
        "r_max": cfg.approach.r_max,
        "xy_goal_tolerance": cfg.approach_task.xy_tolerance,
        "yaw_goal_tolerance_deg": cfg.approach_task.yaw_tolerance_deg,
        "side_mean_deg": cfg.approach.side_mean_deg,
        "alpha_deg": cfg.approach.alpha_front_deg,
        "path_metric": cfg.approach.path_metric,
        "sectors": _sectors(cfg.approach),
        "paper": PAPER,
        "modes": {},
        "persons": {},
    }
    for mode in ("front", "sides", "auto"):
        sel = [f for f in finals if f["mode"] == mode]
        if sel:
            out["modes"][mode] = _stats(sel)
    for f in finals:
        out["persons"].setdefault(f"{f['person']}/{f['mode']}", []).append(f)
    out["persons"] = {k: _stats(v) for k, v in out["persons"].items()}
    seq = [f for f in finals if f["part"] == "sequence"]
    waits = np.array([f["wait_s"] for f in seq] or [0.0])
    out["sequence"] = {
        "approaches": len(seq), "successes": sum(f["state"] == "succeeded" for f in seq),
        "wait_median_s": float(np.median(waits)), "wait_max_s": float(waits.max()),
        "waited": sum(f["wait_s"] > 0 for f in seq),
    }
    return out


def rows(result: dict[str, Any]) -> list[tuple[str, str, str]]:
    s = result["summary"]
    lines = [
        ("successes", f"{s['successes']}/{s['approaches']}", "all (paper: 50/50)"),
        ("persons not seen (never submitted)", str(s["not_seen"]), f"detector {s['detector']}"),
        ("persons looked for again from a place with a view", str(s["looked_again"]), "driven there as an operator would"),
        ("relaxed goals (search area empty: r_min..fallback_r_max all round)", str(s["relaxed"]), ""),
        ("collisions", str(s["collisions"]), "0"),
        ("final poses without line of sight", str(s["without_line_of_sight"]), "0"),
        ("approaches that left the robot lost (pose then declared)", str(s["relocalized"]), "0"),
    ]
    paper = {"front": "paper 0-10 deg", "sides": "paper 79-103 deg", "auto": "lying: beside the upper body"}
    if s.get("world") != "lab":  # the paper's figures are the lab's; elsewhere the configured sectors
        paper = {mode: f"sector {lo:.0f}-{hi:.0f} deg" for mode, (lo, hi) in s["sectors"].items()}
    label = {"front": "front (unidirectional)", "sides": "sides (bidirectional)", "auto": "lying person"}
    for mode, m in s["modes"].items():
        lines += [
            (f"{label[mode]}: distance min/median/max",
             f"{m['distance_min']:.2f} / {m['distance_median']:.2f} / {m['distance_max']:.2f} m",
             f"[r_min, r_max] = [{s['r_min']}, {s['r_max']}] m" + ("; paper 0.57-0.92 m" if s["world"] == "lab" else "")),
            (f"{label[mode]}: orientation range", f"{m['orientation_min']:.0f}-{m['orientation_max']:.0f} deg",
             paper[mode]),
            (f"{label[mode]}: off the chosen pose (max)",
             f"{m['goal_error_max_m'] * 100:.1f} cm, facing {m['facing_error_max']:.1f} deg"
             if m["goal_error_max_m"] is not None else "-",
             f"tolerance {s['xy_goal_tolerance'] * 100:.0f} cm, {s['yaw_goal_tolerance_deg']:.0f} deg"),
            (f"{label[mode]}: time per approach (median/max)", f"{m['time_median_s']:.1f} / {m['time_max_s']:.1f} s",
             ""),
            (f"{label[mode]}: goal recomputes", f"{m['recomputes_per_s']} Hz", "paper 2 Hz; goal >= 10 Hz"),
        ]
    if len(s["persons"]) > 1 and result["summary"].get("world") != "lab":
        for key, m in s["persons"].items():
            figures = (
                f"{m['successes']}/{m['n']}, {m['distance_median']:.2f} m, "
                f"{m['orientation_min']:.0f}-{m['orientation_max']:.0f} deg, {m['without_line_of_sight']} hidden"
            )
            lines.append((f"  {key}", figures, ""))
    for f in result["approaches"]:
        for c in f.get("contacts", ()):
            where = f"collision: {f['part']} {f['person']}/{f['mode']}, {c['t']:.1f} s in"
            lines.append((where, describe(c), ""))
    q = s["sequence"]
    lines.append(("sequence from beside the previous person: waits for persons (median/max)",
                  f"{q['wait_median_s']:.1f} / {q['wait_max_s']:.1f} s ({q['waited']} of {q['approaches']} waited)",
                  "no approach held by the last person"))
    lines.append(("wall-clock time of the evaluation", f"{result['wall_seconds']} s", ""))
    return lines
