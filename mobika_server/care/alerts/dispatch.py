"""Targets of the escalation ladder: one sender per configured name, each recording what became of a delivery."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from . import store

TOPIC = "alerts"


class Sender:
    """Delivers one ladder step of an alert to one target and records the outcome on the delivery row."""

    type: str = ""
    language: str = "en"  # the home's language ([alerts] language): what a notification says

    def __init__(self, name: str, core: Any) -> None:
        self.name, self.core = name, core

    async def start(self) -> None:
        """Open what the target needs (a port, a client)."""

    async def close(self) -> None:
        """Release it; bounded."""

    def message(self, alert: dict[str, Any], step: dict[str, Any], at: float) -> tuple[str, str] | None:
        """The (message id, payload) this target fixes when the ladder stores a delivery, or None; runs in the
        store's thread inside that transaction, so it must be pure."""
        return None

    async def deliver(self, delivery: dict[str, Any], alert: dict[str, Any], step: dict[str, Any]) -> None:
        raise NotImplementedError

    async def replay(self, delivery: dict[str, Any]) -> None:
        """Queue a stored delivery again (the caller launches it)."""
        await self.record(delivery["id"], state="pending", next_attempt=None, detail="replay requested")

    async def record(self, delivery_id: int, **fields: Any) -> None:
        """Write what became of a delivery (batched with the other deliveries' writes: one transaction for many)."""
        await self.core.store.batch(store.update_delivery, delivery_id, {"updated": self.core.epoch_now(), **fields})

    def diagnostics(self) -> dict[str, Any]:
        return {"type": self.type}


class DashboardSender(Sender):
    """The dashboard: an ``escalated`` message on the ``alerts`` topic (the dashboard sounds for it)."""

    type = "dashboard"

    async def deliver(self, delivery: dict[str, Any], alert: dict[str, Any], step: dict[str, Any]) -> None:
        self.core.publish(TOPIC, {"event": "escalated", "alert": alert, "step": step})
        await self.record(delivery["id"], state="delivered", attempts=delivery["attempts"] + 1)


SenderFactory = Callable[[str, Any, Any], Sender]


def build_senders(
    targets: dict[str, Any], core: Any, factories: dict[str, SenderFactory], language: str = "en"
) -> dict[str, Sender]:
    """A sender per target name: the built-in dashboard and each [alerts.targets.NAME] by its type, each speaking
    the home's ``language``."""
    senders: dict[str, Sender] = {"dashboard": DashboardSender("dashboard", core)}
    for name, cfg in targets.items():
        senders[name] = factories[cfg.type](name, cfg, core)
    for sender in senders.values():
        sender.language = language
    return senders
