"""`mobika-server eval autonomy`: a day in the care home on its own: day plan, reminders, falls, docking, charging."""

from __future__ import annotations

import math
import sys
import tempfile
import time
from dataclasses import dataclass, field, replace
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any
from zoneinfo import ZoneInfo

from ..autonomy.component import PAUSED
from ..autonomy.dock_shape import dock_error, docked_pose
from ..care.reminders.model import ReminderBody
from ..care.residents.model import ResidentCreate
from ..lockstep import LockstepRunner
from .care import CARE_HOME, day_config

ZONE = ZoneInfo("Europe/Berlin")
PI2 = math.pi / 2
PLACES = {  # ten named places the robot is sent to between dockings (free spots all over the home)
    "room_1": (2.5, 7.3, PI2), "room_2": (7.5, 7.3, PI2), "room_3": (12.5, 7.3, PI2),
    "lounge": (3.0, 3.2, -PI2), "dining": (10.6, 3.7, -PI2), "corridor_mid": (7.5, 5.3, 0.0),
    "corridor_east": (14.0, 5.3, 0.0), "lounge_east": (6.0, 3.6, 0.0), "dining_east": (13.8, 3.4, PI2),
    "corridor_west": (2.6, 5.3, math.pi),
}
ROUND = ["room_1", "room_2", "room_3", "lounge"]
HOMES = {"resident_anna": (3.8, 8.0, math.pi), "resident_bernd": (3.5, 0.62, PI2), "resident_dora": (11.2, 8.0, 0.0)}
BEDS = [("bed_1", 0.25, 7.85, 1.25, 9.85), ("bed_2", 5.3, 7.85, 6.3, 9.85), ("bed_3", 13.65, 7.85, 14.65, 9.85)]


@dataclass(frozen=True)
class Fall:
    at: tuple[int, int]  # local time (hour, minute)
    person: str
    x: float
    y: float
    theta: float


