"""`mobika-server eval emergency`: seeded falls of simulated residents in the care home, and false alarms."""

from __future__ import annotations

import math
import random
import sys
import tempfile
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from ..auth import Role
from ..care.emergencies.model import EmergencyBody
from ..care.reminders.model import ReminderBody
from ..care.residents.model import ResidentCreate
from ..errors import MobikaError
from ..lockstep import LockstepRunner
from ..messages import Pose2D
from ..planning.global_planner import NoPathError, PlannerConfig, plan
from ..sim.residents import Activity, Place, Routine, SimResidents
from .approach import upper_body
from .care import DINING_VIA, LOUNGE_VIA, PI2, PLACES, ROBOT_PLACES, ROOM_VIA, day_config, leave_world
from .home import Home

EPOCH = datetime(2026, 12, 17, 9, 0, tzinfo=UTC).timestamp()  # the robot's clock at start; residents in UTC
BEDS = [("bed_1", 0.25, 7.85, 1.25, 9.85), ("bed_2", 5.3, 7.85, 6.3, 9.85), ("bed_3", 13.65, 7.85, 14.65, 9.85)]
SPOTS = {  # room -> floor spots where a resident falls (x, y [m], head towards theta [rad]) and the way in
    "room_1": [Place(1.75, 8.3, PI2, ROOM_VIA["1"]), Place(3.3, 7.6, 0.0, ROOM_VIA["1"])],
    "room_2": [Place(6.75, 8.3, PI2, ROOM_VIA["2"]), Place(8.3, 7.6, 0.0, ROOM_VIA["2"])],
    "room_3": [Place(13.2, 8.3, PI2, ROOM_VIA["3"]), Place(11.7, 7.6, math.pi, ROOM_VIA["3"])],
    "lounge": [Place(2.0, 3.3, 0.0, LOUNGE_VIA), Place(6.5, 3.5, math.pi, LOUNGE_VIA)],
    "dining": [Place(14.0, 2.2, PI2, DINING_VIA), Place(13.0, 3.7, 0.0, DINING_VIA)],
}
RESIDENTS = {  # room -> (resident id, name, detector id, home place)
    "room_1": ("anna", "Anna Schmidt", "resident_anna", "room_1_chair"),
    "room_2": ("bernd", "Bernd Weber", "resident_bernd", "room_2_chair"),
    "room_3": ("dora", "Dora Klein", "resident_dora", "room_3_chair"),
    "lounge": ("emil", "Emil Braun", "resident_emil", "armchair_east"),
    "dining": ("frieda", "Frieda Lang", "resident_frieda", "chair_se"),
}
FAR = {"room_1": "room_3", "room_2": "dining", "room_3": "room_1", "lounge": "room_3", "dining": "room_1"}
REMINDED = {"room_1": "dining", "room_2": "lounge", "room_3": "lounge", "lounge": "dining", "dining": "room_1"}
CONDITIONS = ("idle", "reminder", "far_end")
ANSWERS = ("yes", "no_then_fine", "none", "no_then_help")


FALSE_ALARM_ROOMS = ("room_1", "room_3", "lounge", "dining")


@dataclass(frozen=True)
class Layout:
    """Where falls happen and who falls there: room -> spots, room -> (resident id, name, detector id, home place),
    the far end and the reminded room for each room (None: no other resident), beds, false alarms' rooms; the
    world's places and the robot's locations."""

    spots: dict[str, list[Place]]
    residents: dict[str, tuple[str, str, str, str]]
    far: dict[str, str]
    reminded: dict[str, str | None]
    beds: tuple[tuple[str, float, float, float, float], ...]
    false_alarm_rooms: tuple[str, ...]
    places: dict[str, Place]
    locations: dict[str, tuple[float, float, float]]
    home: Home | None = None


CARE = Layout(SPOTS, RESIDENTS, FAR, REMINDED, tuple(BEDS), FALSE_ALARM_ROOMS, PLACES, ROBOT_PLACES)


