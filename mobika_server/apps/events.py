"""Apps' events (pure): the hub's task, reminder, alert and call messages and the robot's person, battery and device
changes as typed events, each with the scope an app needs to see it and the resident data it shows only with
``residents:read``."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..calls.machine import CallState
from ..care.alerts.model import State as AlertState
from ..care.reminders.model import State as ReminderState
from ..scopes import Scope
from ..tasks.model import TaskState

# every event type an app can receive, with the scope it needs
EVENT_TYPES: dict[str, Scope] = {
    **{f"task.{s}": Scope.ROBOT_READ for s in TaskState},
    **{f"reminder.{s}": Scope.REMINDERS_READ for s in ReminderState},
    **{f"alert.{s}": Scope.ALERTS_READ for s in ("raised", "updated", "escalated", AlertState.ACKNOWLEDGED,
                                                 AlertState.RESOLVED)},
    **{f"call.{s}": Scope.CALLS_READ for s in CallState},
    "person.appeared": Scope.PERSONS_READ, "person.lost": Scope.PERSONS_READ,
    **{f"battery.{s}": Scope.ROBOT_READ for s in ("low", "critical", "charging", "discharging")},
    "device.fault": Scope.DIAGNOSTICS_READ, "device.recovered": Scope.DIAGNOSTICS_READ,
}
ALERT_KEYS = ("id", "kind", "severity", "resident_id", "place", "source", "state", "created_at", "acknowledged_at",
              "resolved_at")
REMINDER_KEYS = ("id", "reminder_id", "resident_id", "kind", "due", "state", "attempts", "answered_at")
CALL_KEYS = ("id", "kind", "state", "resident_id", "emergency_id", "created")

ResidentOf = Callable[[Any], dict[str, Any] | None]  # a resident's id -> {"id", "name", "room"} or None


@dataclass(frozen=True)
class AppEvent:
    """One event: its type, the scope it needs, what every holder sees and what only ``residents:read`` adds."""

    type: str
    data: dict[str, Any]
    private: dict[str, Any] = field(default_factory=dict)
    at: str = ""  # UTC ISO 8601, set when the event is published

    @property
    def scope(self) -> Scope:
        return EVENT_TYPES[self.type]

    def visible(self, scopes: frozenset[Scope]) -> dict[str, Any] | None:
        """The event's data as a holder of ``scopes`` sees it, or None if it may not see it at all."""
        if self.scope not in scopes:
            return None
        if Scope.RESIDENTS_READ not in scopes or not self.private:
            return self.data
        return _merge(self.data, self.private)


    def message(self, scopes: frozenset[Scope]) -> dict[str, Any] | None:
        """The event as the stream and webhooks send it to a holder of ``scopes`` (None: not for them)."""
        data = self.visible(scopes)
        return None if data is None else {"type": self.type, "timestamp": self.at, "data": data}


def _merge(data: dict[str, Any], private: dict[str, Any]) -> dict[str, Any]:
    out = dict(data)
    for key, value in private.items():
        out[key] = _merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def matches(patterns: list[str], event_type: str) -> bool:
    """Whether a webhook's event patterns (``alert.raised``, ``alert.*``, ``*``) take ``event_type``."""
    family = event_type.split(".", 1)[0]
    return any(p in ("*", event_type, f"{family}.*") for p in patterns)


def pattern_scopes(pattern: str) -> set[Scope] | None:
    """The scopes the event types of a pattern need (None for an unknown pattern)."""
    if pattern == "*":
        return set(EVENT_TYPES.values())
    found = {scope for t, scope in EVENT_TYPES.items() if matches([pattern], t)}
    return found or None


def _known(event_type: str) -> str | None:
    return event_type if event_type in EVENT_TYPES else None


def _resident(resident_of: ResidentOf, rid: Any) -> dict[str, Any]:
    who = resident_of(rid) if rid is not None else None
    return {} if who is None else {"resident": who}


def from_topic(topic: str, msg: Any, resident_of: ResidentOf) -> AppEvent | None:
    """The app event of one hub message (None for a message no app event stands for)."""
    if not isinstance(msg, dict):
        return None
    if topic == "events" and msg.get("kind") == "task" and isinstance(msg.get("task"), dict):
        task = msg["task"]
        name = _known(f"task.{task.get('state')}")
        return None if name is None else AppEvent(name, {"task": task})
    if topic == "reminders" and msg.get("event") == "state" and isinstance(msg.get("occurrence"), dict):
        occ = msg["occurrence"]
        name = _known(f"reminder.{occ.get('state')}")
        if name is None:
            return None
        private = {"occurrence": {"title": occ.get("title"), **_resident(resident_of, occ.get("resident_id"))}}
        return AppEvent(name, {"occurrence": {k: occ.get(k) for k in REMINDER_KEYS}}, private)
    if topic == "alerts" and isinstance(msg.get("alert"), dict):
        alert = msg["alert"]
        name = _known(f"alert.{msg.get('event')}")
        if name is None:
            return None
        private = {"alert": {"message": alert.get("message"), **_resident(resident_of, alert.get("resident_id"))}}
        return AppEvent(name, {"alert": {k: alert.get(k) for k in ALERT_KEYS}}, private)
    if topic == "calls" and isinstance(msg.get("call"), dict):
        call = msg["call"]
        name = _known(f"call.{call.get('state')}")
        if name is None:
            return None
        private = {"call": {"callee": call.get("callee"), "remote": call.get("remote"),
                            **_resident(resident_of, call.get("resident_id"))}}
        return AppEvent(name, {"call": {k: call.get(k) for k in CALL_KEYS}}, private)
    return None


@dataclass
class RobotWatch:
    """Person, battery and device changes between two looks at the robot (``update`` once a period)."""

    low: float  # [0..1] battery.low below this state of charge
    critical: float  # [0..1] battery.critical below this
    persons: dict[str, dict[str, Any]] | None = None
    charging: bool | None = None
    level: int = 0  # 0 fine, 1 low, 2 critical
    faults: dict[str, str] = field(default_factory=dict)

    def update(self, persons: list[dict[str, Any]], battery: Any, faults: dict[str, str]) -> list[AppEvent]:
        out: list[AppEvent] = []
        now = {str(p["id"]): p for p in persons}
        if self.persons is not None:
            for pid in sorted(now.keys() - self.persons.keys()):
                p = now[pid]
                out.append(AppEvent("person.appeared", {"person": {k: p.get(k) for k in ("id", "x", "y", "posture")}}))
            gone = sorted(self.persons.keys() - now.keys())
            out += [AppEvent("person.lost", {"person": {"id": pid}}) for pid in gone]
        self.persons = now
        if battery is not None:
            out += self._battery(battery)
        for name in sorted(faults.keys() - self.faults.keys()):
            out.append(AppEvent("device.fault", {"device": name, "error": faults[name]}))
        out += [AppEvent("device.recovered", {"device": n}) for n in sorted(self.faults.keys() - faults.keys())]
        self.faults = dict(faults)
        return out

    def _battery(self, b: Any) -> list[AppEvent]:
        data = {"battery": {"percentage": round(b.percentage, 3), "voltage": round(b.voltage, 2),
                            "charging": b.charging}}
        out = []
        if self.charging is not None and b.charging != self.charging:
            out.append(AppEvent("battery.charging" if b.charging else "battery.discharging", data))
        self.charging = b.charging
        level = 0 if b.charging else 2 if b.percentage < self.critical else 1 if b.percentage < self.low else 0
        if level > self.level:
            out.append(AppEvent("battery.critical" if level == 2 else "battery.low", data))
        self.level = level
        return out
