"""The apps component: the app file as the token store's app tokens, the audit log of every request an app makes,
and the control lease an app needs for a motion scope."""

from __future__ import annotations

import logging
from typing import Any, ClassVar

from ..care.reminders.store import iso
from ..component import Component, Core
from ..config_base import Section
from ..errors import Conflict, InvalidRequest
from ..scopes import Principal, Scope
from . import hook_store, store
from .feed import SOURCES, TOPIC, Feed
from .hook_router import router as hook_router
from .hooks import AppHooks
from .page_router import router as page_router
from .registry import AppFile
from .router import router

log = logging.getLogger(__name__)
HOLDERS = {"staff": "staff", "emergency": "the emergency flow", "guest": "a guest's call", "app": "another app"}
FLUSH_PERIOD = 1.0  # [s] robot time between writes of the audit log
MAX_PENDING = 10000  # audit rows waiting for the store at most (older ones are dropped and counted)


class AppsComponent(Component):
    """Registered third-party apps: their tokens (hashed, revocable), last use, audit log and control lease."""

    name = "apps"
    routers = (router, hook_router, page_router)
    migrations = store.MIGRATIONS + hook_store.MIGRATIONS
    topics: ClassVar = {TOPIC: Scope.ROBOT_READ}  # each event shown only to holders of its own scope

    def __init__(self, core: Core, cfg: Section) -> None:
        super().__init__(core, cfg)
        self.file = AppFile(core.cfg.data_dir() / cfg.file, cfg.max_apps)
        self.last_used: dict[str, str] = {}
        self._pending: list[tuple[str, str, str, str, str]] = []
        self.stats = {"allowed": 0, "refused": 0, "lease_refused": 0, "audit_dropped": 0}
        self.hooks = AppHooks(core, cfg.webhooks, self.file)
        self.feed = Feed(core, self.hooks, cfg.watch_period)

    @classmethod
    def section(cls, cfg: Any) -> Section | None:
        sec = getattr(cfg, cls.name, None)
        return sec if sec is not None and sec.enabled else None

    async def start(self) -> None:
        self.last_used = await self.core.store.call(store.last_used)
        self.core.tokens.apps = self.file
        self.core.spawn("apps.audit", self._writer)
        await self.hooks.start()
        for topic in SOURCES:
            self.core.spawn(f"apps.events.{topic}", lambda topic=topic: self.feed.run_topic(topic))
        self.core.spawn("apps.watch", self.feed.run_watch)

    async def close(self) -> None:
        self.core.tokens.apps = None
        await self.hooks.close()
        await self.flush()

    def diagnostics(self) -> dict[str, Any]:
        live = sum(a.revoked is None for a in self.file.apps().values())
        return {**self.stats, "apps": live, "pending_audit": len(self._pending), "lease": self.core.lease.view(),
                "events": self.feed.count, "webhooks": self.hooks.diagnostics()}

    # ---- audit -----------------------------------------------------------------------------------
    def audit(self, principal: Principal, operation: str, outcome: str, detail: str = "") -> None:
        """Log a request of an app (written to the store within FLUSH_PERIOD); an allowed one is its last use."""
        at = iso(self.core.epoch_now()) or ""
        if outcome == "allowed":
            self.last_used[str(principal.app)] = at
        self.stats["allowed" if outcome == "allowed" else "refused"] += 1
        self._pending.append((str(principal.app), at, operation, outcome, detail))
        if len(self._pending) > MAX_PENDING:
            self.stats["audit_dropped"] += len(self._pending) - MAX_PENDING
            self._pending = self._pending[-MAX_PENDING:]

    async def flush(self) -> None:
        rows, self._pending = self._pending, []
        if rows:
            await self.core.store.call(store.insert_rows, rows, self.cfg.audit_keep)

    async def _writer(self) -> None:
        while True:
            await self.core.sleep(FLUSH_PERIOD)
            await self.flush()

    async def audit_log(self, app_id: str, limit: int) -> list[dict[str, Any]]:
        await self.flush()
        return await self.core.store.call(store.query_rows, app_id, min(limit, self.cfg.audit_limit))

    # ---- the control lease -----------------------------------------------------------------------
    def claim_motion(self, principal: Principal, operation: str) -> None:
        """Take or renew the app's control lease for a motion request, or Conflict (409) saying who holds it."""
        t = self.core.now()
        key = f"app:{principal.app}"
        lease = self.core.lease
        held = lease.held_by(t)
        active = self.core.active_task()
        why = None
        if held is not None and held.call_id != key:
            why = f"the control lease is held by {HOLDERS.get(held.holder, held.holder)}"
        elif active is not None and active.type == "emergency":
            why = "the robot is in an emergency"
        elif held is None and self.core.teleop_active():
            why = "staff are driving the robot by hand"
        if why is not None:
            self.stats["lease_refused"] += 1
            self.audit(principal, operation, "refused", why)
            raise Conflict(f"{why}: an app moves the robot only while it holds the control lease "
                           "(staff > emergency flow > guest calls > apps); try again later")
        lease.acquire(key, "app", t, self.cfg.lease_ttl)

    # ---- registering -----------------------------------------------------------------------------
    def view(self, app: Any) -> dict[str, Any]:
        return {**app.view(), "last_used": self.last_used.get(app.id)}

    def register(self, name: str, scopes: list[str]) -> dict[str, Any]:
        app, token = self.file.add(name, scopes, iso(self.core.epoch_now()) or "")
        log.info("app %s (%s) registered with %s", app.id, app.name, ", ".join(sorted(app.scopes)))
        return {"app": self.view(app), "token": token}

    def list(self) -> list[dict[str, Any]]:
        return [self.view(a) for a in sorted(self.file.apps().values(), key=lambda a: a.created)]

    def get(self, app_id: str) -> dict[str, Any] | None:
        app = self.file.apps().get(app_id)
        return None if app is None else self.view(app)

    def set_page(self, app_id: str, page: dict[str, Any] | None) -> dict[str, Any]:
        app = self.file.set_page(app_id, page)
        if app is None:
            raise InvalidRequest("app_id", f"no live app {app_id!r}")
        return self.view(app)

    def kiosk_pages(self) -> list[dict[str, Any]]:
        """The live apps' kiosk pages, as the kiosk's Activities list them (never a token)."""
        live = sorted((a for a in self.file.apps().values() if a.revoked is None and a.page), key=lambda a: a.created)
        return [{"id": a.id, "name": a.name, **(a.page or {})} for a in live]

    def revoke(self, app_id: str) -> dict[str, Any] | None:
        app = self.file.revoke(app_id, iso(self.core.epoch_now()) or "")
        if app is None:
            return None
        self.core.lease.release(f"app:{app.id}")
        log.info("app %s (%s) revoked", app.id, app.name)
        return self.view(app)