def layout(home: Home | None) -> Layout:
    """The care home's, or one from a residents file: each resident's room holds its fall spots; the far end of a
    room is the location farthest from it; a room's reminder goes to the next other room's resident."""
    if home is None:
        return CARE
    residents: dict[str, tuple[str, str, str, str]] = {}
    for rid, name, room, pid, _ in home.residents:
        residents.setdefault(room, (rid, name, pid, home.homes[rid]))
    rooms = [r for r in residents if home.falls.get(r)]
    loc = home.locations
    far = {r: max(loc, key=lambda n: math.hypot(loc[n][0] - loc[r][0], loc[n][1] - loc[r][1])) for r in rooms}
    others = {r: [o for o in residents if o != r] for r in rooms}
    reminded = {r: (others[r][0] if others[r] else None) for r in rooms}
    false_rooms = home.false_alarm_rooms or tuple(n for n in loc if n not in residents)
    return Layout({r: home.falls[r] for r in rooms}, {r: residents[r] for r in rooms}, far, reminded, home.beds,
                  false_rooms, home.places, loc, home)


@dataclass(frozen=True)
class Scenario:
    falls: int = 20
    false_alarms: int = 3
    seed: int = 1
    ladder: tuple[float, ...] = (0.0, 45.0)  # [s] the alert ladder's steps
    staff_after: float = 60.0  # [s] from the alert to staff on site (after every step)
    detector: str = "camera"  # the simulated person detector's model (cameras.DETECTORS)
    home: Home | None = None  # the world and its people (None: the care home)
    rounds: str | None = None  # RRULE of planned rounds through the residents' rooms (e.g. FREQ=HOURLY); None: none


ROUND_WAIT = 3600.0 + 900.0  # [s] with hourly rounds, a fall nobody reports is found by the next one (and its walk)
SMALL = Scenario(falls=2, false_alarms=1, ladder=(0.0, 10.0), staff_after=15.0)  # the tests' version


def _config(data_dir: Path, sc: Scenario) -> Any:
    beds = "\n".join(
        f'[[emergencies.beds]]\nname = "{n}"\nx_min = {a}\ny_min = {b}\nx_max = {c}\ny_max = {d}'
        for n, a, b, c, d in layout(sc.home).beds
    )
    ladder = "\n".join(f'[[alerts.ladder]]\nafter = {a}\ntargets = ["dashboard"]' for a in sc.ladder)
    # no kiosk is simulated here (the dialogue's answers come from the trial plan): a reminder counts as shown on
    # arrival, as the reminders preempted by an emergency and delivered after it are what this eval counts
    extra = f"""[alerts]
repeat_interval = 600.0
{ladder}
[tablet]
require_kiosk = false
[emergencies]
detect_falls = true
lying_time = 10.0
answer_timeout = 20.0
confirm_timeout = 15.0
{beds}"""
    # rounds keep the robot out for hours: the battery drains as slowly as in the care day, so no charging is due
    power = "idle_power_w = 1.0\nmotion_power_w = 5.0" if sc.rounds else ""
    return day_config(data_dir, sc.seed, "emergency", sim_extra=power, extra=extra, detector=sc.detector,
                      home=sc.home)


