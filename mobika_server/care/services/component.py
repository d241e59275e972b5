"""The services component: guide, transport and drinks_round task types, their kiosk prompts, answers and history."""

from __future__ import annotations

import asyncio
import logging
from typing import Any, ClassVar

from pydantic import ValidationError

from ...component import Component, Core
from ...errors import Conflict, InvalidRequest, MobikaError
from ...messages import Pose2D
from ...scopes import Scope
from ...store.db import utc_now
from ...tasks.manager import Behaviour
from ...tasks.model import Reason, Task, TaskState
from ..reminders.delivery import DeliveryBehaviour, DeliveryPlan
from . import store
from .config import ServicesConfig
from .drinks import DrinksRoundBehaviour
from .guide import PERSON_LOST, Seen
from .guide_task import GuideBehaviour
from .model import DRINKS_ROUND, GUIDE, MODELS, TRANSPORT, ServiceRequest
from .router import router
from .transport import TransportBehaviour

log = logging.getLogger(__name__)
TOPIC = "services"
TYPES = (GUIDE, TRANSPORT, DRINKS_ROUND)
FINAL = ("succeeded", "failed", "canceled")


class ServicesComponent(Component):
    """Builds each service task's behaviour from its params (so a scheduler's ``core.submit_task`` runs the same as
    ``POST /tasks``), shows its questions on the kiosk (topic ``services``), takes the answers, logs the outcomes."""

    name = "services"
    routers = (router,)
    topics: ClassVar = {TOPIC: Scope.SERVICES_REQUEST}
    migrations = store.MIGRATIONS
    cfg: ServicesConfig

    def __init__(self, core: Core, cfg: ServicesConfig) -> None:
        super().__init__(core, cfg)
        self._behaviours: dict[str, Behaviour] = {}
        self._jobs: set[asyncio.Task[Any]] = set()
        self.stats = {"guides": 0, "transports": 0, "drinks_rounds": 0, "preempted": 0, "lost": 0}

    @classmethod
    def section(cls, cfg: Any) -> ServicesConfig | None:
        sec = getattr(cfg, cls.name, None)
        return sec if sec is not None and sec.enabled else None

    async def start(self) -> None:
        for kind in TYPES:
            self.core.register_task_type(kind, self._factory)
        self.core.spawn("services.events", self._watch)

    async def close(self) -> None:
        for job in list(self._jobs):
            job.cancel()

    def diagnostics(self) -> dict[str, Any]:
        return {"running": len(self._behaviours), **self.stats}

    # ---- requests --------------------------------------------------------------------------------
    def submit(self, body: ServiceRequest, by: str | None = None) -> Task:
        """Check a request against the robot's locations and residents (422 naming the field) and queue it for
        ``by`` (the staff member or role who asked)."""
        params = body.model_dump(by_alias=True, exclude={"priority"})
        self._check(params)
        cfg = self.cfg.guide if body.type == GUIDE else self.cfg.transport
        priority = cfg.priority if body.priority is None else body.priority
        return self.core.submit_task(body.type, params, priority, by)

    async def take_me(self, to: str) -> Task:
        """The kiosk's "Take me to…": guide the tracked person nearest the robot (within kiosk_radius) to ``to``;
        with nobody tracked there, the robot can only drive ahead (a navigate task, as before guiding existed)."""
        if to not in self.core.cfg.tablet.destinations:
            raise InvalidRequest("to", f"{to!r} is not one of [tablet] destinations")
        pose = self.core.pose()
        near = sorted((abs(complex(p["x"] - pose.x, p["y"] - pose.y)), p["id"]) for p in self.core.persons())
        if not near or near[0][0] > self.cfg.kiosk_radius:
            log.info("take me to %s: nobody tracked within %.1f m, driving ahead", to, self.cfg.kiosk_radius)
            return await self.core.navigate_to(to, self.cfg.guide.priority)
        params = {"type": GUIDE, "resident": None, "person_id": near[0][1], "to": to, "here": True}
        self._check(params)
        task = self.core.submit_task(GUIDE, params, self.cfg.guide.priority)
        await self.core.flush_tasks()
        return task

    def _check(self, p: dict[str, Any]) -> None:
        known = self.core.locations()
        for key in ("to", "from") if p["type"] != DRINKS_ROUND else ():
            value = p.get(key)
            if value is None or value in known or (key == "to" and p["type"] == TRANSPORT and self._resident(value)):
                continue
            what = "location or resident" if key == "to" and p["type"] == TRANSPORT else "location"
            raise InvalidRequest(key, f"unknown {what} {value!r}")
        if p["type"] == GUIDE and p.get("resident") is not None:
            resident = self._resident(p["resident"])
            if resident is None:
                raise InvalidRequest("resident", f"no resident {p['resident']!r}")
            if resident["person_id"] is None:
                why = "has no person_id: the robot cannot tell them apart"
                raise InvalidRequest("resident", f"{p['resident']!r} {why}")
        for i, rid in enumerate(p.get("residents") or ()):
            if self._resident(rid) is None:
                raise InvalidRequest(f"residents[{i}]", f"no resident {rid!r}")

    def _resident(self, rid: str) -> dict[str, Any] | None:
        if not self.core.has_component("residents"):
            return None
        return self.core.component("residents").find(rid)

    async def answer(self, task_id: str, what: str, by: str) -> dict[str, Any]:
        """An answer to the running service task's question ('loaded', 'taken', 'refused'); 409 if it asks none."""
        behaviour = self._behaviours.get(task_id)
        task = self.core.task(task_id)
        if task is None:
            raise InvalidRequest("task_id", f"no task {task_id!r}")
        if behaviour is None or not hasattr(behaviour, "answer") or not behaviour.answer(what):
            raise Conflict(f"task {task_id} ({task.type}, {task.state.value}) is not waiting for {what!r}")
        log.info("task %s answered %r by %s", task_id, what, by)
        return task.as_dict()

    def behaviour(self, task_id: str) -> Behaviour | None:
        """The behaviour of a running service task (for its figures), or None."""
        return self._behaviours.get(task_id)

    async def history(self, resident_id: str | None, limit: int) -> list[dict[str, Any]]:
        return await self.core.store.call(store.query, resident_id, limit)

    # ---- behaviours ------------------------------------------------------------------------------
    def _factory(self, task: Task) -> Behaviour:
        """The behaviour of a service task; ValueError (the task fails 'invalid') for params that do not hold."""
        params = {k: v for k, v in task.params.items() if k != "here"}
        try:
            MODELS[task.type].model_validate(params)
            self._check(task.params)
        except (ValidationError, InvalidRequest) as err:
            raise ValueError(str(err)) from err
        say = self._sayer(task)
        if task.type == GUIDE:
            behaviour = self._guide(task, say)
        elif task.type == TRANSPORT:
            behaviour = TransportBehaviour(self.cfg.transport, task.params, self._go, say)
        else:
            behaviour = DrinksRoundBehaviour(
                self.cfg.transport, task.params["residents"], task.params["item"], self._finder, say,
                lambda rid, outcome, detail: self._log(task, rid, outcome, detail),
            )
        self._behaviours[task.id] = behaviour
        return behaviour

    def _guide(self, task: Task, say: Any) -> GuideBehaviour:
        p = task.params
        pid = p["person_id"] or self._resident(p["resident"])["person_id"]
        find = None if p.get("here") else (lambda: self._finder(p["resident"], pid))

        def sight(t: float) -> Seen | None:
            d = self.core.person(pid)
            return None if d is None else Seen(d["x"], d["y"], t - (self.core.epoch_now() - d["last_seen"]))

        def narrow(pose: Pose2D, ctx: Any) -> bool:
            return ctx.costmap.global_costmap().cost_at(pose.x, pose.y) >= self.cfg.guide.narrow_cost

        dest = (p["to"], self.core.locations()[p["to"]])
        cruise = self.cfg.guide.cruise
        if cruise is not None:
            cruise = min(cruise, self.core.cfg.robot.max_linear)
        return GuideBehaviour(self.cfg.guide, dest, pid, find, lambda goal: self.core.navigate_behaviour(goal, cruise),
                              sight, narrow, say)

    def _finder(self, rid: str | None, pid: str | None = None) -> Behaviour:
        """Search a resident's room and usual places and approach them the paper's way (a reminder's search)."""
        resident = self._resident(rid) if rid is not None else None
        known = self.core.locations()
        names = [] if resident is None else [resident["room"], *resident["usual_places"]]
        pid = pid or (resident or {}).get("person_id")
        mode = (resident or {}).get("mode", "auto")
        preferred = (resident or {}).get("preferred_distance")
        cfg = self.cfg.transport
        plan = DeliveryPlan(pid, [(n, known[n]) for n in names if n in known], mode, preferred, False, 0.0, 0,
                            cfg.look_around_speed, 1, 5.0)
        return DeliveryBehaviour(
            plan, find=lambda: self.core.person(pid) if pid else None, navigate=self.core.navigate_behaviour,
            approach=lambda: self.core.approach_behaviour(pid, mode, preferred), on_shown=lambda _ask: None,
            axis_at=self.core.axis_at,
        )

    def _go(self, target: str) -> Behaviour:
        known = self.core.locations()
        if target in known:
            return self.core.navigate_behaviour(known[target])
        return self._finder(target)

    def _sayer(self, task: Task) -> Any:
        def say(screen: str, data: dict[str, Any]) -> None:
            self._prompt(task, screen, data)
        return say

    def _prompt(self, task: Task, screen: str, data: dict[str, Any]) -> None:
        """A prompt for the kiosk (it shows and speaks it in the resident's language) on topic ``services``."""
        rid = task.params.get("resident")
        if task.type == TRANSPORT and self._resident(task.params["to"]) is not None:
            rid = task.params["to"]
        if task.type == DRINKS_ROUND:
            rid = data.get("resident")
        resident = self._resident(rid) if rid else None
        self.core.publish(TOPIC, {
            "event": "prompt", "screen": screen, "task": task.id, "task_type": task.type, "time": utc_now(), **data,
            "resident": None if resident is None else {
                "id": resident["id"], "name": resident["name"], "language": resident["language"],
                "form_of_address": resident.get("form_of_address", "")},
        })

    # ---- outcomes --------------------------------------------------------------------------------
    async def _watch(self) -> None:
        """Task events: a service task that ended is logged; a preempted one tells the person; a lost one alerts."""
        sub = self.core.subscribe("events", 1024)
        try:
            while True:
                ev = await sub.get()
                task = ev.get("task") if ev.get("kind") == "task" else None
                if task is None or task["type"] not in TYPES or task["state"] not in FINAL:
                    continue
                live = self.core.task(task["id"])
                if live is not None:
                    await self._ended(live)
        finally:
            sub.close()

    async def _ended(self, task: Task) -> None:
        behaviour = self._behaviours.pop(task.id, None)
        self.stats[{GUIDE: "guides", TRANSPORT: "transports", DRINKS_ROUND: "drinks_rounds"}[task.type]] += 1
        if task.state is TaskState.CANCELED and task.reason == Reason.PREEMPTED:
            self.stats["preempted"] += 1
            self._prompt(task, "preempted", {"detail": task.detail})
        if task.type == DRINKS_ROUND:
            return  # each resident's outcome is logged as it happens
        rid = task.params.get("resident") or (task.params["to"] if self._resident(task.params["to"]) else None)
        outcome = task.state.value if task.reason is None else f"{task.state.value}: {task.reason}"
        await self._write(task, rid, outcome, task.detail or "")
        if task.reason == PERSON_LOST and isinstance(behaviour, GuideBehaviour):
            self.stats["lost"] += 1
            await self._left_alone(task, rid, behaviour)

    async def _left_alone(self, task: Task, rid: str | None, behaviour: GuideBehaviour) -> None:
        """A resident lost on the way is left somewhere unexpected unless last seen at the destination or their room."""
        last = behaviour.pace.last
        if last is None or not self.core.has_component("alerts"):
            return
        resident = self._resident(rid) if rid else None
        known = self.core.locations()
        expected = (task.params["to"], (resident or {}).get("room"))
        place = unexpected_place((last.x, last.y), expected, known, self.cfg.guide.expected_radius)
        if place is None:
            return
        who = resident["name"] if resident else task.params["person_id"]
        message = (f"{who} stopped following the robot on the way to {task.params['to']}: last seen at "
                   f"({last.x:.1f}, {last.y:.1f}) m, near {place}")
        try:
            await self.core.component("alerts").raise_alert(
                "resident_left", "warning", message, resident_id=rid, place={"location": place} if place else None,
                source="services", dedupe_key=f"resident_left:{task.id}",
            )
        except MobikaError as err:
            log.error("raising the alert for guide %s failed: %s", task.id, err)

    def _log(self, task: Task, rid: str, outcome: str, detail: str) -> None:
        job = asyncio.ensure_future(self._write(task, rid, outcome, detail))
        self._jobs.add(job)
        job.add_done_callback(self._jobs.discard)

    async def _write(self, task: Task, rid: str | None, outcome: str, detail: str) -> None:
        row = {"at": utc_now(), "resident_id": rid, "task_id": task.id, "service": task.type, "outcome": outcome,
               "detail": detail}
        try:
            await self.core.store.call(store.insert, row)
        except MobikaError as err:
            log.error("the service log could not be written: %s", err)
        self.core.publish(TOPIC, {"event": "logged", **row})


def unexpected_place(
    at: tuple[float, float], expected: tuple[str | None, ...], known: dict[str, Pose2D], radius: float
) -> str | None:
    """The named place nearest ``at`` [m] when that is farther than ``radius`` from every ``expected`` place (the
    resident is somewhere unexpected), else None; "" when no place is known at all."""
    def dist(name: str) -> float:
        return abs(complex(known[name].x - at[0], known[name].y - at[1]))

    if any(name in known and dist(name) <= radius for name in expected if name):
        return None
    return min(known, key=dist, default="")
