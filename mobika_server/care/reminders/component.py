"""The reminders component: stores occurrences ahead, delivers each as a motion task, escalates, recovers."""

from __future__ import annotations

import asyncio
import functools
import json
import logging
import uuid
from datetime import datetime
from typing import Any, ClassVar
from zoneinfo import ZoneInfo

from ...component import Component, Core
from ...config_base import Section
from ...errors import BatteryCritical, Conflict, EstopLatched, InvalidRequest, MobikaError
from ...isolated import call_isolated
from ...scopes import Scope
from ...store.db import utc_now
from ...tasks.model import STUCK_REASONS, Reason, Task, TaskState
from ...wording.reasons import cannot_drive
from ...wording.say import At, Say, Who, say
from .delivery import NOT_FOUND, UNANSWERED, DeliveryBehaviour, DeliveryPlan
from .given import record_given
from .ics import PRELOAD, parse_calendar
from .model import ANSWER_STATE, ANSWERABLE, OPEN, NotFound, ReminderBody, State
from .router import router
from .schedule import Recurrence, parse_schedule, preview
from .scheduler import ReminderScheduler
from .store import (
    MIGRATIONS,
    Occurrence,
    get_occurrence,
    histories,
    insert_occurrences,
    insert_reminder,
    iso,
    load_open,
    load_reminders,
    query_occurrences,
    save_state,
)

log = logging.getLogger(__name__)
TASK_TYPE = "reminder"
SEVERITY = {"medication": "warning", "appointment": "warning", "drink": "info", "custom": "info"}