def _plan_trials(sc: Scenario) -> list[dict[str, Any]]:
    """Seeded: which room, spot, condition, reporter and answer each fall gets (every room, every condition)."""
    rng = random.Random(sc.seed)
    lay = layout(sc.home)
    rooms = list(lay.spots)
    if not rooms:
        raise ValueError("no fall spot in a resident's room: nothing to evaluate")
    out = []
    for i in range(sc.falls):
        room = rooms[i % len(rooms)]
        condition = CONDITIONS[(i // len(rooms) + i) % 3]
        if condition == "reminder" and lay.reminded[room] is None:  # nobody else to remind: the robot stays idle
            condition = "idle"
        out.append({
            "room": room, "spot": rng.randrange(len(lay.spots[room])), "condition": condition,
            "sensor": i % 2 == 1, "answer": rng.choice(ANSWERS), "delay": rng.uniform(2.0, 8.0),
        })
    return out


class _Home:
    """The lockstep robot in the care home with its residents, the tablet answering, and what it published."""

    def __init__(self, cfg: Any, sc: Scenario) -> None:
        self.sc = sc
        self.run = LockstepRunner(cfg, epoch=EPOCH).start()
        self.robot = self.run.robot
        self.comp = self.robot.components["emergencies"]
        self.t = 0.0
        self.lay = layout(sc.home)
        self.life = SimResidents(self._routines(), {**self.lay.places, **self._spots()}, sc.seed)
        if sc.home is not None:
            leave_world(self.run.sim.world, sc.home, self.life)
        self.life.attach(self.run.sim.world, self.t_day)
        self.published = self.robot.hub.subscribe("emergencies", 4096)
        self.shown = self.robot.hub.subscribe("reminders", 256)
        self.views: dict[str, list[dict[str, Any]]] = {}
        self.track: list[tuple[float, float, float]] = []  # the robot's true (t, x, y) since the fall's start
        self.confirm_at: list[tuple[float, int]] = []

    def _routines(self) -> list[Routine]:
        residents = self.lay.residents.values()
        return [Routine(pid, [Activity(0.0, home, "sitting")], speed=1.0) for _, _, pid, home in residents]

    def _spots(self) -> dict[str, Place]:
        return {f"{room}_floor_{i}": p for room, spots in self.lay.spots.items() for i, p in enumerate(spots)}

    @property
    def t_day(self) -> float:
        return (EPOCH + self.t) % 86400.0

    def now(self) -> float:
        return self.robot.epoch_now()

    def setup(self) -> None:
        for name, (x, y, th) in self.lay.locations.items():
            self.run.run(self.robot.put_location(name, x, y, th))
        residents = self.robot.components["residents"]
        for room, (rid, name, pid, _) in self.lay.residents.items():
            body = ResidentCreate(id=rid, name=name, room=room, person_id=pid, timezone="UTC")
            self.run.run(residents.create(body, rid))
        if self.sc.rounds:
            self._plan_rounds()

    def _plan_rounds(self) -> None:
        """A patrol through every resident's room on the rounds' schedule, the first five minutes from now, planned
        as staff plan one (the day plan)."""
        from ..autonomy.model import JobBody

        rooms = [room for room in self.lay.residents if room in self.lay.locations]
        start = datetime.fromtimestamp(EPOCH + 300.0, UTC).strftime("%Y-%m-%dT%H:%M")
        body = JobBody.model_validate({
            "name": "rounds", "task": {"type": "patrol", "locations": rooms, "look_around": True}, "window": 1200.0,
            "schedule": {"start": start, "timezone": "UTC", "rrule": self.sc.rounds}})
        self.run.run(self.robot.components["autonomy"].create_job(body))

    def advance(self, seconds: float, step: float = 0.5) -> None:
        for _ in range(max(1, round(seconds / step))):
            self.life.step(self.run.sim.world, self.t_day, step)
            self.run.advance(step)
            self.t += step
            truth = self.run.sim.truth()
            self.track.append((self.now(), truth.x, truth.y))
            self._collect()

    def _collect(self) -> None:
        while not self.published.queue.empty():
            v = self.published.queue.get_nowait()
            self.views.setdefault(v["id"], []).append(v)
        while not self.shown.queue.empty():
            ev = self.shown.queue.get_nowait()
            if ev.get("event") == "show":
                self.confirm_at.append((self.now() + 3.0, ev["occurrence_id"]))
        for item in [c for c in self.confirm_at if c[0] <= self.now()]:
            self.confirm_at.remove(item)
            try:
                self.run.run(self.robot.components["reminders"].answer(item[1], "confirm", "tablet"))
            except MobikaError:
                pass

    def wait(self, done: Any, timeout: float, step: float = 0.5) -> bool:
        t0 = self.t
        while self.t - t0 < timeout:
            if done():
                return True
            self.advance(step, step)
        return bool(done())

    def latest(self, eid: str) -> dict[str, Any]:
        return self.run.run(self.comp.get(eid))

    def idle(self) -> bool:
        return self.robot.tasks.active is None


def _shortest(home: _Home, start: Pose2D, end: Pose2D) -> float | None:
    """The shortest collision-free path [m] from ``start`` to ``end`` (None: there is none)."""
    cfg = PlannerConfig(cost_weight=0.0)
    try:
        return plan(home.robot.costmap.global_costmap(), start, end, cfg).length
    except NoPathError:
        return None


def _path_limit(home: _Home, start: Pose2D, end: Pose2D) -> float | None:
    """The physical limit [s]: the shortest collision-free path from ``start`` to ``end`` at the top speed."""
    length = _shortest(home, start, end)
    return None if length is None else length / home.robot.cfg.robot.max_linear


def _driven(home: _Home, t0: float, t1: float) -> dict[str, Any]:
    """What the robot drove from ``t0`` to ``t1`` [s, robot clock] (its true track), against the shortest path
    between the two ends: a detour (round a pillar to the person's other side and back) shows as a ratio above 1."""
    track = [(x, y) for t, x, y in home.track if t0 <= t <= t1]
    if len(track) < 2:
        return {}
    driven = sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(track, track[1:], strict=False))
    shortest = _shortest(home, Pose2D(*track[0], 0.0), Pose2D(*track[-1], 0.0))
    return {"driven_m": round(driven, 2),
            "path_ratio": round(driven / shortest, 2) if shortest and shortest > 0.05 else None}


def _condition(home: _Home, trial: dict[str, Any]) -> dict[str, Any]:
    """Put the robot in the trial's condition: idle at home, delivering a reminder, or at the far end."""
    out: dict[str, Any] = {"condition": trial["condition"]}
    if trial["condition"] == "far_end":
        try:
            task = home.robot.submit_navigate(None, home.lay.far[trial["room"]], 50)
        except MobikaError as err:  # a resident stands on that spot: the robot stays where it is
            out["far_end"] = f"refused: {err}"
            return out
        home.wait(lambda: task.state.final, 180.0)
        out["far_end"] = task.state.value
    elif trial["condition"] == "reminder":
        rid = home.lay.residents[home.lay.reminded[trial["room"]]][0]
        due = datetime.fromtimestamp(home.now() + 60.0, UTC)
        body = ReminderBody(resident_id=rid, kind="drink", title="Water", text="A glass of water, please",
                            schedule={"start": due.strftime("%Y-%m-%dT%H:%M")}, late_window=3600, escalate_after=3600)
        reminders = home.robot.components["reminders"]
        reminder = home.run.run(reminders.create(body))
        home.wait(lambda: _reminder_task(home) is not None, 150.0)
        home.advance(4.0)
        task = _reminder_task(home)
        out["reminder_id"], out["reminder_task"] = reminder["id"], None if task is None else task.id
    return out


def _reminder_task(home: _Home) -> Any:
    active = home.robot.tasks.active
    return active if active is not None and active.type == "reminder" else None


def _fall(home: _Home, trial: dict[str, Any], n: int) -> dict[str, Any]:
    room = trial["room"]
    rid, _, pid, _ = home.lay.residents[room]
    spot_name = f"{room}_floor_{trial['spot']}"
    spot = home._spots()[spot_name]
    home.life.send(pid, spot_name, "standing", home.t_day)
    home.wait(lambda: home.life.where(pid)[0] == spot_name and not home.life.where(pid)[2], 120.0)
    out = _condition(home, trial)
    home.life.fall_at(pid, home.t_day, spot.theta)
    home.track.clear()
    home.advance(0.5)
    fall_t, start = home.now(), home.robot.pose()
    known = set(home.views)
    if trial["sensor"]:
        home.advance(1.0)
        body = EmergencyBody(kind="sensor", source=f"fall_mat_{room}", place={"location": room})
        home.run.run(home.comp.report(body, Role.SENSOR))
    unreported = home.sc.rounds is not None and not trial["sensor"]  # only a round can find it if no camera does
    home.wait(lambda: set(home.views) - known, ROUND_WAIT if unreported else 60.0)
    new = sorted(set(home.views) - known)
    out.update({"n": n, "room": room, "spot": spot_name, "resident": rid, "reporter": "sensor" if trial["sensor"]
                else "detector", "answer_plan": trial["answer"]})
    if not new:  # nobody saw it: staff find them at their round, so the next trial does not start with them lying
        out["success"] = False
        out["failure"] = "no emergency: " + _unseen_because(home, trial)
        home.life.help_up(pid, home.t_day)
        home.wait(home.idle, 180.0)
        return out
    eid = min(new, key=lambda i: home.latest(i)["created"])
    e = home.latest(eid)
    out["emergency_id"] = eid
    out["found_by"] = e["source"]
    out["detection_latency_s"] = None if trial["sensor"] else round(e["created"] - fall_t, 2)
    home.wait(lambda: home.latest(eid)["state"] in ("asking", "help_called", "nobody_found", "resolved"), 300.0)
    e = home.latest(eid)
    arrived = next((x for x in e["timeline"] if x["event"] == "arrived"), None)
    out["state_at_arrival"] = e["state"]
    if arrived is not None:
        out["event_to_beside_s"] = round(arrived["t"] - fall_t, 2)
        out["report_to_beside_s"] = round(arrived["t"] - e["created"], 2)
        limit = _path_limit(home, start, home.robot.pose())
        out["physical_limit_s"] = None if limit is None else round(limit, 2)
        out.update(_driven(home, e["created"], arrived["t"]))
    _answer(home, eid, trial)
    home.wait(lambda: home.latest(eid)["state"] == "help_called", 60.0)
    e = home.latest(eid)
    alert_id = e["alert_id"]
    alert_t = next((x["t"] for x in e["timeline"] if x["event"] == "alert"), home.now())
    home.wait(lambda: home.now() >= alert_t + home.sc.staff_after, home.sc.staff_after + 5.0)
    out.update(_beside(home, pid))
    out["dialogue_shown"] = any((v.get("dialogue") or {}).get("state") == "asking" for v in home.views[eid])
    out["success"] = bool(arrived) and out["beside"] and out["tablet_lying"] and out["dialogue_shown"]
    out["final_state"] = home.latest(eid)["state"]
    if not out["success"]:
        out["failure"] = f"ended {out['final_state']}"
    _staff(home, eid, "on_site")
    home.advance(20.0)
    out.update(_ladder(home, alert_id, alert_t, e))
    home.wait(home.idle, 180.0)
    home.life.help_up(pid, home.t_day)
    _staff(home, eid, "resolve")
    out["emergencies"] = len(set(home.views) - known)  # one per fall: reports of it merged
    for other in set(home.views) - known - {eid}:  # staff end any duplicate, so it cannot hold the robot
        _staff(home, other, "resolve")
    done = home.latest(eid)["timeline"]
    out["returned_home"] = any(x["event"] == "returned" and x["detail"].get("reached") for x in done)
    if out.get("reminder_task"):
        out.update(_reminder_after(home, out))
    return out


def _unseen_because(home: _Home, trial: dict[str, Any]) -> str:
    """Why a fall made no emergency, as the eval's setup decides it: what could have reported it."""
    if trial["sensor"]:
        return "the sensor's report made none"
    cameras = home.sc.home.cameras if home.sc.home is not None else ("the care home's",)
    if home.sc.rounds is None and not cameras:
        p = home.robot.pose()
        return (f"no sensor, no building camera and no rounds: only the robot's own camera could see it, from "
                f"({p.x:.2f}, {p.y:.2f}) facing {math.degrees(p.theta):.0f} deg it did not (planned rounds, --rounds, "
                "or [[cameras]] in the residents file cover it)")
    return "no camera saw it" + ("" if home.sc.rounds is None else " and no round found it in time")


def _staff(home: _Home, eid: str, action: str) -> None:
    """Staff mark on site / resolve (an emergency that ended otherwise, e.g. nobody found, refuses: 409)."""
    try:
        home.run.run(getattr(home.comp, action)(eid, "staff"))
    except MobikaError:
        pass


def _answer(home: _Home, eid: str, trial: dict[str, Any]) -> None:
    """The resident on the tablet: yes; no, then yes (fine); nothing; or no, then no (help after all)."""
    plan_ = trial["answer"]
    if plan_ == "none" or home.latest(eid)["state"] != "asking":
        return
    answers = ["yes"] if plan_ == "yes" else ["no", "yes" if plan_ == "no_then_fine" else "no"]
    for answer in answers:
        home.advance(trial["delay"])
        try:
            home.run.run(home.comp.answer(eid, answer, "tablet"))
        except MobikaError:  # the question closed meanwhile (timed out)
            return


def _beside(home: _Home, pid: str) -> dict[str, Any]:
    person = home.run.sim.world.person(pid)
    truth = home.run.sim.truth()
    body = Pose2D(person.x, person.y, person.theta)
    chest = upper_body(body, "lying")
    cfg = home.robot.cfg.approach
    r = math.hypot(truth.x - chest[0], truth.y - chest[1])
    axis = home.robot.axis_state()
    return {
        "distance_to_chest_m": round(r, 2),
        "beside": cfg.r_min - 0.05 <= r <= cfg.r_max + 0.05,
        "tablet_lying": axis is not None and abs(axis.height - home.robot.cfg.axis.presets.lying) < 0.01,
    }


def _ladder(home: _Home, alert_id: str | None, alert_t: float, e: dict[str, Any]) -> dict[str, Any]:
    """The alert's steps as sent, against the ladder: every step due before staff came, none after."""
    if alert_id is None:
        return {"alert_severity": None, "ladder_ok": False}
    alert = home.run.run(home.robot.store.call(
        lambda c: c.execute("SELECT severity, acknowledged_at FROM alerts WHERE id = ?", (int(alert_id),)).fetchone()
    ))
    sent = home.run.run(home.robot.store.call(
        lambda c: [r[0] for r in c.execute("SELECT due FROM alert_steps WHERE alert_id = ? ORDER BY n", (int(alert_id),))]
    ))
    ack = alert[1]
    expected = [a for a in home.sc.ladder if alert_t + a <= ack]
    want = "critical" if _outcome(e) == "help" else "warning"
    return {"alert_severity": alert[0], "alert_steps": len(sent), "alert_steps_expected": len(expected),
            "ladder_ok": len(sent) == len(expected) and alert[0] == want}


def _outcome(e: dict[str, Any]) -> str:
    """'fine' when the last answer confirmed the 'no' (staff informed with lower severity), else 'help'."""
    answers = [x["detail"] for x in e["timeline"] if x["event"] == "answered"]
    fine = answers and answers[-1]["question"] == "confirm_no" and answers[-1]["answer"] == "yes"
    return "fine" if fine else "help"


def _reminder_after(home: _Home, out: dict[str, Any]) -> dict[str, Any]:
    """The reminder the emergency preempted: its task canceled as 'preempted', then delivered after all."""
    task = home.robot.tasks.get(out["reminder_task"])
    reminders = home.robot.components["reminders"]
    home.wait(lambda: any(o["state"] == "confirmed" for o in _occurrences(home, out["reminder_id"])), 240.0)
    occ = _occurrences(home, out["reminder_id"])
    return {"reminder_preempted": task is not None and task.reason == "preempted",
            "reminder_delivered_after": any(o["state"] == "confirmed" for o in occ),
            "reminder_open": len(reminders._open)}


def _occurrences(home: _Home, reminder_id: str) -> list[dict[str, Any]]:
    found = home.run.run(home.robot.components["reminders"].occurrences(None, None, None, None))
    return [o for o in found if o["reminder_id"] == reminder_id]


def _false_alarm(home: _Home, n: int, rng: random.Random) -> dict[str, Any]:
    room = rng.choice(list(home.lay.false_alarm_rooms))
    known = set(home.views)
    body = EmergencyBody(kind="sensor", source=f"door_{room}", place={"location": room})
    view, _ = home.run.run(home.comp.report(body, Role.SENSOR))
    home.wait(lambda: home.latest(view["id"])["state"] == "nobody_found", 400.0)  # paged at once, then searched

    def page() -> str | None:
        """The alert's text as staff read it (the state turns nobody_found a store write before the page says so)."""
        alert_id = home.latest(view["id"])["alert_id"]
        if not alert_id:
            return None
        return home.run.run(home.robot.store.call(
            lambda c: c.execute("SELECT message FROM alerts WHERE id = ?", (int(alert_id),)).fetchone()[0]))

    home.wait(lambda: "nobody found" in (page() or ""), 5.0)
    e, alert = home.latest(view["id"]), page()
    home.wait(home.idle, 180.0)
    searched = [x["detail"]["place"] for x in e["timeline"] if x["event"] == "searching"]
    ok = e["state"] == "nobody_found" and bool(alert) and f"nobody found at {room}" in alert  # added to the page
    return {"n": n, "room": room, "state": e["state"], "searched": searched, "alert": alert, "reported_nobody": ok,
            "new": view["id"] not in known}


def run(sc: Scenario = Scenario()) -> dict[str, Any]:
    wall = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="mobika-emergency-") as tmp:
        home = _Home(_config(Path(tmp), sc), sc)
        try:
            home.setup()
            home.advance(3.0)
            falls = []
            for i, trial in enumerate(_plan_trials(sc)):
                falls.append(_fall(home, trial, i))
                f = falls[-1]
                print(f"fall {i} {f['room']} {f['condition']} {f['reporter']}: success {f.get('success')} "
                      f"{f.get('failure', '')} ({home.t:.0f} s simulated)", file=sys.stderr, flush=True)
            rng = random.Random(sc.seed + 1)
            false = [_false_alarm(home, i, rng) for i in range(sc.false_alarms)]
            collisions = home.run.sim.collisions
            diag = home.comp.diagnostics()
        finally:
            home.run.close()
    return _report(falls, false, collisions, diag, time.perf_counter() - wall)


