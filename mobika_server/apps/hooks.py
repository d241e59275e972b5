"""The apps' own webhooks: registered by an app for the event types it wants, each event delivered to every webhook
whose app's scopes let it see the event (resident data only with residents:read)."""

from __future__ import annotations

import asyncio
import base64
import json
import secrets
import uuid
from typing import Any
from urllib.parse import urlsplit

from ..care.reminders.store import iso
from ..errors import Conflict, InvalidRequest
from ..integrations.redact import redact_url
from ..scopes import Scope
from . import hook_store
from .config import AppWebhooksConfig
from .events import AppEvent, matches, pattern_scopes
from .hook_sender import AppHookSender
from .registry import App


def check_url(url: str, hosts: list[str]) -> str:
    """``url`` if an app may register it: http(s), no credentials, its host allowed by ``[apps.webhooks] hosts``."""
    try:
        parts = urlsplit(url)
        parts.port  # noqa: B018 — raises ValueError for a port that is not a number
    except ValueError as err:
        raise InvalidRequest("url", f"not a URL: {err}") from err
    if parts.scheme not in ("http", "https") or not parts.hostname:
        raise InvalidRequest("url", "must be an http:// or https:// URL with a host")
    if parts.username is not None or parts.password is not None:
        raise InvalidRequest("url", "must not carry credentials: the webhook is signed with its own secret")
    if "*" not in hosts and parts.hostname.lower() not in hosts:
        allowed = ", ".join(hosts) or "none: staff allow hosts in [apps.webhooks] hosts"
        raise InvalidRequest("url", f"host {parts.hostname!r} is not allowed for app webhooks (allowed: {allowed})")
    return url


def check_events(patterns: list[str], scopes: frozenset[Scope]) -> list[str]:
    """The event patterns, or InvalidRequest naming the first unknown one or one the app can never see."""
    for i, pattern in enumerate(patterns):
        needs = pattern_scopes(pattern)
        if needs is None:
            raise InvalidRequest(f"events.{i}", f"unknown event type {pattern!r} (README: 'Events and webhooks')")
        if not needs & scopes:
            raise InvalidRequest(f"events.{i}", f"{pattern!r} needs scope {', '.join(sorted(needs))}, "
                                 "which this app does not hold")
    return sorted(set(patterns))


def view(hook: dict[str, Any]) -> dict[str, Any]:
    return {"id": hook["id"], "app_id": hook["app_id"], "url": redact_url(hook["url"]), "events": hook["events"],
            "created": hook["created"], "enabled": hook["disabled_at"] is None, "disabled_at": hook["disabled_at"],
            "reason": hook["reason"]}


