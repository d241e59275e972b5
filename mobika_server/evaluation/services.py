"""`mobika-server eval services`: guides with simulated followers, transports, a drinks round, guides preempted."""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..auth import Role
from ..care.emergencies.model import EmergencyBody
from ..care.residents.model import ResidentCreate
from ..care.services.model import DrinksRoundRequest, GuideRequest, TransportRequest
from ..lockstep import LockstepRunner
from ..messages import Pose2D
from ..sim.followers import FollowerProfile, SimFollower, takes
from ..sim.world import SimPerson
from .cameras import CARE_HOME_CAMERAS, detector_toml
from .care import PI2, ROBOT_PLACES, WORLDS, day_config
from .doors import Door, passages

DT = 0.1  # [s] the followers' step
PROFILES = (  # (name, profile): brisk, average, with a walker, one who turns off into a room and comes back
    ("brisk 0.9 m/s", FollowerProfile(speed=0.9, pauses=0.5)),
    ("average 0.6 m/s", FollowerProfile(speed=0.6, pauses=1.0)),
    ("walker 0.5 m/s (0.3)", FollowerProfile(speed=0.5, walker=True, pauses=0.5)),
    ("turns off 0.7 m/s", FollowerProfile(speed=0.7, pauses=0.5, turn_off=1.0, away=(6.0, 15.0))),
)
GONE = FollowerProfile(speed=0.6, pauses=0.5, turn_off=1.0, away=(math.inf, math.inf))  # the last guide's follower


@dataclass(frozen=True)
class Site:
    """A world for the evaluation: named places, guide routes, seated recipients and the detector's cameras."""

    name: str
    places: dict[str, tuple[float, float, float]]
    routes: tuple[tuple[str, tuple[float, float, float], tuple[float, float, float], str], ...]  # (from, person,
    # robot, to): the person stands facing the robot, which stands between them and the way out
    seated: dict[str, tuple[str, tuple[float, float, float]]]  # resident -> (room, where they sit)
    pickup: str
    emergency_at: str
    cameras: tuple = ()
    detector: str = "camera"
    doors: tuple[Door, ...] = ()  # the doors and narrow halls whose passages the report counts

    @property
    def world(self) -> Path:
        return WORLDS / f"{self.name}.toml"

    @property
    def map(self) -> Path:
        return WORLDS / f"{self.name}.yaml"


CARE_HOME = Site(
    "care_home", dict(ROBOT_PLACES),
    (
        ("lounge", (3.0, 2.2, PI2), (3.0, 3.4, -PI2), "dining"),
        ("dining", (12.6, 3.1, math.pi), (11.4, 3.1, 0.0), "lounge"),
        ("room_1", (2.5, 8.4, -PI2), (2.5, 7.2, PI2), "lounge"),
        ("room_2", (7.5, 8.4, -PI2), (7.5, 7.2, PI2), "dining"),
        ("room_3", (12.5, 8.2, -PI2), (12.5, 7.0, PI2), "lounge"),
    ),
    {"anna": ("room_1", (2.5, 0.62, PI2)), "bernd": ("room_2", (12.4, 1.3, PI2)),
     "dora": ("room_3", (11.2, 8.0, 0.0)), "emil": ("room_1", (4.8, 1.75, math.pi)),
     "frieda": ("room_2", (11.6, 1.3, PI2))},
    "home", "room_3", CARE_HOME_CAMERAS,
    doors=(Door("lounge door", (3.95, 4.5), (5.45, 4.5)), Door("dining door", (9.95, 4.5), (11.25, 4.5)),
           Door("room_1 door", (1.95, 6.1), (3.05, 6.1)), Door("room_2 door", (6.95, 6.1), (8.05, 6.1)),
           Door("room_3 door", (11.95, 6.1), (13.05, 6.1))),
)
FLAT = Site(
    "flat", {"living": (2.5, 3.5, 0.0), "bedroom": (7.5, 3.5, math.pi), "station": (3.2, 1.5, 0.0)},
    (
        ("living", (1.6, 3.5, 0.0), (2.8, 3.5, math.pi), "bedroom"),
        ("bedroom", (8.3, 4.0, math.pi), (7.1, 4.0, 0.0), "living"),
        ("living", (1.4, 4.4, 0.0), (2.6, 4.2, math.pi), "bedroom"),
        ("bedroom", (8.6, 5.0, math.pi), (7.4, 5.0, 0.0), "living"),
    ),
    {"anna": ("bedroom", (8.5, 2.6, PI2)), "bernd": ("living", (1.1, 2.6, 0.0))},
    "station", "bedroom", (), "omniscient",
    doors=(Door("south door", (5.0, 2.95), (5.0, 4.05)), Door("north door", (5.0, 5.25), (5.0, 6.35))),
)
SITES = {"care_home": CARE_HOME, "flat": FLAT}