@dataclass(frozen=True)
class Scenario:
    """A day from ``start`` (local, Europe/Berlin) for ``hours``; visits to the ten places at ``visits`` (local
    times, each a planned navigate job after which the idle robot docks), night rounds at ``rounds``, two falls."""

    day: datetime = datetime(2026, 12, 17)
    start: tuple[int, int] = (7, 0)
    hours: float = 24.0
    visits: tuple[tuple[int, int], ...] = tuple((8 + i * 13 // 10, (i * 78) % 60) for i in range(10))
    rounds: str = "FREQ=DAILY;BYHOUR=23,3"  # the night round
    rounds_start: tuple[int, int] = (23, 0)
    falls: tuple[Fall, ...] = (
        Fall((14, 45), "resident_bernd", 1.6, 2.6, 0.0),  # in the lounge, found on the 15:00 check
        Fall((2, 40), "resident_anna", 3.5, 8.6, 0.0),  # on the floor of room 1 at night, the 03:00 round
    )
    checks: str | None = "FREQ=DAILY;BYHOUR=15"  # an afternoon round
    reminders: tuple[tuple[str, str, tuple[int, int], str | None], ...] = (
        ("anna", "A glass of water", (9, 30), "FREQ=HOURLY;INTERVAL=3;COUNT=4"),
        ("dora", "Simvastatin", (19, 0), None),
    )
    start_soc: float = 0.4
    low_round: tuple[int, int] | None = None  # an early round that starts just above low: it runs low, docks, resumes
    resume: float = 0.8  # [battery] resume_percentage
    seed: int = 1
    idle_power_w: float = 30.0  # [W] a battery that lasts half a day standing, so the plan must charge
    motion_power_w: float = 60.0


# The quick run's day: 23:35-01:10. First the low stretch: the evening round at 23:36 starts at 20.3 % and runs
# below low (20 %) on its way, is paused, the robot docks, charges to 25 % (resume_percentage, low for a short day:
# 80 % would take over two hours) and resumes what is left of the round. Then visits every 6 minutes, a round at
# 00:30 finding Anna on the floor and an afternoon-style check at 00:55 for Bernd (both falls, ten dockings).
SHORT = Scenario(
    day=datetime(2026, 12, 17), start=(23, 35), hours=95 / 60, start_soc=0.204, low_round=(23, 36), resume=0.25,
    visits=tuple(((0 if m < 60 else 1) if i else 23, m % 60 if i else 57) for i, m in enumerate(range(0, 60, 6))),
    rounds="FREQ=DAILY;BYHOUR=0;BYMINUTE=30", rounds_start=(0, 30), checks="FREQ=DAILY;BYHOUR=0;BYMINUTE=55",
    falls=(Fall((0, 20), "resident_anna", 3.5, 8.6, 0.0), Fall((0, 45), "resident_bernd", 1.6, 2.6, 0.0)),
    reminders=(("anna", "A glass of water", (0, 10), None),),
)


def _local(sc: Scenario, hm: tuple[int, int]) -> datetime:
    """The local instant of (hour, minute) at or after the scenario's start."""
    t0 = sc.day.replace(hour=sc.start[0], minute=sc.start[1])
    t = sc.day.replace(hour=hm[0], minute=hm[1])
    return t if t >= t0 else t + timedelta(days=1)


def _config(data_dir: Path, sc: Scenario) -> Any:
    """The care home's day with the simulated battery and dock, the robot's camera alone as the detector."""
    beds = "\n".join(f'[[emergencies.beds]]\nname = "{n}"\nx_min = {a}\ny_min = {b}\nx_max = {c}\ny_max = {d}'
                     for n, a, b, c, d in BEDS)
    sim_extra = f"""battery_start = {sc.start_soc}
idle_power_w = {sc.idle_power_w}
motion_power_w = {sc.motion_power_w}
start = {{ x = 7.5, y = 5.3, theta_deg = 180.0 }}"""
    extra = f"""[battery]
resume_percentage = {sc.resume}
[tablet]
require_kiosk = false
[autonomy]
idle_dock_after = 60.0
[alerts]
repeat_interval = 3600.0
[emergencies]
detect_falls = true
lying_time = 10.0
answer_timeout = 20.0
confirm_timeout = 15.0
{beds}"""
    return day_config(data_dir, sc.seed, "autonomy", sim_extra=sim_extra, extra=extra,
                      home=replace(CARE_HOME, cameras=()))


@dataclass
class _Watch:
    dockings: list[dict[str, Any]] = field(default_factory=list)
    min_pct: float = 1.0
    falls: list[dict[str, Any]] = field(default_factory=list)
    dock_from: tuple[float, float] | None = None
    seen_dock: str | None = None
    lows: list[dict[str, Any]] = field(default_factory=list)  # each descent below low: when, at what charge
    need_charge: bool = False
    charge_docks: set[str] = field(default_factory=set)  # dock tasks the battery plan submitted
    paused: dict[tuple[str, float], str] = field(default_factory=dict)  # runs paused for charging: (job, due) → name


def _setup(run: LockstepRunner, sc: Scenario, t0: datetime) -> None:
    robot = run.robot
    dock = run.sim.world.docks[0].pose
    home = docked_pose(dock)
    run.run(robot.put_location("charger", home.x, home.y, home.theta))
    for name, (x, y, th) in PLACES.items():
        run.run(robot.put_location(name, x, y, th))
    world = run.sim.world
    for p in list(world.persons):
        world.remove_person(p.id)
    from ..sim.world import SimPerson

    for pid, (x, y, theta) in HOMES.items():
        world.add_person(SimPerson(pid, x, y, theta, "sitting"))
    residents = robot.components["residents"]
    for rid, name, room, pid in (("anna", "Anna Schmidt", "room_1", "resident_anna"),
                                 ("bernd", "Bernd Weber", "lounge", "resident_bernd"),
                                 ("dora", "Dora Klein", "room_3", "resident_dora")):
        body = ResidentCreate(id=rid, name=name, room=room, person_id=pid, language="de")
        run.run(residents.create(body, rid))
    reminders = robot.components["reminders"]
    for rid, title, hm, rule in sc.reminders:
        start = _local(sc, hm).strftime("%Y-%m-%dT%H:%M")
        body = ReminderBody.model_validate({"resident_id": rid, "kind": "drink", "title": title,
                                            "schedule": {"start": start, "timezone": "Europe/Berlin", "rrule": rule},
                                            "needs_confirmation": False})
        run.run(reminders.create(body))
    comp = robot.components["autonomy"]
    from ..autonomy.model import JobBody

    jobs = [("night round", {"type": "patrol", "locations": ROUND, "look_around": True},
             _local(sc, sc.rounds_start), sc.rounds)]
    if sc.low_round:
        jobs.append(("evening round", {"type": "patrol", "locations": ROUND, "look_around": True},
                     _local(sc, sc.low_round), None))
    if sc.checks:
        jobs.append(("afternoon check", {"type": "patrol", "locations": ["lounge", "room_2"], "look_around": True},
                     t0, sc.checks))
    for i, (hm, place) in enumerate(zip(sc.visits, PLACES)):
        jobs.append((f"visit {place}", {"type": "navigate", "location": place}, _local(sc, hm), None))
    for name, task, start, rule in jobs:
        body = JobBody.model_validate({"name": name, "task": task, "window": 1200.0, "schedule": {
            "start": start.strftime("%Y-%m-%dT%H:%M"), "timezone": "Europe/Berlin", "rrule": rule}})
        run.run(comp.create_job(body))


def _tick(run: LockstepRunner, sc: Scenario, w: _Watch, falls: list[tuple[float, Fall]], t0: float) -> None:
    robot, sim = run.robot, run.sim
    comp = robot.components["autonomy"]
    now = robot.epoch_now()
    w.min_pct = min(w.min_pct, sim.battery().percentage)
    active = robot.tasks.active
    if active is not None and active.type == "dock" and w.seen_dock != active.id:
        w.seen_dock, w.dock_from = active.id, (sim.truth().x, sim.truth().y)
        if active.params.get("by") == "battery plan" and active.priority == robot.cfg.autonomy.dock.priority:
            w.charge_docks.add(active.id)
    if comp.plan.need_charge and not w.need_charge:
        w.lows.append({"at": datetime.fromtimestamp(now, ZONE).strftime("%H:%M"),
                       "percentage": round(sim.battery().percentage, 4),
                       "during": None if active is None else active.type})
    w.need_charge = comp.plan.need_charge
    for r in comp.day.runs.values():
        if r.state == "paused" and (r.reason or "").startswith(PAUSED):
            w.paused.setdefault((r.job_id, r.due), r.name)
    while len(w.dockings) < len(comp.dockings):
        d = comp.dockings[len(w.dockings)]
        along, lateral, heading = dock_error(sim.truth(), sim.world.docks[0].pose)
        w.dockings.append({
            "from": None if w.dock_from is None else [round(v, 2) for v in w.dock_from], "state": d["state"],
            "tries": d["tries"], "reason": d["reason"], "charging": bool(sim.battery().charging),
            "along_cm": round(along * 100, 1), "lateral_cm": round(lateral * 100, 1),
            "heading_deg": round(math.degrees(heading), 1), "at": datetime.fromtimestamp(now, ZONE).strftime("%H:%M"),
            "for_charge": d["task"] in w.charge_docks,
        })
    for at, f in list(falls):
        if now >= at:
            falls.remove((at, f))
            sim.world.move_person(f.person, f.x, f.y, f.theta, "lying")
            w.falls.append({"person": f.person, "at": datetime.fromtimestamp(at, ZONE).strftime("%H:%M"),
                            "found": None, "found_by": None, "emergency": None})
    em = robot.components["emergencies"]
    for e in list(em._open.values()):
        fall = next((f for f in w.falls if f["emergency"] == e.id), None)
        if fall is None:
            fall = next((f for f in w.falls if f["emergency"] is None), None)
            if fall is not None:
                fall.update(emergency=e.id, found=datetime.fromtimestamp(now, ZONE).strftime("%H:%M"),
                            found_by=e.source, during=None if active is None else active.type)
        if now - e.created > 180.0 and not e.closed:  # staff on site after three minutes: help them up, resolve
            run.run(em.resolve(e.id, "staff"))
            if fall is not None:
                home = HOMES[fall["person"]]
                sim.world.move_person(fall["person"], *home, "sitting")


def run(sc: Scenario = Scenario()) -> dict[str, Any]:
    wall0 = time.time()
    with tempfile.TemporaryDirectory(prefix="mobika-autonomy-") as tmp:
        cfg = _config(Path(tmp), sc)
        t0 = sc.day.replace(hour=sc.start[0], minute=sc.start[1], tzinfo=ZONE)
        runner = LockstepRunner(cfg, epoch=t0.timestamp()).start()
        try:
            _setup(runner, sc, t0.replace(tzinfo=None))
            falls = [(_local(sc, f.at).replace(tzinfo=ZONE).timestamp(), f) for f in sc.falls]
            w = _Watch()
            end = sc.hours * 3600.0
            next_note = 0.0
            while runner.robot.now() < end:
                runner.advance(5.0)
                _tick(runner, sc, w, falls, t0.timestamp())
                if runner.robot.now() >= next_note:  # progress on stderr: a day takes a while
                    next_note += 600.0
                    local = datetime.fromtimestamp(runner.robot.epoch_now(), ZONE).strftime("%H:%M")
                    pct = runner.sim.battery().percentage * 100
                    print(f"{local}: {len(w.dockings)} dockings, battery {pct:.1f} %, {len(w.lows)} low, "
                          f"{len(w.paused)} paused for charging, {time.time() - wall0:.0f} s wall",
                          file=sys.stderr, flush=True)
            return _result(runner, sc, w, t0, time.time() - wall0)
        finally:
            runner.close()


def _result(runner: LockstepRunner, sc: Scenario, w: _Watch, t0: datetime, wall: float) -> dict[str, Any]:
    robot = runner.robot
    comp = robot.components["autonomy"]
    days = sorted({(t0 + timedelta(hours=h)).date().isoformat() for h in range(0, math.ceil(sc.hours) + 1)})
    runs = [r for d in days for r in comp.today(d)["runs"]
            if t0.timestamp() <= r["due"] < t0.timestamp() + sc.hours * 3600.0]
    occ = runner.run(robot.components["reminders"].occurrences(None, None, None, None))
    ok = [d for d in w.dockings if d["state"] == "succeeded"]
    return {
        "scenario": {"start": t0.isoformat(), "hours": sc.hours, "start_soc": sc.start_soc, "seed": sc.seed},
        "dockings": w.dockings,
        "docking_summary": {
            "tries": len(w.dockings), "succeeded": len(ok), "charging_confirmed": sum(d["charging"] for d in ok),
            "places": len({tuple(d["from"]) for d in ok if d["from"]}),
            "max_along_cm": max((abs(d["along_cm"]) for d in ok), default=None),
            "max_lateral_cm": max((abs(d["lateral_cm"]) for d in ok), default=None),
            "max_heading_deg": max((abs(d["heading_deg"]) for d in ok), default=None),
            "retries": sum((d["tries"] or 1) - 1 for d in ok),
        },
        "battery": {"min_percentage": round(w.min_pct, 4), "critical": robot.cfg.battery.critical_percentage,
                    "end_percentage": round(runner.sim.battery().percentage, 4)},
        "plan": runs,
        "plan_summary": {s: sum(1 for r in runs if r["state"] == s) for s in sorted({r["state"] for r in runs})},
        "plan_without_reason": [r for r in runs if r["state"] in ("skipped", "failed") and not r["reason"]],
        "low_path": low_path(w.lows, w.dockings, w.paused, runs),
        "falls": w.falls,
        "reminders": [{"title": o.get("title"), "state": o.get("state")} for o in occ],
        "collisions": runner.sim.collisions,
        "alerts_battery": comp.alerts_raised,
        "sim_hours": round(robot.now() / 3600.0, 2),
        "wall_seconds": round(wall, 1),
    }


def low_path(lows: list[dict[str, Any]], dockings: list[dict[str, Any]], paused: dict[tuple[str, float], str],
             runs: list[dict[str, Any]]) -> dict[str, Any]:
    """The low → dock → resume path: descents below low, dockings the battery plan made for them (and how many
    charged), runs paused for charging and how many of those ran to the end afterwards."""
    charge = [d for d in dockings if d.get("for_charge")]
    state = {(r["job_id"], r["due"]): r["state"] for r in runs}
    resumed = [name for key, name in paused.items() if state.get(key) == "ran"]
    return {"low_events": len(lows), "lows": lows, "docked_for_charge": sum(d["state"] == "succeeded" for d in charge),
            "charged": sum(d["state"] == "succeeded" and d["charging"] for d in charge),
            "paused_runs": len(paused), "resumed_runs": len(resumed), "resumed": resumed}


def rows(r: dict[str, Any]) -> list[tuple[str, str, str]]:
    d, b, p, lp = r["docking_summary"], r["battery"], r["plan_summary"], r["low_path"]
    found = [f for f in r["falls"] if f["found"]]
    return [
        ("dockings succeeded / tried", f"{d['succeeded']} / {d['tries']} ({d['retries']} retries)", "all"),
        ("distinct places docked from", str(d["places"]), ">= 10"),
        ("charging confirmed", f"{d['charging_confirmed']} / {d['succeeded']}", "every docking"),
        ("worst final error along / lateral", f"{d['max_along_cm']} / {d['max_lateral_cm']} cm", "<= 2 cm"),
        ("worst final heading error", f"{d['max_heading_deg']} deg", "<= 5 deg"),
        ("battery minimum", f"{b['min_percentage'] * 100:.1f} %", f"> {b['critical'] * 100:.0f} % (critical)"),
        ("planned runs by state", ", ".join(f"{k} {v}" for k, v in p.items()), "ran, or skipped with a reason"),
        ("skipped/failed without a reason", str(len(r["plan_without_reason"])), "0"),
        ("low events (at, charge, during)", f"{lp['low_events']}: " + "; ".join(
            f"{e['at']} {e['percentage'] * 100:.1f} % {e['during']}" for e in lp["lows"]), ""),
        ("docked for charge / charging", f"{lp['docked_for_charge']} / {lp['charged']}", "one per low event"),
        ("runs paused for charging / resumed and ran", f"{lp['paused_runs']} / {lp['resumed_runs']} "
         f"({', '.join(lp['resumed']) or 'none'})", "all resumed"),
        ("falls found (by)", "; ".join(f"{f['person']} {f['at']} → {f['found']} ({f['found_by']})" for f in found)
         or "none", f"{len(r['falls'])} of {len(r['falls'])}"),
        ("reminders", ", ".join(f"{o['title']}: {o['state']}" for o in r["reminders"]), ""),
        ("collisions", str(r["collisions"]), "0"),
        ("simulated / wall time", f"{r['sim_hours']} h / {r['wall_seconds']} s", ""),
    ]
