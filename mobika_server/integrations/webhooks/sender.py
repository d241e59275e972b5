"""The webhook target: signed POSTs from a worker thread, retried with backoff, every attempt and response stored."""

from __future__ import annotations

import asyncio
import json
import logging
import random
import ssl
import threading
import time
import uuid
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from ... import __version__
from ...care.alerts import store
from ...care.alerts.dispatch import Sender
from ...errors import Conflict
from ..redact import redact_url, redact_urls_in
from .config import WebhookTarget
from .post import Connection, PostError, parse_endpoint
from .retry import DELIVERED, GONE, backoff, outcome, retry_after
from .signing import headers

log = logging.getLogger(__name__)

MAX_RESPONSE = 2000  # [characters] of a response body kept


def payload(
    alert: dict[str, Any], step: dict[str, Any], at: str, event: str = "escalated", lang: str = "en"
) -> bytes:
    """The event as Standard Webhooks recommends: type (``alert.escalated``, ``alert.acknowledged``,
    ``alert.resolved``), timestamp, data; minified JSON (the signed bytes). ``alert.text`` is what people read, in
    the home's language ``lang`` (title, body, resident by name, place by name, local time raised)."""
    keep = ("id", "kind", "severity", "message", "resident_id", "place", "source", "state", "created_at",
            "acknowledged_at", "acknowledged_by", "resolved_at", "resolved_by")
    data: dict[str, Any] = {"alert": {k: alert.get(k) for k in keep}}
    if alert.get("texts"):
        data["alert"]["text"] = {"language": lang, **alert["texts"][lang]}
    if event == "escalated":
        data["step"] = {k: step.get(k) for k in ("n", "step", "repeat")}
    return json.dumps({"type": f"alert.{event}", "timestamp": at, "data": data}, separators=(",", ":")).encode()