@dataclass(frozen=True)
class Scenario:
    sites: tuple[str, ...] = ("care_home", "flat")
    guides: int = 20
    transports: int = 10
    preempted: int = 3
    seed: int = 1
    take_rate: float = 0.8  # chance a resident takes what the robot brings (seeded per resident and offer)
    guide_timeout: float = 240.0  # [s] simulated, per guide
    transport_timeout: float = 400.0


SMALL = Scenario(sites=("flat",), guides=2, transports=1, preempted=1)  # the tests' version


def _config(data_dir: Path, site: Site, seed: int) -> Any:
    extra = f'[tablet]\nrequire_kiosk = false\n[services.transport]\nreturn_to = "{site.pickup}"'
    return day_config(data_dir, seed, "services", sim_extra="idle_power_w = 1.0\nmotion_power_w = 5.0",
                      extra=extra, detector=site.detector, home=site)


@dataclass
class Home:
    """One lockstep robot in a site, with the kiosk's answers simulated from the services topic."""

    site: Site
    seed: int
    rate: float = 0.8  # chance a resident takes what is brought or offered
    tmp: Any = field(default_factory=lambda: tempfile.TemporaryDirectory(prefix="mobika-services-"))

    def __post_init__(self) -> None:
        self.run = LockstepRunner(_config(Path(self.tmp.name), self.site, self.seed)).start()
        self.robot = self.run.robot
        self.comp = self.robot.components["services"]
        self.world = self.run.sim.world
        for p in list(self.world.persons):
            self.world.remove_person(p.id)
        for name, (x, y, th) in self.site.places.items():
            self.run.run(self.robot.put_location(name, x, y, th))
        self.prompts = self.robot.hub.subscribe("services", 1024)
        self.pending: list[tuple[float, str, str]] = []  # (at [s], task, answer)
        self.asked: list[dict[str, Any]] = []
        self.said: list[dict[str, Any]] = []  # every prompt, in order

    def resident(self, rid: str, room: str, pid: str) -> None:
        body = ResidentCreate(id=rid, name=rid.title(), room=room, person_id=pid, usual_places=sorted(self.site.places))
        self.run.run(self.robot.components["residents"].create(body, rid))

    def place_robot(self, pose: tuple[float, float, float]) -> None:
        p = Pose2D(*pose)
        self.run.sim.set_truth(p)
        self.robot.set_pose(p)
        self.run.advance(2.0)

    def step(self, seconds: float = DT) -> None:
        self.run.advance(seconds)
        self._kiosk()

    def _kiosk(self) -> None:
        """Staff load after 5 s; a resident takes (or refuses, seeded) after 4 s; an offer alike."""
        now = self.robot.now()
        while not self.prompts.queue.empty():
            ev = self.prompts.queue.get_nowait()
            self.said.append(ev)
            if ev.get("event") != "prompt" or ev["screen"] not in ("load", "take", "offer") or ev.get("ask") != 1:
                continue
            self.asked.append(ev)
            if ev["screen"] == "load":
                self.pending.append((now + 5.0, ev["task"], "loaded"))
                continue
            who = (ev.get("resident") or {}).get("id") or ev.get("to", "")
            yes = takes(self.seed, who, f"{ev['task']}:{ev['screen']}", self.rate)
            self.pending.append((now + 4.0, ev["task"], "taken" if yes else "refused"))
        for item in [p for p in self.pending if p[0] <= now]:
            self.pending.remove(item)
            self.run.run(self.comp.answer(item[1], item[2], "eval"))

    def close(self) -> None:
        self.run.close()
        self.tmp.cleanup()