def _pct(values: list[float]) -> tuple[float | None, float | None, float | None]:
    if not values:
        return None, None, None
    a = np.asarray(values)
    return (round(float(np.percentile(a, 50)), 1), round(float(np.percentile(a, 95)), 1), round(float(a.max()), 1))


def _report(falls: list, false: list, collisions: int, diag: dict, wall: float) -> dict[str, Any]:
    times = [f["event_to_beside_s"] for f in falls if f.get("event_to_beside_s") is not None]
    ratios = [f["event_to_beside_s"] / f["physical_limit_s"] for f in falls
              if f.get("event_to_beside_s") is not None and f.get("physical_limit_s")]
    responses = [f["report_to_beside_s"] for f in falls if f.get("report_to_beside_s") is not None]
    detours = [f["path_ratio"] for f in falls if f.get("path_ratio") is not None]
    latency = [f["detection_latency_s"] for f in falls if f.get("detection_latency_s") is not None]
    preempted = [f for f in falls if f.get("reminder_task")]
    summary = {
        "falls": len(falls), "rooms": len({f["room"] for f in falls}),
        "successes": sum(1 for f in falls if f.get("success")),
        "collisions": collisions,
        "event_to_beside_s": _pct(times), "ratio_to_physical_limit": _pct(ratios),
        "report_to_beside_s": _pct(responses), "path_ratio": _pct(detours),
        "detection_latency_s": _pct(latency), "detector_only_falls": len(latency),
        "found_by_rounds": sum(1 for f in falls if str(f.get("found_by", "")).startswith("round at")),
        "never_reported": [f["failure"] for f in falls if str(f.get("failure", "")).startswith("no emergency")],
        "reminders_preempted": sum(1 for f in preempted if f.get("reminder_preempted")),
        "reminders_delivered_after": sum(1 for f in preempted if f.get("reminder_delivered_after")),
        "reminder_trials": len(preempted),
        "alerts_per_ladder": sum(1 for f in falls if f.get("ladder_ok")),
        "returned_home": sum(1 for f in falls if f.get("returned_home")),
        "one_emergency_per_fall": sum(1 for f in falls if f.get("emergencies") == 1),
        "false_alarms": len(false), "false_alarms_nobody_found": sum(1 for f in false if f["reported_nobody"]),
        "merged_reports": diag.get("merged", 0),
        "wall_seconds": round(wall, 1),
    }
    return {"summary": summary, "falls": falls, "false_alarms": false}


