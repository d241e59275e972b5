"""One app webhook: the alerts' webhook sender (worker threads, keep-alive clients) delivering an app's events,
signed with the webhook's own secret, retried with backoff, every attempt stored; a 410 Gone disables it."""

from __future__ import annotations

import asyncio
import logging
import time
from typing import Any

from ..care.reminders.store import iso
from ..integrations.redact import redact_url
from ..integrations.webhooks.config import WebhookTarget
from ..integrations.webhooks.retry import DELIVERED, GONE, backoff, outcome, retry_after
from ..integrations.webhooks.sender import WebhookSender
from ..integrations.webhooks.signing import headers
from . import hook_store
from .config import AppWebhooksConfig

log = logging.getLogger(__name__)


class AppHookSender(WebhookSender):
    """Delivers the stored deliveries of one app webhook (``hook``: its row, shared with the hooks' owner)."""

    type = "app_webhook"

    def __init__(self, hook: dict[str, Any], cfg: AppWebhooksConfig, core: Any) -> None:
        target = WebhookTarget(type="webhook", url=hook["url"], secret=hook["secret"], timeout=cfg.timeout,
                               attempts=cfg.attempts, backoff_initial=cfg.backoff_initial,
                               backoff_factor=cfg.backoff_factor, backoff_max=cfg.backoff_max, jitter=cfg.jitter,
                               concurrency=2)
        super().__init__(f"app-hook-{hook['id']}", target, core)
        self.hook = hook

    async def start(self) -> None:
        self._open = True

    async def _write(self, delivery_id: int, attempt: tuple[Any, ...] | None = None, **fields: Any) -> None:
        await self.core.store.call(hook_store.update_delivery, delivery_id, fields, attempt)

    async def send(self, d: dict[str, Any]) -> None:
        """Attempt a delivery until it is delivered, has used its attempts, or the endpoint answers 410 Gone."""
        body = d["payload"].encode()
        attempts = d["attempts"]
        if d["next_attempt"] is not None:  # resumed after a restart: keep to the schedule
            await self.core.sleep(max(0.0, d["next_attempt"] - self.core.epoch_now()))
        c = self.cfg
        while True:
            if self.hook["disabled_at"] is not None:
                await self._write(d["id"], state="skipped", next_attempt=None,
                                  detail=f"webhook disabled: {self.hook['reason']}")
                return
            # the timestamp is the host's real clock: receivers check it against theirs to refuse replays
            hdrs = headers(c.secret, d["msg_id"], int(time.time()), body)
            loop = asyncio.get_running_loop()
            status, text, error, latency, after = await loop.run_in_executor(self._pool, self._post, body, hdrs)
            attempts += 1
            now = self.core.epoch_now()
            self.counts["attempts"] += 1
            attempt = (iso(now), status, text, error, round(latency, 6))
            result = outcome(status)
            if result == DELIVERED:
                self.counts["delivered"] += 1
                await self._write(d["id"], attempt, state="delivered", attempts=attempts, next_attempt=None,
                                  detail=f"HTTP {status}")
                return
            what = error or f"HTTP {status}"
            if result == GONE:
                reason = f"HTTP 410 Gone from {redact_url(c.url)}"
                await self.core.store.call(hook_store.set_disabled, self.hook["id"], iso(now), reason)
                self.hook.update(disabled_at=iso(now), reason=reason)
                log.warning("app webhook %s: %s: disabled", self.hook["id"], reason)
                self.counts["failed"] += 1
                await self._write(d["id"], attempt, state="failed", attempts=attempts, next_attempt=None,
                                  detail=f"{reason}: webhook disabled")
                return
            if attempts >= c.attempts:
                self.counts["failed"] += 1
                await self._write(d["id"], attempt, state="failed", attempts=attempts, next_attempt=None,
                                  detail=f"gave up after {attempts} attempts: {what}")
                return
            wait = backoff(attempts, c.backoff_initial, c.backoff_factor, c.backoff_max, self._rng.random(), c.jitter)
            asked = retry_after(after, time.time())
            if asked is not None:
                wait = min(c.backoff_max, max(wait, asked))
            await self._write(d["id"], attempt, attempts=attempts, next_attempt=now + wait,
                              detail=f"{what}; retry in {wait:.1f} s")
            await self.core.sleep(wait)