def _guide(
    home: Home, i: int, profile: FollowerProfile, label: str, timeout: float, emergency_after: float | None = None
) -> dict[str, Any]:
    """One guide along the site's route i: the follower walks behind once the robot leads; truth sampled at DT."""
    site = home.site
    start, person, robot_at, to = site.routes[i % len(site.routes)]
    pid, rid = f"guest_{i:02d}", f"g{i:02d}"
    room = next(n for n in site.places if n not in (start, to))  # their room: neither the start nor the goal
    home.resident(rid, room, pid)
    home.world.add_person(SimPerson(pid, *person, "standing"))
    home.place_robot(robot_at)
    collisions0 = home.run.sim.collisions
    task = home.comp.submit(GuideRequest(type="guide", resident=rid, to=to))
    follower = SimFollower(pid, profile, home.seed, key=f"guide {i}")
    behaviour, gaps, robot_v, person_v, told, track = None, [], [], [], False, []
    t0, led_at, last, reported = home.robot.now(), None, None, False
    while not task.state.final and home.robot.now() - t0 < timeout:
        behaviour = behaviour or home.comp.behaviour(task.id)
        leading = behaviour is not None and behaviour.phase in ("lead", "face")
        truth = home.run.sim.truth()
        if leading:
            led_at = led_at if led_at is not None else home.robot.now()
            follower.step(home.world, (truth.x, truth.y), home.robot.now(), DT)
            me = next((p for p in home.world.persons if p.id == pid), None)
            if behaviour.phase == "lead":
                track.append((home.robot.now(), truth.x, truth.y, *((me.x, me.y) if me else (None, None))))
            if me is not None and behaviour.phase == "lead":
                gaps.append(math.hypot(me.x - truth.x, me.y - truth.y))
                if last is not None:
                    robot_v.append(math.hypot(truth.x - last[0], truth.y - last[1]) / DT)
                    person_v.append(math.hypot(me.x - last[2], me.y - last[3]) / DT)
                last = (truth.x, truth.y, me.x, me.y)
            else:
                last = None
            if emergency_after is not None and not reported and home.robot.now() - led_at >= emergency_after:
                body = EmergencyBody(kind="sensor", source=f"door_{site.emergency_at}",
                                     place={"location": site.emergency_at})
                home.run.run(home.robot.components["emergencies"].report(body, Role.SENSOR))
                reported = True
        home.step()
        told = told or _told(home, task.id)
    if not task.state.final:
        home.robot.tasks.cancel(task.id, "evaluation timeout")
    home.step(1.0)
    told = told or _told(home, task.id)
    if any(p.id == pid for p in home.world.persons):
        home.world.remove_person(pid)
    return {
        "guide": i, "route": f"{start} -> {to}", "follower": label, "state": task.state.value, "reason": task.reason,
        "detail": task.detail, "seconds": round(home.robot.now() - t0, 1),
        "gaps": gaps, "robot_speed": float(np.mean(robot_v)) if robot_v else None,
        "person_speed": float(np.mean(person_v)) if person_v else None, "pace": profile.pace,
        "lost": behaviour.pace.lost_count if behaviour else 0, "refound": behaviour.pace.refound if behaviour else 0,
        "waits": behaviour.pace.waits if behaviour else 0, "turned_off": follower.turned_off,
        "paused_s": round(follower.paused, 1), "collisions": home.run.sim.collisions - collisions0, "told": told,
        "doors": passages(track, list(site.doors)),
    }


def _told(home: Home, task_id: str) -> bool:
    return any(ev.get("task") == task_id and ev.get("screen") == "preempted" for ev in home.said)


def _transports(home: Home, n: int, timeout: float) -> list[dict[str, Any]]:
    site = home.site
    for rid, (room, (x, y, th)) in site.seated.items():
        home.resident(rid, room, f"resident_{rid}")
        home.world.add_person(SimPerson(f"resident_{rid}", x, y, th, "sitting"))
    home.place_robot(site.places[site.pickup])
    out = []
    names = sorted(site.seated)
    for i in range(n):
        rid = names[i % len(names)]
        asked0 = len(home.asked)
        task = home.comp.submit(TransportRequest(type="transport", **{"from": site.pickup}, to=rid, item="glasses"))
        t0 = home.robot.now()
        while not task.state.final and home.robot.now() - t0 < timeout:
            home.step(0.5)
        if not task.state.final:
            home.robot.tasks.cancel(task.id, "evaluation timeout")
        screens = [ev["screen"] for ev in home.asked[asked0:]]
        out.append({"to": rid, "state": task.state.value, "reason": task.reason, "detail": task.detail,
                    "seconds": round(home.robot.now() - t0, 1), "confirmations": len(screens)})
    return out


