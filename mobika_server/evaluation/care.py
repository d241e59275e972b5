"""`mobika-server eval care`: a compressed day in the care home — three residents, reminders, an absence, a restart."""

from __future__ import annotations

import contextlib
import math
import tempfile
import time
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any, Protocol
from zoneinfo import ZoneInfo

import numpy as np

from ..care.reminders.model import ReminderBody
from ..care.reminders.schedule import parse_schedule
from ..care.residents.model import ResidentCreate
from ..config import PACKAGE_ROOT, load_config
from ..errors import Conflict, MobikaError
from ..lockstep import LockstepRunner
from ..sim.residents import AWAY, Activity, Place, Routine, SimResidents
from .cameras import CARE_HOME_CAMERAS, detector_toml
from .home import Home

ZONE = ZoneInfo("Europe/Berlin")
DAY = datetime(2026, 12, 17)  # a Thursday in winter time
H = 3600.0
KIOSK = "tablet"  # the simulated kiosk holds the configured tablet token
PI2 = math.pi / 2
WORLDS = PACKAGE_ROOT / "config" / "worlds"

ROBOT_PLACES = {  # where the robot stands to look around (named locations)
    "room_1": (2.5, 7.3, PI2), "room_2": (7.5, 7.3, PI2), "room_3": (12.5, 7.3, PI2),
    "lounge": (3.0, 3.2, -PI2), "dining": (10.6, 3.7, -PI2), "home": (1.0, 5.3, 0.0),
}
ROOM_VIA = {n: ((x, 5.1), (x, 6.8)) for n, x in (("1", 2.5), ("2", 7.5), ("3", 12.5))}
LOUNGE_VIA = ((4.7, 5.1), (4.7, 3.6))
DINING_VIA = ((10.6, 5.1), (10.6, 3.6))
PLACES = {
    "room_1_chair": Place(3.8, 8.0, math.pi, ROOM_VIA["1"]),
    "room_2_chair": Place(8.8, 8.0, math.pi, ROOM_VIA["2"]),
    "room_3_chair": Place(11.2, 8.0, 0.0, ROOM_VIA["3"]),
    "room_3_bed": Place(14.15, 8.4, PI2, ROOM_VIA["3"]),
    "sofa_left": Place(2.5, 0.62, PI2, LOUNGE_VIA),
    "sofa_right": Place(3.5, 0.62, PI2, LOUNGE_VIA),
    "armchair_west": Place(1.2, 1.75, 0.0, LOUNGE_VIA),
    "armchair_east": Place(4.8, 1.75, math.pi, LOUNGE_VIA),
    "chair_sw": Place(11.6, 1.3, PI2, DINING_VIA),
    "chair_se": Place(12.4, 1.3, PI2, DINING_VIA),
    "chair_nw": Place(11.6, 2.7, -PI2, DINING_VIA),
    AWAY: Place(14.6, 5.1, 0.0, ((14.6, 5.1),)),
}


def hm(h: int, m: int = 0) -> float:
    return h * H + m * 60.0