class WebhookSender(Sender):
    """One endpoint; requests run in its own worker threads (``concurrency`` of them, each with its own keep-alive
    connection), so the loop never waits on the network and no delivery waits behind another's."""

    type = "webhook"

    def __init__(self, name: str, cfg: WebhookTarget, core: Any) -> None:
        super().__init__(name, core)
        self.cfg = cfg
        self._pool = ThreadPoolExecutor(max_workers=cfg.concurrency, thread_name_prefix=f"webhook-{name}")
        self._endpoint = parse_endpoint(cfg.url)
        self._tls = ssl.create_default_context(cafile=cfg.ca_file) if self._endpoint.https else None
        self._local = threading.local()
        self._connections: list[Connection] = []
        self._open = False
        self._rng = random.Random()
        self.latencies: deque[float] = deque(maxlen=200)  # [s] of the last answered requests
        self.counts = {"delivered": 0, "failed": 0, "attempts": 0}

    async def start(self) -> None:
        self._open = True
        self.disabled = (await self.core.store.call(store.disabled_endpoints)).get(self.name)

    def _connection(self) -> Connection:
        """The worker thread's own connection (made on its first request)."""
        conn = getattr(self._local, "conn", None)
        if conn is None:
            conn = Connection(self._endpoint, self.cfg.timeout, f"mobika-server/{__version__}", self._tls)
            self._local.conn = conn
            self._connections.append(conn)
        return conn

    async def close(self) -> None:
        self._open = False
        connections, self._connections = self._connections, []
        for conn in connections:
            conn.close()
        self._pool.shutdown(wait=False, cancel_futures=False)

    def diagnostics(self) -> dict[str, Any]:
        lat = sorted(self.latencies)
        return {
            "type": self.type, "url": redact_url(self.cfg.url), **self.counts,
            "latency_p50_s": lat[len(lat) // 2] if lat else None,
        }

    def _post(self, body: bytes, hdrs: dict[str, str]) -> tuple[int | None, str | None, str | None, float, str | None]:
        """(status, response text, error, latency [s], Retry-After) of one POST, in the worker thread."""
        t0 = time.perf_counter()
        if not self._open:
            return None, None, "the sender is closed", 0.0, None
        try:
            answer = self._connection().post(body, hdrs)
        except PostError as err:
            return None, None, redact_urls_in(str(err))[:500], time.perf_counter() - t0, None
        return answer.status, answer.text[:MAX_RESPONSE], None, time.perf_counter() - t0, answer.retry_after

    async def _disabled(self) -> dict[str, Any] | None:
        return self.disabled

    async def _attempted(self, attempt: tuple[Any, ...], **fields: Any) -> None:
        """Store an attempt with its response and what it made of the delivery: one batched write."""
        fields["updated"] = self.core.epoch_now()
        await self.core.store.batch(store.record_attempt, attempt, fields)

    async def replay(self, delivery: dict[str, Any]) -> None:
        """Queue the same message (same webhook-id and body) again, with a fresh round of attempts."""
        disabled = await self._disabled()
        if disabled is not None:
            raise Conflict(f"webhook endpoint {self.name!r} is disabled ({disabled['reason']}): enable it first")
        await self.record(delivery["id"], state="pending", attempts=0, next_attempt=None, detail="replay requested")

    def message(self, alert: dict[str, Any], step: dict[str, Any], at: float, event: str = "escalated") -> tuple[str, str]:
        """A fresh message id and the bytes to sign, fixed with the delivery so retries and replays send the same."""
        return f"msg_{uuid.uuid4().hex}", payload(alert, step, store.iso(at), event, self.language).decode()

    async def deliver(self, delivery: dict[str, Any], alert: dict[str, Any], step: dict[str, Any]) -> None:
        fresh = delivery.get("attempts") == 0 and delivery.get("state") == "pending"
        if fresh and delivery.get("next_attempt_at") is None:  # as just stored or queued again: nothing to read back
            d = {**delivery, "next_attempt": None}
        else:
            d = await self.core.store.batch(store.delivery_row, delivery["id"])
        if d["msg_id"] is None:  # a notice (acknowledged, resolved): its message is fixed before the first POST
            d["msg_id"], d["payload"] = self.message(alert, step, self.core.epoch_now(), d["event"])
            await self.record(d["id"], msg_id=d["msg_id"], payload=d["payload"])
        body = d["payload"].encode()
        attempts = d["attempts"]
        if d["next_attempt"] is not None:  # resumed after a restart: keep to the schedule
            await self.core.sleep(max(0.0, d["next_attempt"] - self.core.epoch_now()))
        while True:
            disabled = await self._disabled()
            if disabled is not None:
                await self.record(d["id"], state="skipped", next_attempt=None, detail=f"endpoint disabled: {disabled['reason']}")
                return
            # the timestamp is the host's real clock: receivers check it against theirs to refuse replays
            hdrs = headers(self.cfg.secret, d["msg_id"], int(time.time()), body)
            loop = asyncio.get_running_loop()
            status, text, error, latency, after = await loop.run_in_executor(self._pool, self._post, body, hdrs)
            attempts += 1
            now = self.core.epoch_now()
            self.counts["attempts"] += 1
            attempt = (d["id"], now, status, text, error, round(latency, 6))
            result = outcome(status)
            if status is not None:
                self.latencies.append(latency)
            if result == DELIVERED:
                self.counts["delivered"] += 1
                await self._attempted(attempt, state="delivered", attempts=attempts, next_attempt=None,
                                      detail=f"HTTP {status}")
                return
            what = error or f"HTTP {status}"
            if result == GONE:
                reason = f"HTTP 410 Gone from {redact_url(self.cfg.url)}"
                await self.core.store.call(store.disable_endpoint, self.name, now, reason)
                self.disabled = {"disabled_at": store.iso(now), "reason": reason}
                log.warning("webhook %s: %s: endpoint disabled", self.name, reason)
                self.counts["failed"] += 1
                await self._attempted(attempt, state="failed", attempts=attempts, next_attempt=None,
                                      detail=f"{reason}: endpoint disabled")
                return
            if attempts >= self.cfg.attempts:
                self.counts["failed"] += 1
                await self._attempted(attempt, state="failed", attempts=attempts, next_attempt=None,
                                      detail=f"gave up after {attempts} attempts: {what}")
                return
            c = self.cfg
            wait = backoff(attempts, c.backoff_initial, c.backoff_factor, c.backoff_max, self._rng.random(), c.jitter)
            asked = retry_after(after, time.time())
            if asked is not None:
                wait = min(c.backoff_max, max(wait, asked))
            await self._attempted(attempt, attempts=attempts, next_attempt=now + wait,
                                  detail=f"{what}; retry in {wait:.1f} s")
            await self.core.sleep(wait)