class Reminders(Component):
    """Reminder schedules → stored occurrences → delivery tasks → answers, escalations; see the README."""

    name = "reminders"
    routers = (router,)
    topics: ClassVar = {"reminders": Scope.REMINDERS_ANSWER}
    migrations = MIGRATIONS

    def __init__(self, core: Core, cfg: Section) -> None:
        super().__init__(core, cfg)
        self.scheduler = ReminderScheduler()
        self._reminders: dict[str, dict[str, Any]] = {}
        self._rules: dict[str, Recurrence] = {}
        self._open: dict[int, Occurrence] = {}
        self._sources: dict[str, str] = {}  # an imported event's key -> its reminder
        self._behaviours: dict[int, DeliveryBehaviour] = {}
        self._awaiting: dict[int, tuple[int, float]] = {}  # sent to the kiosk, not acknowledged: id -> (ask, sent at)
        self._jobs: set[asyncio.Task[Any]] = set()
        self._lock = asyncio.Lock()
        self._importing = asyncio.Lock()  # one calendar import at a time: an event's key is looked up, then stored
        self.residents: Any = None
        self.stats = {"delivered": 0, "late": 0, "missed": 0, "escalated": 0, "recovered": 0}

    @classmethod
    def section(cls, cfg: Any) -> Section | None:
        sec = getattr(cfg, cls.name, None)
        residents = getattr(cfg, "residents", None)
        return sec if sec is not None and sec.enabled and residents is not None and residents.enabled else None

    # ---- lifecycle -------------------------------------------------------------------------------
    async def start(self) -> None:
        self.residents = self.core.component("residents")
        self.residents.on_delete(self._resident_deleted)
        for rid, body, cursor, created, updated, source, by in await self.core.store.call(load_reminders):
            stored = ReminderBody.model_validate(body, strict=False, context={"stored": True})
            self._install(rid, stored, created, updated, cursor, source, by)
        now = self.core.epoch_now()
        for occ in await self.core.store.call(load_open):
            reminder = self._reminders.get(occ.reminder_id)
            if reminder is None or (occ.state is State.SHOWN and not reminder["needs_confirmation"]):
                continue  # shown without a confirmation to wait for is where it ended
            self._open[occ.id] = occ
            if occ.state in (State.DELIVERING, State.SHOWN):  # its task ended with the old process: ask again, now
                detail = "delivery interrupted by a restart" if occ.state is State.DELIVERING else (
                    f"shown (ask {occ.asks}) and unanswered when a restart interrupted it: asked again")
                occ.state = State.SCHEDULED if occ.asks == 0 else State.SNOOZED
                self.stats["recovered"] += 1
                await self._save(occ, now, "restart", detail, next_at=now)
        self.core.register_task_type(TASK_TYPE, self._behaviour)
        self.core.spawn("reminders.scheduler", self._run)

    async def close(self) -> None:
        for job in list(self._jobs):
            job.cancel()

    async def _run(self) -> None:
        while True:
            await self.step()
            await self.core.sleep(self.cfg.tick)

    def diagnostics(self) -> dict[str, Any]:
        return {"reminders": len(self._reminders), "open_occurrences": len(self._open), **self.stats}

    # ---- reminders -------------------------------------------------------------------------------
    def _install(
        self, rid: str, body: ReminderBody, created: str, updated: str, cursor: float, source: str | None,
        by: str | None = None,
    ) -> None:
        resident = self.residents.find(body.resident_id)
        tz = body.schedule.timezone or (resident["timezone"] if resident else "UTC")
        rule = parse_schedule(body.schedule.start, tz, body.schedule.rrule)
        data = body.model_dump()
        data["schedule"]["timezone"] = tz
        self._reminders[rid] = {"id": rid, **data, "source": source, "created_at": created, "updated_at": updated,
                                "changed_by": by}
        if source is not None:
            self._sources[source] = rid
        self._rules[rid] = rule
        self.scheduler.set(rid, rule, cursor)

    def _validate(self, body: ReminderBody) -> Recurrence:
        resident = self.residents.find(body.resident_id)
        if resident is None:
            raise InvalidRequest("resident_id", f"no resident {body.resident_id!r}")
        return parse_schedule(body.schedule.start, body.schedule.timezone or resident["timezone"], body.schedule.rrule)

    def list(self, resident_id: str | None = None) -> list[dict[str, Any]]:
        out = [r for r in self._reminders.values() if resident_id is None or r["resident_id"] == resident_id]
        return [self._with_next(r) for r in out]

    def get(self, rid: str) -> dict[str, Any]:
        if rid not in self._reminders:
            raise NotFound(f"no reminder {rid!r}")
        return self._with_next(self._reminders[rid])

    def preview(self, rid: str, days: int) -> dict[str, Any]:
        """The coming occurrences of a stored reminder over ``days`` days (NotFound if there is none)."""
        if rid not in self._reminders:
            raise NotFound(f"no reminder {rid!r}")
        r = self._reminders[rid]
        return {"timezone": r["schedule"]["timezone"], "days": days,
                "occurrences": preview(self._rules[rid], self.core.epoch_now(), days)}

    def preview_body(self, body: ReminderBody, days: int) -> dict[str, Any]:
        """The same for a reminder not saved yet (the form): validated as create would (422 naming the field)."""
        rule = self._validate(body)
        return {"timezone": str(rule.start.tzinfo), "days": days,
                "occurrences": preview(rule, self.core.epoch_now(), days)}

    def _with_next(self, r: dict[str, Any]) -> dict[str, Any]:
        nxt = next(self._rules[r["id"]].iter_after(self.core.epoch_now()), None)
        return {**r, "next_due": iso(nxt)}

    async def create(self, body: ReminderBody, source: str | None = None, by: str = "operator") -> dict[str, Any]:
        """A new reminder; ``by`` (the staff member's name, else the role) is kept as ``changed_by``."""
        self._validate(body)
        if len(self._reminders) >= self.cfg.max_reminders:
            raise Conflict(f"{self.cfg.max_reminders} reminders at most ([reminders] max_reminders)")
        rid, now, at = uuid.uuid4().hex[:12], utc_now(), self.core.epoch_now()
        await self.core.store.call(
            insert_reminder, rid, body.resident_id, json.dumps(body.model_dump()), at, now, source, by
        )
        self._install(rid, body, now, now, at, source, by)
        await self.step()
        return self.get(rid)

    async def import_ics(
        self, data: bytes, resident_id: str, kind: str, days: float, lead: float, by: str = "operator"
    ) -> list[tuple[str, dict[str, Any]]]:
        """Every event of an .ics calendar as a reminder, (how, reminder) with how in created | updated | unchanged.

        Idempotent: an event already imported for this resident (same UID and RECURRENCE-ID) updates its reminder
        if it changed and is left alone if not. All or nothing on bad input (422 naming 'calendar' or the field).
        """
        resident = self.residents.find(resident_id)
        if resident is None:
            raise InvalidRequest("resident", f"no resident {resident_id!r}")
        args = (data, resident_id, kind, ZoneInfo(resident["timezone"]), self.core.utc_now(), days, lead,
                self.cfg.import_max_events)
        work = functools.partial(call_isolated, parse_calendar, args, self.cfg.import_budget, "calendar", PRELOAD)
        keyed = await asyncio.get_running_loop().run_in_executor(None, work)
        for _, body in keyed:
            self._validate(body)
        out = []
        async with self._importing:
            for key, body in keyed:
                source = f"ics:{resident_id}:{key}"
                rid = self._sources.get(source)
                if rid is None:
                    out.append(("created", await self.create(body, source, by)))
                elif self._body_of(rid) == body.model_dump():
                    out.append(("unchanged", self.get(rid)))
                else:
                    out.append(("updated", await self.replace(rid, body, by)))
        return out

    def _body_of(self, rid: str) -> dict[str, Any]:
        """The reminder as its ReminderBody dump (without id, next due, source and times)."""
        return {k: v for k, v in self._reminders[rid].items() if k in ReminderBody.model_fields}

    async def replace(self, rid: str, body: ReminderBody, by: str = "operator") -> dict[str, Any]:
        old = self.get(rid)
        self._validate(body)
        now, at = utc_now(), self.core.epoch_now()
        data = json.dumps(body.model_dump())
        await self.core.store.call(
            lambda c: c.execute(
                "UPDATE reminders SET body = ?, resident_id = ?, cursor = ?, updated_at = ?, changed_by = ?"
                " WHERE id = ?",
                (data, body.resident_id, at, now, by, rid),
            ) and c.commit()
        )
        changed = "the reminder was changed"
        await self._cancel_open(rid, lambda o: o.state is State.SCHEDULED and o.due > at, changed, by)
        self._install(rid, body, old["created_at"], now, at, old["source"], by)
        await self.step()
        return self.get(rid)

    async def delete(self, rid: str, why: str = "the reminder was deleted", by: str = "operator") -> None:
        self.get(rid)
        now = utc_now()
        await self.core.store.call(
            lambda c: c.execute(
                "UPDATE reminders SET deleted_at = ?, changed_by = ? WHERE id = ?", (now, by, rid)
            ) and c.commit()
        )
        self.scheduler.remove(rid)
        await self._cancel_open(rid, lambda o: True, why, by)
        source = self._reminders.pop(rid)["source"]
        self._sources.pop(source, None)
        del self._rules[rid]

    async def _resident_deleted(self, resident_id: str) -> None:
        for rid in [r for r, v in self._reminders.items() if v["resident_id"] == resident_id]:
            await self.delete(rid, "the resident was deleted")

    async def _cancel_open(self, rid: str, which: Any, why: str, by: str) -> None:
        t = self.core.epoch_now()
        for occ in [o for o in self._open.values() if o.reminder_id == rid and which(o)]:
            self._end_task(occ, why)
            occ.state = State.CANCELED
            await self._save(occ, t, by, why)

    # ---- occurrences -----------------------------------------------------------------------------
    async def occurrences(
        self, t0: float | None, t1: float | None, resident: str | None, state: str | None
    ) -> list[dict[str, Any]]:
        return await self.core.store.call(query_occurrences, t0, t1, resident, state, self.cfg.list_limit)

    async def occurrence(self, oid: int) -> dict[str, Any]:
        occ = self._open.get(oid) or await self.core.store.call(get_occurrence, oid)
        if occ is None:
            raise NotFound(f"no occurrence {oid}")
        hist = await self.core.store.call(histories, [oid])
        return occ.view(hist.get(oid, []))

    async def answer(
        self, oid: int, action: str, by: str, seconds: float | None = None, note: str = "", at: str | None = None
    ) -> dict[str, Any]:
        """The resident (tablet) or staff answered: confirm, snooze or decline; or staff gave the dose ("given" at
        ``at``, default now: confirmed, the history names them and the time)."""
        async with self._lock:
            occ = self._open.get(oid) or await self.core.store.call(get_occurrence, oid)
            if occ is None:
                raise NotFound(f"no occurrence {oid}")
            if occ.state not in ANSWERABLE[action]:
                raise Conflict(f"occurrence {oid} is {occ.state.value}: it cannot be answered with {action!r}")
            t = self.core.epoch_now()
            answered, texts = t, None
            if action == "given":  # 409 before it is due, 422 naming `at` for a time in the future
                zone = (self.residents.find(occ.resident_id) or {}).get("timezone") or "UTC"
                answered, note, texts = record_given(oid, occ.due, at, t, by, zone)
            behaviour = self._behaviours.get(oid)
            self._awaiting.pop(oid, None)  # answered on the kiosk: it was seen, whatever became of the ack
            occ.state = ANSWER_STATE[action]
            if action == "snooze":
                wait = seconds or self.cfg.snooze
                detail = f"again at {iso(t + wait)}"
                await self._save(occ, t, by, (note + "; " if note else "") + detail, next_at=t + wait)
            else:
                occ.answered_at = answered
                await self._save(occ, t, by, note, texts=texts)
            if behaviour is not None:
                behaviour.answer(action)
            self.core.publish("reminders", {"event": "hide", "occurrence_id": oid, "state": occ.state.value})
            if occ.state in (State.CONFIRMED, State.DECLINED) and occ.alert_id:
                await self._resolve_alert(occ.alert_id, by)  # answered: no longer unconfirmed
            if occ.state is State.DECLINED:
                await self._declined(occ, t, by)
            return occ.view()

    async def _resolve_alert(self, alert_id: str, by: str) -> None:
        if not self.core.has_component("alerts"):
            return
        try:
            await self.core.component("alerts").resolve(alert_id, by)
        except MobikaError as err:
            log.warning("resolving alert %s failed: %s", alert_id, err)

    async def _declined(self, occ: Occurrence, t: float, by: str) -> None:
        """A declined reminder is an alert of kind reminder_declined at the severity [reminders.declined] gives its kind."""
        severity = getattr(self.cfg.declined, occ.kind)
        if severity != "none":
            await self._alert(occ, t, "reminder_declined", f"declined on the {by}", say("rem.declined"), severity)

    async def _save(
        self, occ: Occurrence, t: float, by: str, detail: str, next_at: float | None = None,
        texts: dict[str, str] | None = None,
    ) -> None:
        """Write the occurrence's new state and its history line (``texts``: its words for people); only then is it
        acted on."""
        occ.updated_at = t
        if next_at is not None:
            occ.next_at = next_at
        await self.core.store.call(save_state, occ, by, detail, texts)
        self.core.publish("reminders", {"event": "state", "occurrence": occ.view()})
        if occ.state in OPEN:
            self._open[occ.id] = occ
        else:
            self._open.pop(occ.id, None)
            self._behaviours.pop(occ.id, None)
            self._awaiting.pop(occ.id, None)

    # ---- the scheduler step ----------------------------------------------------------------------
    async def step(self) -> None:
        """Store what falls due within the horizon, then act on every open occurrence whose time has come."""
        async with self._lock:
            t = self.core.epoch_now()
            await self._materialize(t)
            for occ in sorted(self._open.values(), key=lambda o: (o.due, o.id)):
                if occ.id in self._open:
                    await self._act(occ, t)

    async def _materialize(self, t: float) -> None:
        due = self.scheduler.pop_until(t + self.cfg.horizon)
        if not due:
            return
        items, cursors = [], {}
        for rid, at in due:
            r = self._reminders[rid]
            items.append((rid, r["resident_id"], r["kind"], r["title"], at))
            cursors[rid] = at
        for occ in await self.core.store.call(insert_occurrences, items, cursors, t):
            self._open[occ.id] = occ
            self.core.publish("reminders", {"event": "state", "occurrence": occ.view()})

    def _late_end(self, occ: Occurrence) -> float:
        return occ.due + self._reminders[occ.reminder_id]["late_window"]

    def _deadline(self, occ: Occurrence) -> float:
        return occ.due + self._reminders[occ.reminder_id]["escalate_after"]

    def _window_end(self, occ: Occurrence) -> float:
        """Until when a delivery may (re)start: the late window before the first ask, the deadline after it."""
        return self._late_end(occ) if occ.asks == 0 else self._deadline(occ)

    async def _act(self, occ: Occurrence, t: float) -> None:
        task = self.core.task(occ.task_id) if occ.task_id else None
        if task is not None and task.state.final:
            if occ.state in (State.DELIVERING, State.SHOWN):
                await self._task_ended(occ, task, t)
                return
            occ.task_id, task = None, None
        if occ.id in self._awaiting:
            await self._check_ack(occ, t)
            return
        if t < occ.next_at:
            return
        if occ.state in (State.SCHEDULED, State.SNOOZED):
            kiosk = self._kiosk()
            if kiosk is not None and kiosk.offline_for() >= kiosk.cfg.offline_alert_after:
                await self._tablet_offline(occ, t, f"no kiosk online for {kiosk.offline_for():.0f} s")
                return
            if t > self._window_end(occ):
                if occ.asks == 0:
                    await self._miss(occ, t, "not delivered within its late window")
                else:
                    await self._escalate(occ, t, "reminder_unconfirmed", "not confirmed by its deadline",
                                         say("rem.not_confirmed"))
                return
            await self._deliver(occ, t)
        elif occ.state is State.DELIVERING:
            if task is None or t >= self._deadline(occ) or (task.state is TaskState.QUEUED and t > self._window_end(occ)):
                self._end_task(occ, "out of time")
                if occ.asks == 0 and t <= self._deadline(occ):
                    await self._miss(occ, t, "the robot was busy for the whole late window")
                else:
                    await self._escalate(occ, t, "reminder_unconfirmed", "not confirmed by its deadline",
                                         say("rem.not_confirmed"))
        elif occ.state is State.SHOWN and t >= self._deadline(occ):
            self._end_task(occ, "out of time")
            await self._escalate(occ, t, "reminder_unconfirmed", f"shown {occ.asks} times, not confirmed",
                                 say("rem.shown_unconfirmed", n=occ.asks))

    async def _deliver(self, occ: Occurrence, t: float) -> None:
        occ.state = State.DELIVERING
        occ.attempts += 1
        lateness = t - occ.due
        detail = f"attempt {occ.attempts}" + (f", {lateness / 60:.0f} min after due" if lateness >= 60 else "")
        nxt = min(self._window_end(occ), self._deadline(occ))
        await self._save(occ, t, "scheduler", detail, next_at=nxt)
        await self._submit(occ, t)

    async def _submit(self, occ: Occurrence, t: float) -> None:
        try:
            task = self.core.submit_task(TASK_TYPE, {"occurrence_id": occ.id}, self.cfg.priority)
        except MobikaError as err:  # e-stop latched, battery critical, shutting down: the next tick tries again
            occ.state = State.SCHEDULED if occ.asks == 0 else State.SNOOZED
            occ.next_at = t + 10.0
            log.info("reminder %s not submitted: %s", occ.id, err)
            if occ.alert_id is None and isinstance(err, (EstopLatched, BatteryCritical)):  # staff hear of it now
                why = f"the robot cannot bring it: {err}; it keeps trying"
                words = say("rem.cannot_bring", reason=cannot_drive(err))
                await self._alert(occ, t, "reminder_undeliverable", why, words)
            return
        occ.task_id = task.id

    async def _task_ended(self, occ: Occurrence, task: Task, t: float) -> None:
        occ.task_id = None
        self._behaviours.pop(occ.id, None)
        if task.state is TaskState.SUCCEEDED:  # answered, or shown without a confirmation: those set the state
            return
        if task.state is TaskState.CANCELED:
            if task.reason == Reason.SHUTDOWN:
                return
            if task.reason == Reason.PREEMPTED:
                occ.state = State.DELIVERING
                await self._save(occ, t, "robot", f"preempted ({task.detail}); queued again")
                await self._submit(occ, t)
                return
            occ.state = State.SCHEDULED if occ.asks == 0 else State.SNOOZED
            retry = t + self.cfg.search_retry
            await self._save(occ, t, "robot", f"task canceled ({task.reason}); again at {iso(retry)}", next_at=retry)
        elif task.reason == UNANSWERED and (kiosk := self._kiosk()) is not None and not kiosk.kiosk_online():
            await self._tablet_offline(occ, t, f"no kiosk online to show it ({task.detail})")
        elif task.reason == UNANSWERED:
            await self._escalate(occ, t, "reminder_unconfirmed", f"no answer ({task.detail})", say("rem.no_answer"))
        else:
            retry = t + self.cfg.search_retry
            kind = "resident_not_found" if task.reason == NOT_FOUND else "reminder_unconfirmed"
            if retry <= self._window_end(occ) and retry < self._deadline(occ):
                occ.state = State.SCHEDULED if occ.asks == 0 else State.SNOOZED
                await self._save(occ, t, "robot", f"{task.reason} ({task.detail}); again at {iso(retry)}", next_at=retry)
                if task.reason in STUCK_REASONS and occ.alert_id is None:  # stuck: staff hear of it now
                    why = f"the robot is stuck ({task.reason}); it tries again at {self._clock(retry, occ)}"
                    await self._alert(occ, t, "reminder_undeliverable", why, say("rem.stuck", at=At(retry)))
            else:
                words = say("rem.not_found" if kind == "resident_not_found" else "rem.failed")
                await self._escalate(occ, t, kind, f"{task.reason} ({task.detail})", words)

    def _end_task(self, occ: Occurrence, why: str) -> None:
        if occ.task_id is not None:
            self.core.cancel_task(occ.task_id, why)
            occ.task_id = None
        self._behaviours.pop(occ.id, None)

    async def _miss(self, occ: Occurrence, t: float, why: str) -> None:
        occ.state = State.MISSED
        await self._save(occ, t, "scheduler", why)
        self.stats["missed"] += 1
        await self._alert(occ, t, "reminder_unconfirmed", f"missed: {why}", say("rem.missed"))

    async def _tablet_offline(self, occ: Occurrence, t: float, why: str) -> None:
        """Nobody could see it: escalated as 'tablet offline', never as 'no answer'."""
        self._end_task(occ, "tablet offline")
        self._awaiting.pop(occ.id, None)
        await self._escalate(occ, t, "reminder_unconfirmed", f"tablet offline: {why}", say("rem.tablet_offline"))

    async def _escalate(self, occ: Occurrence, t: float, kind: str, why: str, words: Say) -> None:
        occ.state = State.ESCALATED
        await self._save(occ, t, "scheduler", f"{kind}: {why}")
        self.stats["escalated"] += 1
        await self._alert(occ, t, kind, why, words)

    async def _alert(
        self, occ: Occurrence, t: float, kind: str, why: str, words: Say, severity: str | None = None
    ) -> None:
        """Raise ``kind`` for the occurrence: ``why`` for the engineers' message, ``words`` (a phrase) for people."""
        resident = self.residents.find(occ.resident_id) or {"name": occ.resident_id, "room": None}
        message = f"{resident['name']}: {occ.kind} '{occ.title}' due {self._clock(occ.due, occ, day=True)}: {why}"
        said = say("rem.body", who=Who(occ.resident_id), what=say(f"reminder.{occ.kind}"), title=occ.title,
                   due=At(occ.due, day=True), why=words)
        if not self.core.has_component("alerts"):
            log.warning("no alerts service for: %s", message)
            return
        dedupe = {"resident_not_found": f"resident_not_found:{occ.resident_id}",
                  "reminder_declined": f"reminder_declined:{occ.id}"}.get(kind, f"reminder:{occ.id}")
        place = {"location": resident["room"]} if resident.get("room") else None
        if severity is None:
            severity = "warning" if kind == "resident_not_found" else SEVERITY[occ.kind]
        try:
            alert = await self.core.component("alerts").raise_alert(
                kind, severity, message, resident_id=occ.resident_id, place=place, source="reminders",
                dedupe_key=dedupe, words=said,
            )
        except MobikaError as err:
            log.error("raising the alert for occurrence %s failed: %s", occ.id, err)
            return
        occ.alert_id = str(alert["id"])
        await self._save(occ, t, "scheduler", f"alert {occ.alert_id}")

    def _clock(self, t: float, occ: Occurrence, day: bool = False) -> str:
        """UNIX time ``t`` on the resident's wall clock, 24 h, no seconds: "08:00" or "08:00 on 2026-10-25 (zone)"."""
        name = (self.residents.find(occ.resident_id) or {}).get("timezone") or "UTC"
        local = datetime.fromtimestamp(t, ZoneInfo(name))
        return local.strftime("%H:%M on %Y-%m-%d") + f" ({name})" if day else local.strftime("%H:%M")

    # ---- the delivery task -----------------------------------------------------------------------
    def _behaviour(self, task: Task) -> DeliveryBehaviour:
        oid = task.params.get("occurrence_id")
        occ = self._open.get(oid)
        if occ is None or occ.state is not State.DELIVERING:
            raise ValueError(f"occurrence {oid} is not being delivered")
        reminder = self._reminders[occ.reminder_id]
        resident = self.residents.find(occ.resident_id)
        if resident is None:
            raise ValueError(f"resident {occ.resident_id!r} is gone")
        known = self.core.locations()
        places = [(n, known[n]) for n in [resident["room"], *resident["usual_places"]] if n in known]
        plan = DeliveryPlan(
            resident["person_id"], places, resident["mode"], resident["preferred_distance"],
            reminder["needs_confirmation"], reminder["reask_interval"], reminder["reask_count"],
            self.cfg.look_around_speed, self.cfg.reapproach, self.cfg.axis_wait,
        )
        pid = resident["person_id"]
        behaviour = DeliveryBehaviour(
            plan,
            find=lambda: self.core.person(pid) if pid else None,
            navigate=self.core.navigate_behaviour,
            approach=lambda: self.core.approach_behaviour(pid, resident["mode"], resident["preferred_distance"]),
            on_shown=lambda asks: self._spawn(self._shown(occ, asks)),
            axis_at=self.core.axis_at,
        )
        self._behaviours[oid] = behaviour
        return behaviour

    def _spawn(self, coro: Any) -> None:
        job = asyncio.ensure_future(coro)
        self._jobs.add(job)
        job.add_done_callback(self._jobs.discard)

    def _kiosk(self) -> Any:
        """The tablet component when a reminder must be acknowledged by a kiosk to count as shown, else None."""
        if not self.core.has_component("tablet"):
            return None
        tablet = self.core.component("tablet")
        return tablet if tablet.cfg.require_kiosk else None

    async def _shown(self, occ: Occurrence, asks: int) -> None:
        """At the resident: tablet to their preset, then the reminder to the kiosk; shown when it acknowledges."""
        kiosk = self._kiosk()
        if kiosk is None:
            await self._show(occ, asks)
            return
        async with self._lock:
            if occ.state not in (State.DELIVERING, State.SHOWN) or occ.id not in self._open:
                return
            t = self.core.epoch_now()
            if not kiosk.kiosk_online():
                await self._tablet_offline(occ, t, f"no kiosk online at the resident (ask {asks})")
                return
            await self._move_tablet(occ)
            occ.asks += 1
            self._awaiting[occ.id] = (asks, t)
            await self._save(occ, t, "robot", f"at the resident: sent to the tablet (ask {asks}){self._axis_text()}")
            self._publish_show(occ, asks)

    async def seen(self, oid: int, ask: int, by: str) -> dict[str, Any]:
        """A kiosk acknowledged the show event ``ask`` of occurrence ``oid``: it is shown now."""
        async with self._lock:
            occ = self._open.get(oid)
            if occ is None:
                raise NotFound(f"no open occurrence {oid}")
            waiting = self._awaiting.get(oid)
            if waiting is None or waiting[0] != ask:
                raise Conflict(f"occurrence {oid} is {occ.state.value}: it is not waiting for ask {ask} to be seen")
            del self._awaiting[oid]
            t = self.core.epoch_now()
            occ.shown_at = t if occ.shown_at is None else occ.shown_at  # the first show
            occ.state = State.SHOWN
            await self._save(occ, t, by, f"shown (ask {ask})", next_at=self._deadline(occ))
            self._count_shown(occ, ask, t)
            if not self._reminders[occ.reminder_id]["needs_confirmation"]:
                self._open.pop(occ.id, None)  # nothing to wait for: shown is where it ends
            return occ.view()

    async def _check_ack(self, occ: Occurrence, t: float) -> None:
        kiosk = self._kiosk()
        ask, sent = self._awaiting[occ.id]
        timeout = kiosk.cfg.ack_timeout if kiosk is not None else 0.0
        if t - sent >= timeout:
            await self._tablet_offline(occ, t, f"the kiosk did not acknowledge ask {ask} within {timeout:.0f} s")

    def _count_shown(self, occ: Occurrence, asks: int, t: float) -> None:
        if asks == 1:
            self.stats["delivered"] += 1
            if t - occ.due > 60.0:
                self.stats["late"] += 1

    async def _move_tablet(self, occ: Occurrence) -> None:
        resident = self.residents.find(occ.resident_id) or {}
        preset = resident.get("tablet_preset", "auto")
        if preset != "auto":
            try:
                await self.core.move_axis(preset)
            except MobikaError as err:
                log.warning("tablet to %s failed: %s", preset, err)

    def _axis_text(self) -> str:
        """What the tablet axis reported when the reminder was shown, for the history."""
        a = self.core.axis_report()
        if a is None or a["height"] is None:
            return ""
        return f"; the axis reported {a['height']:.2f} m" + (", still moving" if a["moving"] else "")

    def _publish_show(self, occ: Occurrence, asks: int) -> None:
        reminder = self._reminders[occ.reminder_id]
        resident = self.residents.find(occ.resident_id) or {}
        self.core.publish("reminders", {
            "event": "show", "occurrence_id": occ.id, "reminder_id": occ.reminder_id, "kind": occ.kind,
            "title": occ.title, "text": reminder["text"], "due": iso(occ.due), "ask": asks,
            "asks_left": reminder["reask_count"] + 1 - asks, "needs_confirmation": reminder["needs_confirmation"],
            "resident": {"id": occ.resident_id, "name": resident.get("name"), "language": resident.get("language"),
                         "form_of_address": resident.get("form_of_address", "")},
        })

    async def _show(self, occ: Occurrence, asks: int) -> None:
        """Without a kiosk to wait for ([tablet] require_kiosk = false): arriving counts as shown."""
        async with self._lock:
            if occ.state not in (State.DELIVERING, State.SHOWN) or occ.id not in self._open:
                return
            await self._move_tablet(occ)
            t = self.core.epoch_now()
            reminder = self._reminders[occ.reminder_id]
            needs = reminder["needs_confirmation"]
            occ.asks += 1
            occ.shown_at = t if occ.shown_at is None else occ.shown_at  # the first show
            occ.state = State.SHOWN
            await self._save(occ, t, "robot", f"shown (ask {asks}){self._axis_text()}", next_at=self._deadline(occ))
            if not needs:  # nothing to wait for: shown is where it ends
                self._open.pop(occ.id, None)
            self._count_shown(occ, asks, t)
            self._publish_show(occ, asks)