ROUTINES = [
    Routine("resident_anna", [
        Activity(hm(7), "room_1_chair", "sitting"), Activity(hm(7, 45), "chair_sw", "sitting"),
        Activity(hm(8, 40), "sofa_left", "sitting"), Activity(hm(9, 50), AWAY, "standing"),
        Activity(hm(10, 50), "sofa_left", "sitting"), Activity(hm(11, 45), "chair_sw", "sitting"),
        Activity(hm(12, 45), "room_1_chair", "sitting"), Activity(hm(14), "sofa_left", "sitting"),
    ], speed=0.5),
    Routine("resident_bernd", [
        Activity(hm(7), "room_2_chair", "sitting"), Activity(hm(7, 50), "chair_se", "sitting"),
        Activity(hm(8, 45), "sofa_right", "sitting"), Activity(hm(11, 50), "chair_se", "sitting"),
        Activity(hm(12, 50), "armchair_west", "sitting"),
    ], speed=0.8, answers="never"),
    Routine("resident_dora", [
        Activity(hm(7), "room_3_bed", "lying"), Activity(hm(7, 40), "room_3_chair", "sitting"),
        Activity(hm(7, 55), "chair_nw", "sitting"), Activity(hm(8, 50), "armchair_east", "sitting"),
        Activity(hm(11, 50), "chair_nw", "sitting"), Activity(hm(12, 50), "room_3_bed", "lying"),
        Activity(hm(14, 30), "armchair_east", "sitting"),
    ], speed=0.35),
]
RESIDENTS = [
    ("anna", "Anna Schmidt", "room_1", "resident_anna", "de"),
    ("bernd", "Bernd Weber", "room_2", "resident_bernd", "de"),
    ("dora", "Dora Klein", "room_3", "resident_dora", "en"),
]
# (resident, kind, title, first local time, rrule or None, extra fields)
REMINDERS = [
    ("anna", "medication", "Ramipril 5 mg", (8, 0), "FREQ=DAILY", {}),
    ("anna", "medication", "Vitamin D", (10, 15), "FREQ=DAILY", {"late_window": 3600}),
    ("anna", "medication", "Metformin 500 mg", (12, 0), "FREQ=DAILY", {}),
    ("anna", "appointment", "Physiotherapy", (10, 30), None, {}),
    ("anna", "drink", "A glass of water", (9, 0), "FREQ=HOURLY;INTERVAL=2;COUNT=4", {}),
    ("bernd", "medication", "Levothyroxine", (8, 10), "FREQ=DAILY", {"reask_interval": 60}),
    ("bernd", "medication", "Aspirin 100 mg", (12, 25), "FREQ=DAILY", {"reask_interval": 60}),
    ("bernd", "drink", "Some tea", (9, 20), "FREQ=HOURLY;INTERVAL=2;COUNT=4", {"reask_interval": 60}),
    ("bernd", "custom", "Call your son", (11, 55), None, {"late_window": 300, "escalate_after": 600}),
    ("dora", "medication", "Simvastatin", (8, 20), "FREQ=DAILY", {}),
    ("dora", "medication", "Ibuprofen", (13, 30), None, {}),
    ("dora", "appointment", "Hairdresser", (15, 0), None, {}),
    ("dora", "drink", "Juice", (9, 40), "FREQ=HOURLY;INTERVAL=2;COUNT=3", {}),
]


CARE_HOME = Home(
    "care_home", WORLDS / "care_home.toml", WORLDS / "care_home.yaml", ROBOT_PLACES, PLACES, ROUTINES, RESIDENTS,
    {r[0]: ["lounge", "dining"] for r in RESIDENTS}, tuple(REMINDERS), CARE_HOME_CAMERAS,
)


@dataclass(frozen=True)
class Scenario:
    start: float = hm(7)  # [s after local midnight]
    end: float = hm(15, 45)
    restart: float = hm(11, 50)
    downtime: float = 1200.0  # [s] between the old robot's stop and the new one's start
    seed: int = 1
    residents: tuple[str, ...] = ("anna", "bernd", "dora")
    reminders: tuple[tuple[Any, ...], ...] = tuple(REMINDERS)
    settle: float = 1800.0  # [s] occurrences due later than end - settle are not scored (still being decided)
    detector: str = "camera"  # the simulated person detector's model (cameras.DETECTORS)
    home: Home | None = None  # the world and its people (None: the care home)

    @property
    def where(self) -> Home:
        return self.home or CARE_HOME


def for_home(home: Home, seed: int, detector: str) -> Scenario:
    """The scenario a residents file describes: its day, residents and reminders in its world."""
    start, end, restart, downtime, settle = home.day or (hm(11, 28), hm(11, 36), hm(11, 31), 180.0, 120.0)
    return Scenario(start=start, end=end, restart=restart, downtime=downtime, seed=seed,
                    residents=tuple(r[0] for r in home.residents), reminders=home.reminders, settle=settle,
                    detector=detector, home=home)


# The tests' day: 7 minutes around a restart in the lounge, where Anna and Bernd sit side by side. 11:29 Bernd's
# dose (asked twice, never answered: escalated) before the restart at 11:31; down for 3 minutes; 11:32 Bernd's
# call (a 1-minute window: missed) and Anna's dose (delivered late, after the restart, and confirmed).
SHORT = Scenario(
    start=hm(11, 28) + 50.0, end=hm(11, 36), restart=hm(11, 31), downtime=180.0, residents=("anna", "bernd"),
    settle=120.0, reminders=(
        ("bernd", "medication", "Levothyroxine", (11, 29), None, {"reask_interval": 20, "reask_count": 1}),
        ("bernd", "custom", "Call your son", (11, 32), None, {"late_window": 60, "escalate_after": 600}),
        ("anna", "medication", "Metformin 500 mg", (11, 32), None, {}),
    ),
)


def epoch(t_day: float) -> float:
    local = (DAY + timedelta(seconds=t_day)).replace(tzinfo=ZONE)
    return local.timestamp()


