"""The emergencies component: reports merged into emergencies, the response task, the dialogue, staff alerts."""

from __future__ import annotations

import asyncio
import logging
import math
import uuid
from typing import Any, ClassVar

from ...auth import Role
from ...component import Component, Core
from ...errors import Conflict, InvalidRequest, MobikaError
from ...messages import Pose2D
from ...scopes import Scope
from ...tasks.model import Reason, Task, TaskState
from ...wording.reasons import cannot_drive
from ...wording.say import Places, Say, Where, Who, Words, in_every_language, say
from ..alerts.words import scene_for
from . import store
from .config import EmergenciesConfig
from .dialogue import FINE, HELP, Dialogue
from .falls import FallDetector
from .freshness import to_clear, with_ages
from .model import Emergency, EmergencyBody, State, same_event
from .response import ResponseBehaviour, ResponsePlan
from .router import router

log = logging.getLogger(__name__)
TASK_TYPE = "emergency"
TOPIC = "emergencies"
BEFORE_ARRIVAL = frozenset({State.REPORTED, State.DISPATCHED, State.SEARCHING})
ALERT_KIND = {"fall": "fall", "sensor": "fall", "help": "help"}


class EmergencyNotFound(MobikaError):
    """No emergency has this id (404)."""


class EmergenciesComponent(Component):
    """Reports → one emergency per event → a response task that preempts every other → dialogue → staff."""

    name = "emergencies"
    routers = (router,)
    topics: ClassVar = {TOPIC: Scope.EMERGENCIES_READ}
    migrations = store.MIGRATIONS
    cfg: EmergenciesConfig

    @classmethod
    def section(cls, cfg: Any) -> EmergenciesConfig | None:
        sec = getattr(cfg, cls.name, None)
        return sec if sec is not None and sec.enabled else None

    def __init__(self, core: Core, cfg: EmergenciesConfig) -> None:
        super().__init__(core, cfg)
        self._open: dict[str, Emergency] = {}
        self._dialogues: dict[str, Dialogue] = {}
        self._behaviours: dict[str, ResponseBehaviour] = {}
        self._persons: dict[str, str] = {}  # emergency id -> the detector track to help
        self._here: set[str] = set()  # emergencies raised by the tablet's Help button: the person is at the robot
        self._helped: dict[str, tuple[str, tuple[float, float] | None]] = {}  # emergency id -> track arrived at, where
        self._cleared: dict[str, float] = {}  # track id -> when staff resolved their emergency [s epoch]
        self._jobs: set[asyncio.Task[Any]] = set()
        self._lock = asyncio.Lock()
        beds = [(b.x_min, b.y_min, b.x_max, b.y_max) for b in cfg.beds]
        self.falls = FallDetector(cfg.lying_time, beds, cfg.bed_margin)
        self.stats = {"reported": 0, "merged": 0, "suspected_falls": 0, "help_called": 0, "nobody_found": 0}

    # ---- lifecycle -------------------------------------------------------------------------------
    async def start(self) -> None:
        for e in await self.core.store.call(store.load_open):
            self._open[e.id] = e
            if e.dialogue is not None and e.dialogue["state"] in ("asking", "confirming"):
                e.dialogue = {**e.dialogue, "state": "timed_out"}  # asked by the old process: ask again on arrival
        self.core.register_task_type(TASK_TYPE, self._behaviour)
        for e in list(self._open.values()):
            if e.state in BEFORE_ARRIVAL or e.state in (State.ARRIVED, State.ASKING):
                await self._note(e, "restart", {"state": e.state.value}, State.DISPATCHED)
                self._dispatch(e)
        self.core.spawn("emergencies.tick", self._run)

    async def close(self) -> None:
        for job in list(self._jobs):
            job.cancel()

    async def _run(self) -> None:
        while True:
            await self.step()
            await self.core.sleep(self.cfg.tick)

    def diagnostics(self) -> dict[str, Any]:
        return {"open": len(self._open), **self.stats}

    # ---- reads -----------------------------------------------------------------------------------
    def _view(self, e: Emergency) -> dict[str, Any]:
        return e.view(self.core.epoch_now())

    async def list(self, state: str | None) -> list[dict[str, Any]]:
        closed = None if state is None else state == "closed"
        found = await self.core.store.call(store.query, closed, self.cfg.list_limit)
        return [self._view(self._open.get(e.id, e)) for e in found]

    async def get(self, eid: str) -> dict[str, Any]:
        return self._view(await self._find(eid))

    async def _find(self, eid: str) -> Emergency:
        e = self._open.get(eid) or await self.core.store.call(store.get, eid)
        if e is None:
            raise EmergencyNotFound(f"no emergency {eid!r}")
        return e

    # ---- reports ---------------------------------------------------------------------------------
    def _residents(self) -> Any:
        return self.core.component("residents") if self.core.has_component("residents") else None

    def _resident(self, resident_id: str | None) -> dict[str, Any] | None:
        residents = self._residents()
        return None if residents is None or resident_id is None else residents.find(resident_id)

    def _resident_of_person(self, person_id: str) -> str | None:
        residents = self._residents()
        if residents is None:
            return None
        return next((r["id"] for r in residents.all() if r.get("person_id") == person_id), None)

    def _where(self, body: EmergencyBody, role: Role) -> tuple[dict[str, Any] | None, tuple[float, float] | None, str | None]:
        """The place as given (checked), where that is on the map [m], and the resident."""
        resident_id = body.resident_id
        if resident_id is not None and self._resident(resident_id) is None:
            raise InvalidRequest("resident_id", f"no resident {resident_id!r}")
        place = None if body.place is None else body.place.model_dump()
        if place is not None and "location" in place:
            known = self.core.locations()
            if place["location"] not in known:
                raise InvalidRequest("place.location", f"no named location {place['location']!r}")
            pose = known[place["location"]]
            return place, (pose.x, pose.y), resident_id
        if place is not None:
            self.core.check_on_map(place["x"], place["y"], "place")
            return place, (place["x"], place["y"]), resident_id
        if role is Role.TABLET:  # the help button: here, and whom the robot is with
            pose = self.core.pose()
            place = {"x": round(pose.x, 3), "y": round(pose.y, 3)}
            return place, (pose.x, pose.y), resident_id or self._resident_beside(pose)
        if resident_id is None:
            raise InvalidRequest("place", "give a place, a resident, or both")
        return None, self._resident_xy(resident_id), resident_id

    def _resident_beside(self, pose: Pose2D, reach: float = 2.0) -> str | None:
        near = []
        for t in self.core.persons():
            rid = self._resident_of_person(t["id"])
            d = math.hypot(t["x"] - pose.x, t["y"] - pose.y)
            if rid is not None and d <= reach:
                near.append((d, rid))
        return min(near)[1] if near else None

    def _resident_xy(self, resident_id: str) -> tuple[float, float] | None:
        r = self._resident(resident_id) or {}
        track = self.core.person(r["person_id"]) if r.get("person_id") else None
        if track is not None:
            return track["x"], track["y"]
        room = self.core.locations().get(r.get("room", ""))
        return None if room is None else (room.x, room.y)

    async def report(self, body: EmergencyBody, role: Role, person_id: str | None = None) -> tuple[dict[str, Any], bool]:
        """A report: the open emergency it belongs to (merged; False) or a new one, dispatched (True)."""
        now = self.core.epoch_now()
        stamp = now if body.stamp is None else body.stamp
        if stamp > now + 60.0:
            raise InvalidRequest("stamp", f"{stamp:.0f} lies {stamp - now:.0f} s in the future")
        place, xy, resident_id = self._where(body, role)
        async with self._lock:
            for e in sorted(self._open.values(), key=lambda o: o.created):
                if same_event(e, stamp, xy, resident_id, self.cfg.merge_window, self.cfg.merge_distance):
                    if e.resident_id is None and resident_id is not None:
                        e.resident_id = resident_id
                    if person_id is not None:
                        self._persons.setdefault(e.id, person_id)
                    self.stats["merged"] += 1
                    await self._note(e, "merged", {"kind": body.kind, "source": body.source, "place": place,
                                                   "by": role.value, "stamp": stamp})
                    return self._view(e), False
            e = Emergency(uuid.uuid4().hex[:12], body.kind, body.source, resident_id, place, stamp, xy=xy)
            if person_id is not None:
                self._persons[e.id] = person_id
            if role is Role.TABLET and body.place is None:  # the help button: the person is at the robot
                self._here.add(e.id)
            self._open[e.id] = e
            self.stats["reported"] += 1
            await self._note(e, "reported", {"kind": body.kind, "source": body.source, "by": role.value,
                                             "place": place, "resident_id": resident_id})
            self._dispatch(e)
            await self._note(e, "dispatched" if e.task_id else "not_dispatched", {"task_id": e.task_id},
                             State.DISPATCHED if e.task_id else None)
            await self._page_at_once(e, role, body)
            return self._view(e), True

    async def _page_at_once(self, e: Emergency, role: Role, body: EmergencyBody) -> None:
        """A stationary sensor's report pages staff now, while the robot goes to look; Help on the tablet calls them
        at the press (the dialogue then comforts instead of asking)."""
        if role is Role.SENSOR and e.alert_id is None:
            e.paged = True
            words = say("em.sensor_report", event=say(f"event.{e.kind}"), place=self._place_words(e))
            await self._raise(e, ALERT_KIND[e.kind], "critical",
                              f"{self._describe(e)}: reported by {body.source}; the robot is going to look", words)
        elif role is Role.TABLET and e.kind == "help" and e.alert_id is None:
            await self._call_staff(e, HELP, "Help was pressed on the tablet", say("why.help_pressed"))

    def _dispatch(self, e: Emergency) -> None:
        try:
            task = self.core.submit_task(TASK_TYPE, {"emergency_id": e.id}, self.cfg.priority)
        except MobikaError as err:  # e-stop latched, battery critical, shutting down: staff are called at once
            log.warning("emergency %s: the robot cannot go: %s", e.id, err)
            e.task_id = None
            self._spawn(self._robot_cannot(e, str(err), cannot_drive(err)))
            return
        e.task_id = task.id

    # ---- answers and staff -----------------------------------------------------------------------
    async def answer(self, eid: str, answer: str, by: str) -> dict[str, Any]:
        async with self._lock:
            e = await self._find(eid)
            dialogue = self._dialogues.get(eid)
            if dialogue is None or not dialogue.open or e.closed:
                raise Conflict(f"emergency {eid}: no question is open")
            question = dialogue.question
            outcome = dialogue.give(answer, self.core.epoch_now())
            e.dialogue = dialogue.view()
            await self._note(e, "answered", {"question": question, "answer": answer, "by": by})
            if outcome is None:
                await self._note(e, "asked", {"question": dialogue.question, "deadline": dialogue.deadline})
            else:
                why = say("why.answered", answer=say(f"answer.{answer}"), question=say(f"question.{question}"))
                await self._call_staff(e, outcome, f"answered {answer!r} to {question}", why)
            return self._view(e)

    async def on_site(self, eid: str, by: str) -> dict[str, Any]:
        async with self._lock:
            e = await self._find(eid)
            if e.closed or e.state is State.STAFF_ON_SITE:
                raise Conflict(f"emergency {eid} is {e.state.value}")
            self._close_dialogue(e)
            await self._note(e, "staff_on_site", {"by": by}, State.STAFF_ON_SITE)
            await self._alert_action(e, "acknowledge", by)
            self._release(e)
            return self._view(e)

    async def resolve(self, eid: str, by: str) -> dict[str, Any]:
        async with self._lock:
            e = await self._find(eid)
            if e.closed:
                raise Conflict(f"emergency {eid} is {e.state.value} already")
            self._close_dialogue(e)
            await self._note(e, "resolved", {"by": by}, State.RESOLVED)
            person, spot = self._helped.get(e.id) or (self._person_of(e), None)
            if person is not None:  # helped up: their lying before now no longer makes them the one to help
                now = self.core.epoch_now()
                self._cleared.update({pid: now for pid in to_clear(self.core.persons(), person, spot)})
            await self._alert_action(e, "resolve", by)
            self._release(e)
            return self._view(e)

    def _close_dialogue(self, e: Emergency) -> None:
        dialogue = self._dialogues.pop(e.id, None)
        if dialogue is not None and dialogue.open:
            dialogue.state = "timed_out"
            e.dialogue = dialogue.view()

    def _release(self, e: Emergency) -> None:
        behaviour = self._behaviours.get(e.id)
        task = self.core.task(e.task_id) if e.task_id else None
        if behaviour is not None and task is not None and task.state is TaskState.RUNNING:
            behaviour.release()
        elif task is not None and not task.state.final:
            self.core.cancel_task(task.id, f"emergency {e.state.value}")

    async def _alert_action(self, e: Emergency, action: str, by: str) -> None:
        if e.alert_id is None or not self.core.has_component("alerts"):
            return
        try:
            await getattr(self.core.component("alerts"), action)(e.alert_id, by)
        except MobikaError as err:  # acknowledged or resolved by staff already
            log.info("emergency %s: %s alert %s: %s", e.id, action, e.alert_id, err)

    def _describe(self, e: Emergency) -> str:
        r = self._resident(e.resident_id)
        who = r["name"] if r else (e.resident_id or "someone")
        return f"{who}, {e.kind} {self._where_text(e)}"

    def _where_text(self, e: Emergency) -> str:
        """The place by its name: a named location, or the one nearest the point (never metres)."""
        if e.place and "location" in e.place:
            return "at " + e.place["location"]
        known = self.core.locations()
        if e.xy is None or not known:
            return "at an unknown place"
        return "near " + min(known, key=lambda n: math.hypot(known[n].x - e.xy[0], known[n].y - e.xy[1]))

    def _place_words(self, e: Emergency) -> Where:
        """Where it happened, for people: the named location, or the point (named by the nearest location)."""
        if e.place and "location" in e.place:
            return Where(e.place["location"])
        return Where() if e.xy is None else Where(x=e.xy[0], y=e.xy[1])

    async def _raise(self, e: Emergency, kind: str, severity: str, message: str, words: Words) -> None:
        if not self.core.has_component("alerts"):
            log.error("no alerts service for: %s", message)
            await self._note(e, "alert_failed", {"message": message, "error": "no alerts service"})
            return
        place = e.place or ({"x": e.xy[0], "y": e.xy[1]} if e.xy else None)
        try:
            alert = await self.core.component("alerts").raise_alert(
                kind, severity, message, resident_id=e.resident_id, place=place, source="emergencies",
                dedupe_key=f"emergency:{e.id}:{severity}", words=words,
            )
        except MobikaError as err:
            log.error("emergency %s: raising the alert failed: %s", e.id, err)
            await self._note(e, "alert_failed", {"message": message, "error": str(err)})
            return
        e.alert_id = str(alert["id"])
        texts = {lang: {"title": w["title"], "body": w["body"]} for lang, w in (alert.get("texts") or {}).items()}
        await self._note(e, "alert", {"alert_id": e.alert_id, "kind": kind, "severity": severity, "message": message,
                                      "texts": texts})

    async def _call_staff(self, e: Emergency, outcome: str, why: str, why_words: Say) -> None:
        self._dialogues.pop(e.id, None)
        severity = "critical" if outcome == HELP else "warning"
        text = "needs help" if outcome == HELP else "says no help is needed (confirmed); please check"
        key = "needs_help" if outcome == HELP else "says_fine"
        if e.alert_id is not None:  # staff are called already: what the robot learnt goes to that alert
            if outcome == HELP:
                e.state = State.HELP_CALLED
            if e.paged or outcome == HELP:
                await self._add_to_alert(e, f"{text} ({why})", say(f"note.{key}", why=why_words))
            return
        self.stats["help_called"] += 1
        e.state = State.HELP_CALLED
        words = say(f"em.{key}", who=Who(e.resident_id), place=self._place_words(e), why=why_words)
        await self._raise(e, ALERT_KIND[e.kind], severity, f"{self._describe(e)}: {text} ({why})", words)

    async def _add_to_alert(self, e: Emergency, text: str, words: Say) -> None:
        alerts = self.core.component("alerts")
        try:
            await alerts.add_note(e.alert_id, text, words)
        except MobikaError as err:
            log.error("emergency %s: adding to alert %s failed: %s", e.id, e.alert_id, err)
        texts = in_every_language(words, scene_for(self.core, alerts.cfg.timezone, e.resident_id))
        await self._note(e, "alert_note", {"alert_id": e.alert_id, "text": text, "texts": texts})

    async def _robot_cannot(self, e: Emergency, why: str, reason: Say) -> None:
        async with self._lock:
            await self._note(e, "robot_cannot_respond", {"why": why})
            if e.alert_id is not None and not e.closed:
                await self._add_to_alert(e, f"the robot cannot go ({why})", say("note.robot_cannot", reason=reason))
            elif e.alert_id is None and not e.closed:
                e.state = State.HELP_CALLED
                words = say("em.robot_cannot", who=Who(e.resident_id), place=self._place_words(e), reason=reason)
                message = f"{self._describe(e)}: the robot cannot go ({why})"
                await self._raise(e, ALERT_KIND[e.kind], "critical", message, words)

    # ---- the tick: dialogue timeouts, task ends, fall detection ---------------------------------
    async def step(self) -> None:
        t = self.core.epoch_now()
        async with self._lock:
            for eid, dialogue in list(self._dialogues.items()):
                e = self._open.get(eid)
                question = dialogue.question
                if e is not None and dialogue.step(t) is not None:
                    e.dialogue = dialogue.view()
                    await self._note(e, "timed_out", {"question": question})
                    why = say("why.no_answer", question=say(f"question.{question}"))
                    await self._call_staff(e, HELP, f"no answer to {question}", why)
            for e in list(self._open.values()):
                task = self.core.task(e.task_id) if e.task_id else None
                if task is not None and task.state.final:
                    await self._task_ended(e, task)
                if e.closed and e.task_id is None:
                    self._open.pop(e.id, None)
                    self._persons.pop(e.id, None)
                    self._helped.pop(e.id, None)
                    self._here.discard(e.id)
        if self.cfg.detect_falls:
            for fall in self.falls.update(self._tracks(), t):
                await self._suspected(fall)

    async def _suspected(self, fall: Any) -> None:
        self.stats["suspected_falls"] += 1
        body = EmergencyBody(kind="fall", source="detector", place={"x": fall.x, "y": fall.y},
                             resident_id=self._resident_of_person(fall.person_id))
        try:
            await self.report(body, Role.DETECTOR, person_id=fall.person_id)
        except MobikaError as err:
            log.error("suspected fall of %s not reported: %s", fall.person_id, err)

    async def _task_ended(self, e: Emergency, task: Task) -> None:
        e.task_id = None
        self._behaviours.pop(e.id, None)
        detail = {"task_id": task.id, "state": task.state.value, "reason": task.reason, "detail": task.detail}
        if task.state is TaskState.SUCCEEDED or task.reason == Reason.SHUTDOWN or e.closed:
            await self._note(e, "task_ended", detail)
            return
        if task.reason == Reason.PREEMPTED and e.state not in (State.STAFF_ON_SITE,):
            self._dispatch(e)
            await self._note(e, "preempted", {**detail, "again": e.task_id})
            return
        await self._note(e, "task_ended", detail)
        if e.state is State.STAFF_ON_SITE:
            return
        why = f"{task.reason}" + (f": {task.detail}" if task.detail else "")
        what = "the robot did not get there" if e.state in BEFORE_ARRIVAL else "the robot's task ended"
        key = "not_there" if e.state in BEFORE_ARRIVAL else "task_ended"
        if e.alert_id is None:
            e.state = State.HELP_CALLED
            words = say(f"em.{key}", who=Who(e.resident_id), place=self._place_words(e))
            await self._raise(e, ALERT_KIND[e.kind], "critical", f"{self._describe(e)}: {what} ({why})", words)
        elif e.paged:
            e.state = State.HELP_CALLED
            await self._add_to_alert(e, f"{what} ({why})", say(f"note.{key}"))

    # ---- the response task -----------------------------------------------------------------------
    def _behaviour(self, task: Task) -> ResponseBehaviour:
        eid = task.params.get("emergency_id")
        e = self._open.get(eid)
        if e is None or e.closed:
            raise ValueError(f"emergency {eid} is not open")
        resident = self._resident(e.resident_id) or {}
        known = {n: p for n, p in self.core.locations().items() if n not in self.cfg.not_searched}
        first = None
        if e.place and "location" in e.place and e.place["location"] in known:
            first = e.place["location"]
        elif e.xy is not None and known:
            first = min(known, key=lambda n: math.hypot(known[n].x - e.xy[0], known[n].y - e.xy[1]))
        elif resident.get("room") in known:
            first = resident["room"]
        places = []
        if first is not None:
            f = known[first]
            rest = sorted((n for n in known if n != first), key=lambda n: math.hypot(known[n].x - f.x, known[n].y - f.y))
            places = [(n, known[n]) for n in [first, *rest[: self.cfg.search_adjacent]]]
        plan = ResponsePlan(
            e.xy, places, self.core.locations().get(self.cfg.home), self.cfg.search_radius,
            self.cfg.look_around_speed, self.cfg.reapproach, here=e.id in self._here,
            relocalize_wait=self.cfg.relocalize_wait, lying_fresh=self.cfg.lying_fresh,
        )
        behaviour = ResponseBehaviour(
            plan, self._tracks, lambda: self._person_of(e), self.falls.in_bed, self.core.navigate_behaviour,
            lambda pid: self.core.approach_behaviour(pid, "auto", self._preferred(e)),
            lambda event, detail: self._spawn(self._progress(e, event, detail)),
        )
        self._behaviours[e.id] = behaviour
        return behaviour

    def _tracks(self) -> list[dict[str, Any]]:
        """The tracks with their ages (and lying_age) for the response."""
        return with_ages(self.core.persons(), self.core.epoch_now(), self._cleared)

    def _person_of(self, e: Emergency) -> str | None:
        """The detector track of the person to help: the resident's, or the track a suspected fall was raised for."""
        resident = self._resident(e.resident_id) or {}
        return resident.get("person_id") or self._persons.get(e.id)

    def _preferred(self, e: Emergency) -> float | None:
        return (self._resident(e.resident_id) or {}).get("preferred_distance")

    def _spawn(self, coro: Any) -> None:
        job = asyncio.ensure_future(coro)
        self._jobs.add(job)
        job.add_done_callback(self._jobs.discard)

    async def _progress(self, e: Emergency, event: str, detail: dict[str, Any]) -> None:
        if event == "arrived":
            await self._arrived(e, detail)
            return
        async with self._lock:
            if e.closed and event not in ("returning", "relocalizing", "returned"):
                return
            if event == "searching":
                await self._note(e, event, detail, State.SEARCHING if e.state in BEFORE_ARRIVAL else None)
            elif event == "unseen":  # Help pressed at the tablet, nobody in view: call staff, stay here
                await self._note(e, event, detail)
                await self._call_staff(e, HELP, "Help was pressed on the tablet; the robot does not see the person",
                                       say("why.help_unseen"))
            elif event == "nobody_found":
                self.stats["nobody_found"] += 1
                await self._note(e, event, detail, State.NOBODY_FOUND)
                found = f"nobody found {self._where_text(e)} (searched {', '.join(detail['searched']) or 'nowhere'})"
                words = say("em.nobody_found", place=self._place_words(e), searched=Places(tuple(detail["searched"])))
                if e.alert_id is not None:  # staff were paged: the page stays critical and says so
                    await self._add_to_alert(e, f"{found}: please check in person", words)
                else:
                    await self._raise(e, "emergency", "warning", f"emergency: {found}", words)
            else:
                await self._note(e, event, detail)

    async def _arrived(self, e: Emergency, detail: dict[str, Any]) -> None:
        """Beside the person: the tablet to their posture's preset; once the axis reports it there (or after
        axis_wait), the timeline gets what it reported and the dialogue starts. The lock is not held meanwhile."""
        async with self._lock:
            if e.closed:
                return
            track = self.core.person(detail["person_id"]) if detail.get("person_id") else None
            if detail.get("person_id"):
                self._helped[e.id] = (detail["person_id"], None if track is None else (track["x"], track["y"]))
            posture = track["posture"] if track else "lying"
            await self._note(e, "arrived", {**detail, "posture": posture},
                             State.ARRIVED if e.state in BEFORE_ARRIVAL else None)
            try:
                target = await self.core.move_axis(posture)
            except MobikaError as err:
                target = None
                await self._note(e, "tablet_failed", {"preset": posture, "error": str(err)})
        waited = 0.0 if target is None else await self._axis_wait(posture)
        async with self._lock:
            if e.closed:
                return
            if target is not None:
                report = self.core.axis_report() or {}
                await self._note(e, "tablet", {
                    "preset": posture, "target": target, "height": report.get("height"),
                    "moving": report.get("moving"), "waited_s": round(waited, 2),
                })
            await self._ask(e)

    async def _axis_wait(self, preset: str) -> float:
        """Until the axis reports the tablet at ``preset``'s height, or axis_wait: the time waited [s]."""
        t0 = self.core.now()
        while not self.core.axis_at(preset) and self.core.now() - t0 < self.cfg.axis_wait:
            await self.core.sleep(0.1)
        return self.core.now() - t0

    async def _ask(self, e: Emergency) -> None:
        if (e.alert_id is not None and not e.paged) or e.state not in (State.ARRIVED,):
            return  # staff are called already (or on site): no question to ask (a sensor's page still asks)
        dialogue = Dialogue.start(self.core.epoch_now(), self.cfg.answer_timeout, self.cfg.confirm_timeout)
        self._dialogues[e.id] = dialogue
        e.dialogue = dialogue.view()
        await self._note(e, "asked", {"question": dialogue.question, "deadline": dialogue.deadline}, State.ASKING)

    async def _note(self, e: Emergency, event: str, detail: dict[str, Any], state: State | None = None) -> None:
        """Add a timeline entry (and the new state), store it, then tell the subscribers."""
        t = self.core.epoch_now()
        if state is not None:
            e.state = state
        entry = {"t": t, "event": event, "detail": {**detail, "state": e.state.value}}
        e.timeline.append(entry)
        await self.core.store.call(store.save, e, [entry], t)
        self.core.publish(TOPIC, self._view(e))