class AppHooks:
    """Every app's webhooks with a sender each; ``dispatch`` stores and sends one event to those that take it."""

    def __init__(self, core: Any, cfg: AppWebhooksConfig, apps: Any) -> None:
        self.core, self.cfg, self.apps = core, cfg, apps
        self.senders: dict[int, AppHookSender] = {}
        self._tasks: set[asyncio.Task[None]] = set()
        self.stats = {"dispatched": 0, "filtered": 0}

    async def start(self) -> None:
        for hook in await self.core.store.call(hook_store.hooks):
            await self._open(hook)
        for d in await self.core.store.call(hook_store.pending):
            if d["hook_id"] in self.senders:
                self._launch(d)

    async def close(self) -> None:
        for task in list(self._tasks):
            task.cancel()
        await asyncio.gather(*self._tasks, return_exceptions=True)
        for sender in self.senders.values():
            await sender.close()
        self.senders.clear()

    def diagnostics(self) -> dict[str, Any]:
        return {**self.stats, "webhooks": len(self.senders), "sending": len(self._tasks)}

    async def _open(self, hook: dict[str, Any]) -> None:
        sender = AppHookSender(hook, self.cfg, self.core)
        await sender.start()
        self.senders[hook["id"]] = sender

    def _launch(self, delivery: dict[str, Any]) -> None:
        task = asyncio.create_task(self.senders[delivery["hook_id"]].send(delivery), name="apps.webhook")
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    def _own(self, app_id: str, hook_id: int) -> dict[str, Any] | None:
        sender = self.senders.get(hook_id)
        return None if sender is None or sender.hook["app_id"] != app_id else sender.hook

    # ---- an app's webhooks -----------------------------------------------------------------------
    async def register(self, app: App, url: str, events: list[str]) -> dict[str, Any]:
        """A new webhook of ``app``; its signing secret is in the answer, this once."""
        check_url(url, self.cfg.hosts)
        patterns = check_events(events, app.scopes)
        if len(self.list(app.id)) >= self.cfg.max_per_app:
            raise InvalidRequest("url", f"this app has {self.cfg.max_per_app} webhooks: delete one first "
                                 "([apps.webhooks] max_per_app)")
        secret = "whsec_" + base64.b64encode(secrets.token_bytes(32)).decode()
        created = iso(self.core.epoch_now()) or ""
        hook_id = await self.core.store.call(hook_store.insert_hook, app.id, url, secret, patterns, created)
        hook = {"id": hook_id, "app_id": app.id, "url": url, "secret": secret, "events": patterns,
                "created": created, "disabled_at": None, "reason": None}
        await self._open(hook)
        return {"webhook": view(hook), "secret": secret}

    def list(self, app_id: str) -> list[dict[str, Any]]:
        return [view(s.hook) for s in self.senders.values() if s.hook["app_id"] == app_id]

    async def remove(self, app_id: str, hook_id: int) -> dict[str, Any] | None:
        hook = self._own(app_id, hook_id)
        if hook is None:
            return None
        sender = self.senders.pop(hook_id)
        await sender.close()
        await self.core.store.call(hook_store.delete_hook, hook_id)
        return view(hook)

    async def enable(self, app_id: str, hook_id: int) -> dict[str, Any] | None:
        """Deliver to a webhook again after a 410 Gone disabled it."""
        hook = self._own(app_id, hook_id)
        if hook is None:
            return None
        await self.core.store.call(hook_store.set_disabled, hook_id, None, None)
        hook.update(disabled_at=None, reason=None)
        return view(hook)

    async def deliveries(self, app_id: str, hook_id: int, limit: int) -> list[dict[str, Any]] | None:
        if self._own(app_id, hook_id) is None:
            return None
        return await self.core.store.call(hook_store.deliveries, hook_id, limit)

    async def delivery(self, app_id: str, hook_id: int, delivery_id: int) -> dict[str, Any] | None:
        if self._own(app_id, hook_id) is None:
            return None
        d = await self.core.store.call(hook_store.delivery, delivery_id)
        return None if d is None or d["hook_id"] != hook_id else d

    async def replay(self, app_id: str, hook_id: int, delivery_id: int) -> dict[str, Any] | None:
        """Send the same message (same webhook-id and body) again, with a fresh round of attempts."""
        d = await self.delivery(app_id, hook_id, delivery_id)
        if d is None:
            return None
        hook = self.senders[hook_id].hook
        if hook["disabled_at"] is not None:
            raise Conflict(f"webhook {hook_id} is disabled ({hook['reason']}): enable it first")
        if d["state"] == "pending":
            raise Conflict(f"delivery {delivery_id} is still being sent")
        fields = {"state": "pending", "attempts": 0, "next_attempt": None, "detail": "replay requested"}
        await self.core.store.call(hook_store.update_delivery, delivery_id, fields)
        self._launch({**d, **fields})
        return {**d, **fields}

    # ---- events ----------------------------------------------------------------------------------
    async def dispatch(self, event: AppEvent) -> None:
        """Store a delivery for every webhook that takes ``event`` and whose app may see it, and send it."""
        for sender in list(self.senders.values()):
            hook = sender.hook
            if hook["disabled_at"] is not None or not matches(hook["events"], event.type):
                continue
            app = self.apps.by_id(hook["app_id"])
            message = None if app is None else event.message(app.scopes)
            if message is None:
                self.stats["filtered"] += 1
                continue
            msg_id = f"msg_{uuid.uuid4().hex}"
            body = json.dumps(message, separators=(",", ":"))
            delivery_id = await self.core.store.call(hook_store.insert_delivery, hook["id"], event.type, msg_id, body,
                                                     event.at, self.cfg.keep)
            self.stats["dispatched"] += 1
            self._launch({"id": delivery_id, "hook_id": hook["id"], "msg_id": msg_id, "payload": body,
                          "attempts": 0, "next_attempt": None})