class DayWorld(Protocol):
    """What a day's configuration needs of a world: its files and the detector's fixed cameras."""

    @property
    def world(self) -> Path: ...
    @property
    def map(self) -> Path: ...
    @property
    def cameras(self) -> tuple[Any, ...]: ...


def day_config(
    data_dir: Path, seed: int, name: str, sim_extra: str = "", extra: str = "", detector: str = "camera",
    home: DayWorld | None = None,
) -> Any:
    """The home (the care home if None) at rates a day can run at: lidar 2 Hz, depth 1 Hz, control 10 Hz
    (navigation still sound), written to ``data_dir/name.toml`` with ``sim_extra`` lines in [sim] and ``extra``
    sections after the rest; ``detector``: the camera model (the robot's camera and the home's) or omniscient."""
    home = home or CARE_HOME
    text = f"""
[server]
data_dir = "{data_dir}"
control_rate = 10.0
[auth]
generate = false
[lidar]
rate = 2.0
[camera]
rate = 1.0
[sim]
world = "{home.world}"
seed = {seed}
physics_rate = 20.0
{sim_extra}
[sim.detector]
rate = 2.0
{detector_toml(detector, home.cameras)}
[approach_task]
rate = 10.0
[map]
file = "{home.map}"
{extra}
"""
    path = data_dir / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return load_config(path)


def _config(data_dir: Path, sc: Scenario) -> Any:
    """The day's configuration: the simulated battery drains slowly enough for 8.75 hours."""
    return day_config(data_dir, sc.seed, "care", sim_extra="idle_power_w = 1.0\nmotion_power_w = 5.0",
                      detector=sc.detector, home=sc.home)


def _reminder_bodies(sc: Scenario) -> list[ReminderBody]:
    out = []
    for resident, kind, title, (hh, mm), rule, extra in sc.reminders:
        start = (DAY + timedelta(hours=hh, minutes=mm)).strftime("%Y-%m-%dT%H:%M")
        out.append(ReminderBody(resident_id=resident, kind=kind, title=title, text=f"{title}, please",
                                schedule={"start": start, "rrule": rule}, **extra))
    return out


def truth(sc: Scenario, life: SimResidents) -> dict[tuple[str, float], str]:
    """The final state each occurrence due in the day should reach, from the scenario alone."""
    routines = {r[0]: life.routines[r[3]] for r in sc.where.residents}
    out: dict[tuple[str, float], str] = {}
    d0, d1 = epoch(sc.restart), epoch(sc.restart) + sc.downtime
    for body in _reminder_bodies(sc):
        rec = parse_schedule(body.schedule.start, "Europe/Berlin", body.schedule.rrule)
        for due in rec.between(epoch(sc.start) - 1, epoch(sc.end) - sc.settle):
            out[(body.title, due)] = _expected(routines[body.resident_id], body, due, d0, d1)
    return out


def _expected(routine: Routine, body: ReminderBody, due: float, d0: float, d1: float) -> str:
    late_end = due + body.late_window
    start = due
    if d0 <= due < d1:
        if d1 > late_end:
            return "missed"
        start = d1
    t_day = start - epoch(0)
    act = routine.activity(t_day)
    if act.place == AWAY:
        back = min(a.start for a in routine.activities if a.start > t_day and a.place != AWAY)
        if epoch(back) + 900 > late_end:  # back, found at the next search (every 10 min) and approached
            return "escalated"
        act = routine.activity(back)
    if routine.answers == "never" or act.posture == "lying":
        return "escalated"
    return "confirmed"


