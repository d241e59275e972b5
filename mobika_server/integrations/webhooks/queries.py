"""What the webhook API asks of the alerts component: deliveries with their attempts, endpoints, re-enabling."""

from __future__ import annotations

from typing import Any

from ...care.alerts import store
from ...care.alerts.errors import AlertNotFound
from ..redact import redact_url


class WebhookQueries:
    """Mixed into :class:`~mobika_server.care.alerts.component.AlertsComponent`."""

    core: Any
    cfg: Any
    senders: dict[str, Any]

    async def webhook_deliveries(self, state: str | None, target: str | None, limit: int) -> list[dict[str, Any]]:
        return await self.core.store.call(
            lambda c: store.deliveries(c, kind="webhook", state=state, target=target, limit=limit)
        )

    async def webhook_delivery(self, delivery_id: int) -> dict[str, Any]:
        """A webhook delivery with every attempt and the response it got."""

        def read(conn: Any) -> dict[str, Any] | None:
            d = store.get_delivery(conn, delivery_id)
            return None if d is None or d["type"] != "webhook" else {**d, "attempts_log": store.attempts_of(conn, delivery_id)}

        delivery = await self.core.store.call(read)
        if delivery is None:
            raise AlertNotFound(f"no webhook delivery with id {delivery_id}")
        return delivery

    def _webhook_names(self) -> list[str]:
        return [name for name, s in self.senders.items() if s.type == "webhook"]

    async def webhook_endpoints(self) -> list[dict[str, Any]]:
        disabled = await self.core.store.call(store.disabled_endpoints)
        return [
            {"name": n, "url": redact_url(self.cfg.targets[n].url), "enabled": n not in disabled, **disabled.get(n, {})}
            for n in self._webhook_names()
        ]

    async def enable_endpoint(self, name: str) -> dict[str, Any]:
        """Deliver to an endpoint again after a 410 Gone disabled it."""
        if name not in self._webhook_names():
            raise AlertNotFound(f"no webhook target named {name!r}")
        await self.core.store.call(store.enable_endpoint, name)
        self.senders[name].disabled = None
        return next(e for e in await self.webhook_endpoints() if e["name"] == name)

