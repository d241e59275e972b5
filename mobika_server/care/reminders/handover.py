"""Reminders' delivery: the motion task that brings an occurrence to the resident, shows it and waits for the answer."""

from __future__ import annotations

import asyncio
import logging
from typing import Any

from ...errors import BatteryCritical, Conflict, EstopLatched, MobikaError
from ...tasks.model import STUCK_REASONS, Reason, Task, TaskState
from ...wording.reasons import cannot_drive
from ...wording.say import At, say
from .delivery import NOT_FOUND, UNANSWERED, DeliveryBehaviour, DeliveryPlan
from .model import NotFound, State
from .store import Occurrence, iso

log = logging.getLogger(__name__)
TASK_TYPE = "reminder"


class Handover:
    """Submitting the delivery task, its behaviour, showing on the kiosk, and what a task's end means (mixed into
    :class:`Reminders`)."""

    core: Any
    cfg: Any
    residents: Any
    stats: dict[str, int]

    async def _deliver(self, occ: Occurrence, t: float) -> None:
        task = await self._submit(occ, t)
        if task is None:
            return
        occ.state = State.DELIVERING
        occ.attempts += 1
        occ.task_id = task.id
        lateness = t - occ.due
        detail = f"attempt {occ.attempts}" + (f", {lateness / 60:.0f} min after due" if lateness >= 60 else "")
        nxt = min(self._window_end(occ), self._deadline(occ))
        await self._save(occ, t, "scheduler", detail, next_at=nxt)

    async def _submit(self, occ: Occurrence, t: float) -> Task | None:
        """The occurrence's delivery task, or None if the robot cannot take it now (e-stop latched, battery
        critical, shutting down): then it waits as scheduled or snoozed and the next tick after 10 s tries again,
        with nothing stored (no history line every 10 s while the e-stop stays latched); staff hear of it once."""
        try:
            return self.core.submit_task(TASK_TYPE, {"occurrence_id": occ.id}, self.cfg.priority)
        except MobikaError as err:
            occ.state = State.SCHEDULED if occ.asks == 0 else State.SNOOZED
            occ.next_at = t + 10.0
            log.info("reminder %s not submitted: %s", occ.id, err)
            if occ.alert_id is None and isinstance(err, (EstopLatched, BatteryCritical)):  # staff hear of it now
                why = f"the robot cannot bring it: {err}; it keeps trying"
                words = say("rem.cannot_bring", reason=cannot_drive(err))
                await self._alert(occ, t, "reminder_undeliverable", why, words)
            return None

    async def _task_ended(self, occ: Occurrence, task: Task, t: float) -> None:
        occ.task_id = None
        self._behaviours.pop(occ.id, None)
        if task.state is TaskState.SUCCEEDED:  # answered, or shown without a confirmation: those set the state
            return
        if task.state is TaskState.CANCELED:
            if task.reason == Reason.SHUTDOWN:
                return
            if task.reason == Reason.PREEMPTED:
                again = await self._submit(occ, t)
                if again is None:  # held as scheduled or snoozed: stored so, the store never says delivering
                    await self._save(occ, t, "robot", f"preempted ({task.detail}); the robot cannot take it now")
                    return
                occ.state, occ.task_id = State.DELIVERING, again.id
                await self._save(occ, t, "robot", f"preempted ({task.detail}); queued again")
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