class _Day:
    """One robot's part of the day: the lockstep robot, the residents' lives in its world, the tablet's answers."""

    def __init__(self, cfg: Any, life: SimResidents, t_day: float, home: Home) -> None:
        self.run = LockstepRunner(cfg, epoch=epoch(t_day)).start()
        self.robot = self.run.robot
        self.comp = self.robot.components["reminders"]
        self.life, self.t_day, self.home = life, t_day, home
        leave_world(self.run.sim.world, home, life)
        life.attach(self.run.sim.world, t_day)
        self.shown = self.robot.hub.subscribe("reminders", 256)
        self.pending: list[tuple[float, int]] = []
        self.answered: set[int] = set()
        self.kiosk = self.robot.components.get("tablet")  # the tablet is a kiosk: online, heartbeating, acking
        if self.kiosk is not None:
            self.kiosk.kiosk_connected(KIOSK)

    def advance(self, seconds: float) -> None:
        for _ in range(int(round(seconds))):
            self.life.step(self.run.sim.world, self.t_day, 1.0)
            self.run.advance(1.0)
            self.t_day += 1.0
            if self.kiosk is not None:
                self.kiosk.kiosk_seen(KIOSK)
            self._tablet()

    def _tablet(self) -> None:
        while not self.shown.queue.empty():
            ev = self.shown.queue.get_nowait()
            if ev["event"] != "show" or ev["occurrence_id"] in self.answered:
                continue
            oid = ev["occurrence_id"]
            if self.kiosk is not None:
                with contextlib.suppress(MobikaError):  # answered or ended already
                    self.run.run(self.kiosk.seen(oid, ev["ask"], None))  # on screen: shown
            pid = next(r[3] for r in self.home.residents if r[0] == ev["resident"]["id"])
            ans = self.life.answer(pid, answer_key(ev))
            if ans is not None:
                self.answered.add(oid)
                self.pending.append((self.t_day + ans[1], oid))
        for item in [p for p in self.pending if p[0] <= self.t_day]:
            self.pending.remove(item)
            try:
                self.run.run(self.comp.answer(item[1], "confirm", "tablet"))
            except Conflict:
                pass

    def occurrences(self) -> list[dict[str, Any]]:
        return self.run.run(self.comp.occurrences(None, None, None, None))

    def close(self) -> None:
        self.run.close()


def answer_key(ev: dict[str, Any]) -> str:
    """What a simulated resident's answer to a show event is drawn from: the reminder's title and due, the scenario's
    own names (the store's reminder ids are random: a key holding them drew a new answer delay in every run)."""
    return f"{ev['title']}:{ev['due']}"


def leave_world(world: Any, home: Home, life: SimResidents) -> None:
    """The world file's own persons leave unless the home keeps them (a residents file says who lives there)."""
    if home.keep_world_persons:
        return
    for person in list(world.persons):
        if person.id not in life.routines:
            world.remove_person(person.id)


def _setup(day: _Day, sc: Scenario) -> None:
    robot, home = day.robot, sc.where
    for name, (x, y, th) in home.locations.items():
        day.run.run(robot.put_location(name, x, y, th))
    residents = robot.components["residents"]
    for rid, name, room, pid, lang in [r for r in home.residents if r[0] in sc.residents]:
        usual = home.usual_places[rid]
        body = ResidentCreate(id=rid, name=name, room=room, usual_places=usual, person_id=pid, language=lang)
        day.run.run(residents.create(body, rid))
    for body in _reminder_bodies(sc):
        day.run.run(day.comp.create(body))


def run(sc: Scenario = Scenario()) -> dict[str, Any]:
    """Run the day; occurrences against the truth, delays, and what the restart lost."""
    wall = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="mobika-care-") as tmp:
        cfg = _config(Path(tmp), sc)
        life = SimResidents(sc.where.routines, sc.where.places, sc.seed)
        day = _Day(cfg, life, sc.start, sc.where)
        _setup(day, sc)
        day.advance(sc.restart - sc.start)
        before = {o["id"]: o for o in day.occurrences()}
        pending = day.pending
        day.close()
        world = day.run.sim.world
        for _ in range(int(sc.downtime)):  # the residents live on while the robot is down
            life.step(world, day.t_day, 1.0)
            day.t_day += 1.0
        day = _Day(cfg, life, sc.restart + sc.downtime, sc.where)
        day.pending = pending
        day.advance(sc.end - sc.restart - sc.downtime)
        occs = day.occurrences()
        diag = day.comp.diagnostics()
        day.close()
    return _report(sc, life, before, occs, diag, time.perf_counter() - wall)