def rows(result: dict[str, Any]) -> list[tuple[str, str, str]]:
    s = result["summary"]

    def trio(v: Any, unit: str = "") -> str:
        return "n/a" if v[0] is None else f"{v[0]} / {v[1]} / {v[2]}{unit}"

    return [
        ("falls (rooms)", f"{s['falls']} ({s['rooms']})", ">= 20 (5)"),
        ("successes: beside, tablet lying, dialogue shown", f"{s['successes']}/{s['falls']}", f"{s['falls']}/{s['falls']}"),
        ("collisions", str(s["collisions"]), "0"),
        ("event -> beside the person: p50 / p95 / max", trio(s["event_to_beside_s"], " s"), ""),
        ("  as a ratio to the physical limit", trio(s["ratio_to_physical_limit"]), "path length / max speed"),
        ("report -> beside the person: p50 / p95 / max", trio(s["report_to_beside_s"], " s"), "the robot's part"),
        ("  driven from the report to beside ÷ shortest path", trio(s["path_ratio"]), "1 = no detour"),
        ("detection latency (detector only): p50 / p95 / max", trio(s["detection_latency_s"], " s"),
         f"n = {s['detector_only_falls']}, lying_time 10 s"),
        ("  of them found by a planned round", str(s["found_by_rounds"]), "with --rounds"),
        ("falls never reported (no emergency)", str(len(s["never_reported"])),
         "0; without rounds or building cameras only the robot's camera sees a fall, where it looks"),
        ("reminder tasks preempted / delivered afterwards",
         f"{s['reminders_preempted']} / {s['reminders_delivered_after']}", f"{s['reminder_trials']} / {s['reminder_trials']}"),
        ("alerts escalated as the ladder says", f"{s['alerts_per_ladder']}/{s['falls']}", f"{s['falls']}/{s['falls']}"),
        ("returned home after staff on site", f"{s['returned_home']}/{s['falls']}", f"{s['falls']}/{s['falls']}"),
        ("false alarms reported 'nobody found'", f"{s['false_alarms_nobody_found']}/{s['false_alarms']}",
         f"{s['false_alarms']}/{s['false_alarms']}"),
        ("reports merged (sensor + detector)", str(s["merged_reports"]), ""),
        ("falls that made exactly one emergency", f"{s['one_emergency_per_fall']}/{s['falls']}", f"{s['falls']}/{s['falls']}"),
        ("wall-clock time of the evaluation", f"{s['wall_seconds']} s", ""),
    ]