def _drinks(home: Home, timeout: float) -> dict[str, Any]:
    residents = sorted(home.site.seated)
    task = home.comp.submit(DrinksRoundRequest(type="drinks_round", residents=residents, item="water"))
    t0 = home.robot.now()
    while not task.state.final and home.robot.now() - t0 < timeout:
        home.step(0.5)
    home.step(1.0)
    rows = [r for r in home.run.run(home.comp.history(None, 200)) if r["task_id"] == task.id]
    return {"state": task.state.value, "detail": task.detail, "seconds": round(home.robot.now() - t0, 1),
            "residents": len(residents), "logged": len(rows),
            "outcomes": {r["resident_id"]: r["outcome"] for r in rows}}


def run_site(site: Site, sc: Scenario) -> dict[str, Any]:
    home = Home(site, sc.seed, sc.take_rate)
    try:
        guides = []
        for i in range(sc.guides):
            label, profile = PROFILES[i % len(PROFILES)]
            if i == sc.guides - 1 and sc.guides >= len(PROFILES):
                label, profile = "turns off for good", GONE
            guides.append(_guide(home, i, profile, label, sc.guide_timeout))
        transports = _transports(home, sc.transports, sc.transport_timeout)
        drinks = _drinks(home, sc.transport_timeout * 2)
        alerts = home.run.run(home.robot.components["alerts"].list([], ["resident_left"], None))
        left = len(alerts)
    finally:
        home.close()
    preempted = []
    for j in range(sc.preempted):
        h = Home(site, sc.seed + 100 + j)
        try:
            preempted.append(_guide(h, j, PROFILES[1][1], PROFILES[1][0], 120.0, emergency_after=10.0))
        finally:
            h.close()
    gaps = [x for g in guides for x in g.pop("gaps")]  # [m] every sample while leading, pooled
    for g in preempted:
        g.pop("gaps")
    return {"site": site.name, "detector": site.detector, "guides": guides, "transports": transports,
            "drinks": drinks, "resident_left_alerts": left, "preempted": preempted,
            "gap_m": {"p50": _pct(gaps, 50), "p95": _pct(gaps, 95), "max": _pct(gaps, 100), "n": len(gaps)}}


def run(sc: Scenario = Scenario()) -> dict[str, Any]:
    wall = time.perf_counter()
    sites = [run_site(SITES[name], sc) for name in sc.sites]
    wall = round(time.perf_counter() - wall, 1)
    return {"summary": [summary(s) for s in sites], "sites": sites, "wall_seconds": wall}


def _pct(values: list[float], q: float) -> float | None:
    return None if not values else round(float(np.percentile(np.asarray(values), q)), 2)