def _report(sc: Scenario, life: SimResidents, before: dict, occs: list, diag: dict, wall: float) -> dict[str, Any]:
    expect = truth(sc, life)
    t_end = epoch(sc.end)
    seen = {(o["title"], _ts(o["due"])): o for o in occs}
    rows = []
    for key, want in sorted(expect.items(), key=lambda kv: kv[0][1]):
        o = seen.get(key)
        rows.append({"title": key[0], "due": datetime.fromtimestamp(key[1], ZONE).strftime("%H:%M"), "truth": want,
                     "state": None if o is None else o["state"], "resident": None if o is None else o["resident_id"]})
    in_day = [o for o in occs if _ts(o["due"]) <= t_end - sc.settle and _ts(o["due"]) >= epoch(sc.start) - 1]
    resumed = epoch(sc.restart) + sc.downtime
    lost = [k for k in expect if k[1] < resumed and k not in seen]  # due before the new robot: stored, and decided
    lost += [k for k, o in seen.items() if k in expect and k[1] < resumed and o["state"] in ("scheduled", "delivering")]
    before_ids = [i for i, o in before.items() if _ts(o["due"]) < epoch(sc.restart)]
    after = {o["id"]: o for o in occs}
    lost += [i for i in before_ids if i not in after]
    shown_twice = sum(1 for o in occs if _sessions_shown(o, epoch(sc.restart)) > 1)
    delays = _free_delays(in_day)

    def count(state: str, src: list) -> int:
        return sum(1 for x in src if x == state)

    truth_states = [r["truth"] for r in rows]
    got_states = [r["state"] for r in rows]
    summary = {
        "simulated_hours": round((sc.end - sc.start) / H, 2),
        "residents": len(sc.residents), "reminders": len(sc.reminders),
        "due": len(rows),
        "shown": sum(1 for o in in_day if any(h["state"] == "shown" for h in o["history"])),
        "late_deliveries": diag.get("late", 0),
        "confirmed": count("confirmed", got_states), "confirmed_truth": count("confirmed", truth_states),
        "missed": count("missed", got_states), "missed_truth": count("missed", truth_states),
        "escalated": count("escalated", got_states), "escalated_truth": count("escalated", truth_states),
        "mismatches": sum(1 for r in rows if r["state"] != r["truth"]),
        "open_at_end": sum(1 for r in rows if r["state"] in ("scheduled", "delivering", "shown", "snoozed")),
        "delay_p50_s": delays[0], "delay_p95_s": delays[1], "delay_max_s": delays[2], "delay_n": delays[3],
        "lost_across_restart": len(lost), "shown_in_both_sessions": shown_twice,
        "wall_seconds": round(wall, 1),
    }
    return {"summary": summary, "occurrences": rows}


def _ts(iso: str) -> float:
    return datetime.fromisoformat(iso.replace("Z", "+00:00")).astimezone(UTC).timestamp()


def _sessions_shown(o: dict, restart: float) -> int:
    shown = [_ts(h["at"]) for h in o["history"] if h["state"] == "shown"]
    return len({t >= restart for t in shown})


def _free_delays(occs: list[dict]) -> tuple[float | None, float | None, float | None, int]:
    """Due → first shown [s], for deliveries that started at their due time (the robot was free) and found the
    resident at the first attempt (a resident out of the building is waited for, not counted here)."""
    out = []
    for o in occs:
        hist = o["history"]
        if any("not found" in h["detail"] for h in hist):
            continue
        first = next((h for h in hist if h["state"] == "delivering"), None)
        shown = next((h for h in hist if h["state"] == "shown"), None)
        if first is None or shown is None or _ts(first["at"]) - _ts(o["due"]) > 2.0:
            continue
        out.append(_ts(shown["at"]) - _ts(o["due"]))
    if not out:
        return None, None, None, 0
    a = np.asarray(out)
    return (round(float(np.percentile(a, 50)), 1), round(float(np.percentile(a, 95)), 1),
            round(float(a.max()), 1), len(out))


def rows(result: dict[str, Any]) -> list[tuple[str, str, str]]:
    s = result["summary"]
    delay = "n/a" if s["delay_p50_s"] is None else f"{s['delay_p50_s']} / {s['delay_p95_s']} / {s['delay_max_s']} s"
    return [
        ("simulated day", f"{s['simulated_hours']} h, {s['residents']} residents, {s['reminders']} reminders", ">= 8 h"),
        ("occurrences due", str(s["due"]), ">= 20"),
        ("shown (of them late)", f"{s['shown']} ({s['late_deliveries']})", ""),
        ("confirmed", str(s["confirmed"]), f"truth {s['confirmed_truth']}"),
        ("missed", str(s["missed"]), f"truth {s['missed_truth']}"),
        ("escalated", str(s["escalated"]), f"truth {s['escalated_truth']}"),
        ("occurrences not where the truth says", str(s["mismatches"]), "0"),
        ("due -> shown, robot free: p50 / p95 / max", delay, f"n = {s['delay_n']}"),
        ("occurrences lost across the restart", str(s["lost_across_restart"]), "0"),
        ("still open when the day ends", str(s["open_at_end"]), ""),
        ("shown in both sessions (delivered twice)", str(s["shown_in_both_sessions"]), "0"),
        ("wall-clock time of the evaluation", f"{s['wall_seconds']} s", ""),
    ]
