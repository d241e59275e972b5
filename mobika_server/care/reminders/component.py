"""The reminders component: schedules in the store, occurrences expanded ahead, delivered as motion tasks, answered."""

from __future__ import annotations

import asyncio
import functools
import json
import logging
import uuid
from typing import Any, ClassVar
from zoneinfo import ZoneInfo

from ...component import Component, Core
from ...config_base import Section
from ...errors import Conflict, InvalidRequest
from ...isolated import call_isolated
from ...scopes import Scope
from ...store.db import utc_now
from ...tasks.model import TaskState
from ...wording.say import say
from . import rows
from .batch import BATCH, SAVE_BATCH, StepBatch
from .due import ACT_CHUNK, Due, publish_states
from .escalation import Escalation
from .expand import stored_rule
from .given import record_given
from .handover import TASK_TYPE, Handover
from .ics import PRELOAD, parse_calendar
from .model import ANSWER_STATE, ANSWERABLE, OPEN, NotFound, ReminderBody, State
from .recovery import recover
from .router import router
from .schedule import Recurrence, parse_schedule, preview
from .store import (
    MIGRATIONS,
    Occurrence,
    get_occurrence,
    insert_reminder,
    iso,
    occurrence_view,
    query_occurrences,
    save_states,
)

log = logging.getLogger(__name__)