def summary(s: dict[str, Any]) -> dict[str, Any]:
    g, tr, pre = s["guides"], s["transports"], s["preempted"]
    ratios = [r["robot_speed"] / r["pace"] for r in g if r["robot_speed"]]
    ok = [r for r in tr if r["state"] == "succeeded"]
    doors = [d for r in g for d in r["doors"]]
    through = [d for d in doors if d["follower_through"] is not None]
    return {
        "site": s["site"], "detector": s["detector"],
        "guides": len(g), "guides_succeeded": sum(1 for r in g if r["state"] == "succeeded"),
        "guides_failed": {f"{r['guide']}": f"{r['reason']}: {r['detail']}" for r in g if r["state"] != "succeeded"},
        "gap_p50_m": s["gap_m"]["p50"], "gap_p95_m": s["gap_m"]["p95"], "gap_max_m": s["gap_m"]["max"],
        "speed_ratio_mean": None if not ratios else round(float(np.mean(ratios)), 2),
        "speed_by_follower": {lab: _speeds([r for r in g if r["follower"] == lab])
                              for lab in sorted({r["follower"] for r in g})},
        "lost": sum(r["lost"] for r in g), "refound": sum(r["refound"] for r in g),
        "turned_off": sum(r["turned_off"] for r in g), "resident_left_alerts": s["resident_left_alerts"],
        "door_passages": len(doors), "doors_robot_first": sum(1 for d in doors if d["robot_first"]),
        "doors_follower_through": len(through),
        "doors_robot_beyond_m": _pct([d["robot_beyond_m"] for d in through], 50),
        "doors_stood_in_door_s": round(sum(d["stood_in_door_s"] for d in doors), 1),
        "collisions": sum(r["collisions"] for r in g) + sum(r["collisions"] for r in pre),
        "guide_time_p50_s": _pct([r["seconds"] for r in g if r["state"] == "succeeded"], 50),
        "transports": len(tr), "transports_succeeded": len(ok),
        "transport_outcomes": {k: sum(1 for r in tr if (r["reason"] or "succeeded") == k)
                               for k in sorted({r["reason"] or "succeeded" for r in tr})},
        "transport_time_p50_s": _pct([r["seconds"] for r in ok], 50),
        "confirmations": sum(r["confirmations"] for r in tr),
        "drinks_residents": s["drinks"]["residents"], "drinks_logged": s["drinks"]["logged"],
        "drinks_detail": s["drinks"]["detail"],
        "preempted": len(pre), "preempted_by_emergency": sum(1 for r in pre if r["reason"] == "preempted"),
        "preempted_told": sum(1 for r in pre if r["told"]),
    }


def _speeds(rows: list[dict[str, Any]]) -> str:
    """Mean speeds while leading (stops included) against the follower's walking pace."""
    rv = [r["robot_speed"] for r in rows if r["robot_speed"]]
    pv = [r["person_speed"] for r in rows if r["person_speed"]]
    if not rv or not pv:
        return "n/a"
    return f"robot {np.mean(rv):.2f}, person {np.mean(pv):.2f} m/s (walking pace {rows[0]['pace']:.2f})"


def rows(result: dict[str, Any]) -> list[tuple[str, str, str]]:
    out = []
    for s in result["summary"]:
        n = s["site"]
        out += [
            (f"{n}: guides succeeded", f"{s['guides_succeeded']}/{s['guides']}", "all but who leave for good"),
            (f"{n}: gap to the person p50 / p95 / max", f"{s['gap_p50_m']} / {s['gap_p95_m']} / {s['gap_max_m']} m",
             "band 1.0-1.8 m"),
            (f"{n}: robot mean speed / follower's walking pace", f"{s['speed_ratio_mean']}",
             "<= 1 (waits for them; cruise 0.5 m/s)"),
            *[(f"{n}:   {lab}", v, "") for lab, v in s["speed_by_follower"].items()],
            (f"{n}: lost / re-found (turned off)", f"{s['lost']} / {s['refound']} ({s['turned_off']})", ""),
            (f"{n}: door passages: robot first / follower through after it", f"{s['door_passages']}: "
             f"{s['doors_robot_first']} / {s['doors_follower_through']}", "robot first, waits beyond"),
            (f"{n}:   robot beyond the door as they came through (p50), stood in a door",
             f"{s['doors_robot_beyond_m']} m, {s['doors_stood_in_door_s']} s", "beyond, 0 s"),
            (f"{n}: 'resident left' alerts", str(s["resident_left_alerts"]), "1 per follower gone for good"),
            (f"{n}: collisions", str(s["collisions"]), "0"),
            (f"{n}: guide time p50", f"{s['guide_time_p50_s']} s", ""),
            (f"{n}: transports succeeded", f"{s['transports_succeeded']}/{s['transports']}",
             ", ".join(f"{k} {v}" for k, v in s["transport_outcomes"].items())),
            (f"{n}: transport time p50, confirmations", f"{s['transport_time_p50_s']} s, {s['confirmations']}", ""),
            (f"{n}: drinks round logged", f"{s['drinks_logged']}/{s['drinks_residents']}", s["drinks_detail"] or ""),
            (f"{n}: guides preempted by an emergency, told",
             f"{s['preempted_by_emergency']}/{s['preempted']}, {s['preempted_told']}", "all, all"),
        ]
    out.append(("wall-clock time of the evaluation", f"{result['wall_seconds']} s", ""))
    return out
