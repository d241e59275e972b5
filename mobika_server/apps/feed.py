"""The apps' event feed: the hub's task, reminder, alert and call messages and a periodic look at persons, battery
and devices, published as app events on the ``app_events`` topic and handed to the apps' webhooks."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from ..care.alerts.conditions import device_faults
from ..care.reminders.store import iso
from .events import AppEvent, RobotWatch, from_topic

TOPIC = "app_events"
SOURCES = ("events", "reminders", "alerts", "calls")


class Feed:
    """Turns what the robot publishes into app events (``run_topic`` per source topic, ``run_watch`` once)."""

    def __init__(self, core: Any, hooks: Any, period: float) -> None:
        self.core, self.hooks, self.period = core, hooks, period
        b = core.cfg.battery
        self.watch = RobotWatch(b.low_percentage, b.critical_percentage)
        self.count = 0

    def resident_of(self, resident_id: Any) -> dict[str, Any] | None:
        residents = self.core.component("residents") if self.core.has_component("residents") else None
        r = None if residents is None else residents.find(str(resident_id))
        return None if r is None else {"id": r.get("id"), "name": r.get("name"), "room": r.get("room")}

    async def publish(self, event: AppEvent) -> None:
        event = replace(event, at=iso(self.core.epoch_now()) or "")
        self.count += 1
        self.core.publish(TOPIC, event)
        await self.hooks.dispatch(event)

    async def run_topic(self, topic: str) -> None:
        sub = self.core.subscribe(topic, 256)
        try:
            while True:
                event = from_topic(topic, await sub.get(), self.resident_of)
                if event is not None:
                    await self.publish(event)
        finally:
            sub.close()

    async def run_watch(self) -> None:
        while True:
            faults = device_faults(self.core.status(), self.core.devices())
            for event in self.watch.update(self.core.persons(), self.core.battery(), faults):
                await self.publish(event)
            await self.core.sleep(self.period)