class Reminders(Due, Handover, Escalation, Component):
    """Reminder schedules → stored occurrences → delivery tasks → answers, escalations; see the README."""

    name = "reminders"
    routers = (router,)
    topics: ClassVar = {"reminders": Scope.REMINDERS_ANSWER}
    migrations = MIGRATIONS

    def __init__(self, core: Core, cfg: Section) -> None:
        super().__init__(core, cfg)
        self._init_due()
        self._reminders: dict[str, dict[str, Any]] = {}  # those of the occurrences held, read from the store
        self._open: dict[int, Occurrence] = {}  # the occurrences being acted on (the waiting ones stay stored)
        self._count = 0  # reminders stored (not deleted)
        self._behaviours: dict[int, Any] = {}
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
        """Reads no rule and no waiting occurrence: the count, the deliveries a restart cut short, two wake times;
        the expansion of what comes within the horizon runs in the background."""
        self.residents = self.core.component("residents")
        self.residents.on_delete(self._resident_deleted)
        self._count = await self.core.store.call(rows.count)
        await recover(self)
        await self._load_wakes()
        self.core.register_task_type(TASK_TYPE, self._behaviour)
        self.core.spawn("reminders.expand", self._run_expansion)
        self.core.spawn("reminders.scheduler", self._run)

    async def close(self) -> None:
        for job in list(self._jobs):
            job.cancel()
    async def _run(self) -> None:
        """The scheduler, from when every component has started: a restart's first step may take thousands of due
        occurrences up, which the later components' start would queue behind in the store's thread."""
        await self.core.started()
        while True:
            await self.step()
            await self.core.sleep(self.cfg.tick)

    def diagnostics(self) -> dict[str, Any]:
        expand = None if self._next_expand is None or self._next_expand < 0 else self._next_expand
        return {"reminders": self._count, "open_occurrences": len(self._open), "next_expansion": iso(expand),
                "next_waiting": iso(self._next_waiting), **self.stats}

    # ---- reminders -------------------------------------------------------------------------------
    def _validate(self, body: ReminderBody) -> Recurrence:
        resident = self.residents.find(body.resident_id)
        if resident is None:
            raise InvalidRequest("resident_id", f"no resident {body.resident_id!r}")
        return parse_schedule(body.schedule.start, body.schedule.timezone or resident["timezone"], body.schedule.rrule)

    async def list(self, resident_id: str | None = None) -> list[dict[str, Any]]:
        return await self.core.store.call(rows.listed, resident_id, self._zones(), self.core.epoch_now())

    async def get(self, rid: str) -> dict[str, Any]:
        found = await self.core.store.call(rows.get, rid, self._zones(), self.core.epoch_now())
        if found is None:
            raise NotFound(f"no reminder {rid!r}")
        return found

    async def preview(self, rid: str, days: int) -> dict[str, Any]:
        """The coming occurrences of a stored reminder over ``days`` days (NotFound if there is none)."""
        r = await self.get(rid)
        rule = stored_rule(r["schedule"]["start"], r["schedule"]["timezone"], r["schedule"]["rrule"])
        return {"timezone": r["schedule"]["timezone"], "days": days,
                "occurrences": preview(rule, self.core.epoch_now(), days)}

    def preview_body(self, body: ReminderBody, days: int) -> dict[str, Any]:
        """The same for a reminder not saved yet (the form): validated as create would (422 naming the field)."""
        rule = self._validate(body)
        return {"timezone": str(rule.start.tzinfo), "days": days,
                "occurrences": preview(rule, self.core.epoch_now(), days)}

    async def create(self, body: ReminderBody, source: str | None = None, by: str = "operator") -> dict[str, Any]:
        """A new reminder; ``by`` (the staff member's name, else the role) is kept as ``changed_by``."""
        self._validate(body)
        if self._count >= self.cfg.max_reminders:
            raise Conflict(f"{self.cfg.max_reminders} reminders at most ([reminders] max_reminders)")
        rid, now, at = uuid.uuid4().hex[:12], utc_now(), self.core.epoch_now()
        async with self._expanding:
            await self.core.store.call(
                insert_reminder, rid, body.resident_id, json.dumps(body.model_dump()), at, now, source, by
            )
        self._count += 1
        await self._expand(rid)
        await self.step()
        return await self.get(rid)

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
                rid = await self.core.store.call(rows.by_source, source)
                if rid is None:
                    out.append(("created", await self.create(body, source, by)))
                elif await self._body_of(rid) == body.model_dump():
                    out.append(("unchanged", await self.get(rid)))
                else:
                    out.append(("updated", await self.replace(rid, body, by)))
        return out

    async def _body_of(self, rid: str) -> dict[str, Any]:
        """The reminder as its ReminderBody dump (without id, next due, source and times)."""
        return {k: v for k, v in (await self.get(rid)).items() if k in ReminderBody.model_fields}

    async def replace(self, rid: str, body: ReminderBody, by: str = "operator") -> dict[str, Any]:
        await self.get(rid)
        self._validate(body)
        now, at = utc_now(), self.core.epoch_now()
        async with self._expanding:
            await self.core.store.call(rows.update, rid, body.resident_id, json.dumps(body.model_dump()), at, now, by)
            if rid in self._reminders:  # its occurrences being acted on go on with the edited reminder
                self._reminders.update(await self.core.store.call(rows.many, [rid], self._zones()))
            await self._cancel_open(rid, "the reminder was changed", by, after=at)
        await self._expand(rid)
        await self.step()
        return await self.get(rid)

    async def delete(self, rid: str, why: str = "the reminder was deleted", by: str = "operator") -> None:
        await self.get(rid)
        async with self._expanding:
            await self.core.store.call(rows.delete, rid, utc_now(), by)
            self._count -= 1
            await self._cancel_open(rid, why, by)
        self._reminders.pop(rid, None)

    async def _resident_deleted(self, resident_id: str) -> None:
        for rid in await self.core.store.call(rows.of_resident, resident_id):
            await self.delete(rid, "the resident was deleted")

    async def _cancel_open(self, rid: str, why: str, by: str, after: float | None = None) -> None:
        """Cancel a reminder's open occurrences: all of them, or (``after``) those still scheduled due later."""
        t = self.core.epoch_now()
        held = [o for o in self._open.values() if o.reminder_id == rid]
        for occ in [o for o in held if after is None or (o.state is State.SCHEDULED and o.due > after)]:
            self._end_task(occ, why)
            occ.state = State.CANCELED
            await self._save(occ, t, by, why)
        await self._cancel_stored(rid, after, why, by)

    # ---- occurrences -----------------------------------------------------------------------------
    async def occurrences(
        self, t0: float | None, t1: float | None, resident: str | None, state: str | None
    ) -> list[dict[str, Any]]:
        return await self.core.store.call(query_occurrences, t0, t1, resident, state, self.cfg.list_limit)
    async def occurrence(self, oid: int) -> dict[str, Any]:
        """The occurrence as stored, with its history. Not the one held in memory: that one takes its new state
        before the store has it (see ``_save``), and a view built from it while the write was under way showed
        'shown' with a history ending 'delivering', before the show event was published."""
        view = await self.core.store.call(occurrence_view, oid)
        if view is None:
            raise NotFound(f"no occurrence {oid}")
        return view

    async def answer(
        self, oid: int, action: str, by: str, seconds: float | None = None, note: str = "", at: str | None = None
    ) -> dict[str, Any]:
        """The resident (tablet) or staff answered: confirm, snooze or decline; or staff gave the dose ("given" at
        ``at``, default now: confirmed, the history names them and the time)."""
        async with self._lock:
            occ = self._open.get(oid) or await self.core.store.call(get_occurrence, oid)
            if occ is None:
                raise NotFound(f"no occurrence {oid}")
            await self._hold_reminders({occ.reminder_id})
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

    async def _save(
        self, occ: Occurrence, t: float, by: str, detail: str, next_at: float | None = None,
        texts: dict[str, str] | None = None,
    ) -> None:
        """Write the occurrence's new state and its history line (``texts``: its words for people); only then is it
        acted on."""
        await self._save_all([(occ, detail, texts)], t, by, next_at)

    async def _save_all(
        self, items: list[tuple[Occurrence, str, dict[str, str] | None]], t: float, by: str,
        next_at: float | None = None,
    ) -> None:
        """``_save`` for many occurrences (each with its detail and texts) in one store transaction; inside a
        scheduler step the write and the 'state' events wait for the step's next flush (see ``step``)."""
        for occ, _, _ in items:
            occ.updated_at = t
            if next_at is not None:
                occ.next_at = next_at
        written = [(occ, by, detail, texts) for occ, detail, texts in items]
        batch = BATCH.get()
        batch = batch if batch is not None and batch.live else None
        if batch is None:
            await self.core.store.call(save_states, written)
        for occ, _, _ in items:
            if occ.state in OPEN:
                self._open[occ.id] = occ
            else:
                self._open.pop(occ.id, None)
                self._behaviours.pop(occ.id, None)
                self._awaiting.pop(occ.id, None)
        if batch is None:
            await publish_states(self.core, [occ.view() for occ, *_ in written])
            return
        batch.items.extend(written)
        batch.views.extend(occ.view() for occ, *_ in written)
        if len(batch.items) >= SAVE_BATCH:
            await self._flush(batch)

    async def _flush(self, batch: StepBatch) -> None:
        """Store the states a scheduler step saved so far in one transaction, then publish them in that order."""
        pending, views, batch.items, batch.views = batch.items, batch.views, [], []
        if pending:
            await self.core.store.call(save_states, pending)
            await publish_states(self.core, views)

    # ---- the scheduler step ----------------------------------------------------------------------
    async def step(self) -> None:
        """Take the waiting occurrences whose time has come from the store, then act on every one held."""
        async with self._lock:
            t = self.core.epoch_now()
            batch = StepBatch()
            token = BATCH.set(batch)
            try:
                await self._take_due(t)
                for i, occ in enumerate(sorted(self._open.values(), key=lambda o: (o.due, o.id))):
                    if occ.id in self._open:
                        await self._act(occ, t)
                    if i % ACT_CHUNK == ACT_CHUNK - 1:  # thousands held after a restart: the loop runs between
                        await asyncio.sleep(0)
            finally:
                BATCH.reset(token)
                batch.live = False
                await self._flush(batch)
            self._trim_reminders()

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
