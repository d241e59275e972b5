"""Reminders' alerts: a missed, unconfirmed, declined or undeliverable occurrence raised as an alert for staff."""

from __future__ import annotations

import logging
from datetime import datetime
from typing import Any
from zoneinfo import ZoneInfo

from ...errors import MobikaError
from ...wording.say import At, Say, Who, say
from .model import State
from .store import Occurrence

log = logging.getLogger(__name__)
SEVERITY = {"medication": "warning", "appointment": "warning", "drink": "info", "custom": "info"}


class Escalation:
    """The reminders component's side that tells staff (mixed into :class:`Reminders`)."""

    core: Any
    cfg: Any
    residents: Any
    stats: dict[str, int]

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
