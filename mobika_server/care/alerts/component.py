"""The alerts service: raises, stores and escalates alerts, and raises the robot's own (stuck, battery, faults)."""

from __future__ import annotations

import asyncio
import contextlib
import heapq
import logging
import math
from dataclasses import replace
from typing import Any, ClassVar

from ...component import Component
from ...errors import InvalidRequest
from ...integrations.webhooks.queries import WebhookQueries
from ...scopes import Scope
from ...wording.say import Say, Words, in_every_language
from . import store
from .conditions import HealthWatch, from_restart
from .config import AlertsConfig
from .dispatch import TOPIC, Sender, SenderFactory, build_senders
from .errors import AlertNotFound
from .ladder import Ladder, StepDue
from .model import Kind, Severity, State, next_state
from .retention import prune_deliveries
from .robot_alerts import RobotAlerts
from .words import alert_texts, scene_for
from .router import router, webhooks_router

log = logging.getLogger(__name__)

MAX_MESSAGE = 500
PRUNE_EVERY = 3600.0  # [s] between two passes of the deliveries' retention


def _webhook(name: str, cfg: Any, core: Any) -> Sender:
    from ...integrations.webhooks.sender import WebhookSender

    return WebhookSender(name, cfg, core)


def _apprise(name: str, cfg: Any, core: Any) -> Sender:
    from ...integrations.apprise_sender import AppriseSender

    return AppriseSender(name, cfg, core)


def _espa(name: str, cfg: Any, core: Any) -> Sender:
    from ...integrations.espa444.sender import EspaSender

    return EspaSender(name, cfg, core)


FACTORIES: dict[str, SenderFactory] = {"webhook": _webhook, "apprise": _apprise, "espa444": _espa}


def _alert_id(value: int | str) -> int:
    """An alert id as stored (an int; its decimal text is taken too); AlertNotFound for anything else."""
    try:
        return int(value)
    except (TypeError, ValueError) as err:
        raise AlertNotFound(f"no alert with id {value!r}") from err


def _member(enum: Any, value: Any, field: str) -> Any:
    try:
        return enum(value)
    except ValueError as err:
        allowed = ", ".join(m.value for m in enum)
        raise InvalidRequest(field, f"{value!r} is not one of {allowed}") from err


def check_place(place: Any) -> dict[str, Any] | None:
    """``{"location": name}`` or ``{"x": .., "y": ..}`` [m], or None; anything else is an InvalidRequest."""
    if place is None:
        return None
    if (
        isinstance(place, dict) and set(place) == {"location"} and isinstance(place["location"], str)
        and 1 <= len(place["location"]) <= 64
    ):
        return {"location": place["location"]}
    if isinstance(place, dict) and set(place) == {"x", "y"}:
        x, y = place["x"], place["y"]
        if all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in (x, y)):
            return {"x": float(x), "y": float(y)}
    raise InvalidRequest("place", 'must be {"location": name} or {"x": metres, "y": metres}')


class AlertsComponent(RobotAlerts, WebhookQueries, Component):
    """Everything staff must know, one model: open → acknowledged → resolved, with an escalation ladder."""

    name = "alerts"
    routers = (router, webhooks_router)
    topics: ClassVar = {TOPIC: Scope.ALERTS_READ}
    migrations = store.MIGRATIONS
    cfg: AlertsConfig

    @classmethod
    def section(cls, cfg: Any) -> AlertsConfig | None:
        section = getattr(cfg, cls.name, None)
        return section if section is not None and section.enabled else None

    def __init__(self, core: Any, cfg: AlertsConfig) -> None:
        super().__init__(core, cfg)
        self.ladder = Ladder([s.after for s in cfg.ladder], cfg.repeat_interval, cfg.repeat_max)
        self.senders = build_senders(cfg.targets, core, FACTORIES, cfg.language)
        self.health = HealthWatch(cfg.fault_after, cfg.clear_after, cfg.battery_critical, cfg.battery_clear)
        self._open: dict[int, list[float]] = {}  # open alert id -> [created [s], steps sent]
        self._due: list[tuple[float, int, int]] = []  # heap of (next step due [s], alert id, steps sent then)
        self._lock = asyncio.Lock()
        self._wake = asyncio.Event()
        self._inflight: set[asyncio.Task[None]] = set()
        self._closing = False
        self.steps_sent = 0

    # ---- lifecycle -------------------------------------------------------------------------------
    async def start(self) -> None:
        for alert, sent in await self.core.store.call(store.open_alerts):
            self._open[alert["id"]] = [alert["created"], sent]
            self._schedule(alert["id"])
        for alert in await self.core.store.call(store.list_alerts, ["open", "acknowledged"], [], None, 10_000):
            if alert["source"] == "robot" and self.health.watches(alert["dedupe_key"]):
                self.health.seed(alert["dedupe_key"])
        for sender in self.senders.values():
            await sender.start()
        for delivery in await self.core.store.call(lambda c: store.deliveries(c, state="pending", limit=10_000)):
            if delivery["target"] in self.senders:
                self._launch(delivery)  # cut short by a stop or a crash: resumed (webhooks keep their message id)
            else:
                fields = {"state": "skipped", "updated": self.core.epoch_now(), "detail": "target no longer configured"}
                await self.core.store.call(store.update_delivery, delivery["id"], fields)
        self.core.spawn("alerts.ladder", self._run_ladder)
        self.core.spawn("alerts.events", self._watch_events)
        self.core.spawn("alerts.health", self._watch_health)
        self.core.spawn("alerts.prune", self._prune)
        restart = from_restart(self.core.start_report(), bool(self.core.status().get("estop")))
        if restart is not None:
            pose = self.core.pose()
            await self._raise_spec(replace(restart, place={"x": round(pose.x, 3), "y": round(pose.y, 3)}))

    async def close(self) -> None:
        self._closing = True  # nothing new is sent; deliveries cut short stay pending and resume at the next start
        for task in list(self._inflight):
            task.cancel()
        for task in list(self._inflight):
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        for sender in self.senders.values():
            with contextlib.suppress(Exception):
                await sender.close()

    def diagnostics(self) -> dict[str, Any]:
        return {
            "open": len(self._open), "steps_sent": self.steps_sent, "deliveries_in_flight": len(self._inflight),
            "targets": {name: s.diagnostics() for name, s in self.senders.items()},
        }

    async def _prune(self) -> None:
        """At start and then hourly: finished deliveries older than [alerts] delivery_retention go, a chunk at a
        time (the store's thread serves the others between chunks)."""
        while True:
            before = self.core.epoch_now() - self.cfg.delivery_retention * 86400.0
            total = 0
            while (n := await self.core.store.call(prune_deliveries, before)) > 0:
                total += n
            if total:
                log.info("%d finished deliveries older than %g days deleted", total, self.cfg.delivery_retention)
            await self.core.sleep(PRUNE_EVERY)

    # ---- the interface other components use ------------------------------------------------------
    async def raise_alert(
        self, kind: str, severity: str, message: str, *, resident_id: str | None = None,
        place: dict[str, Any] | None = None, source: str | None = None, dedupe_key: str | None = None,
        words: Words | None = None, title: Say | None = None,
    ) -> dict[str, Any]:
        """Raise an alert (or return the unresolved one with the same ``dedupe_key``) and start its ladder.

        ``message`` is the engineers' line (logs, the API's ``message``); ``words`` and ``title`` (phrases of
        :mod:`mobika_server.wording`) are what people read, rendered now in every language into ``texts``."""
        kind, severity = _member(Kind, kind, "kind"), _member(Severity, severity, "severity")
        if not isinstance(message, str) or not 1 <= len(message) <= MAX_MESSAGE:
            raise InvalidRequest("message", f"must be text of 1 to {MAX_MESSAGE} characters")
        scene = scene_for(self.core, self.cfg.timezone, resident_id)
        place, now = check_place(place), self.core.epoch_now()
        row = {
            "kind": kind.value, "severity": severity.value, "message": message, "resident_id": resident_id,
            "place": place, "source": source, "dedupe_key": dedupe_key, "created": now,
            "texts": alert_texts(kind.value, message, words, title, scene, resident_id, place, now),
        }
        async with self._lock:
            result = await self.core.store.call(store.insert_alert, row)
            alert = result["alert"]
            if result["new"]:
                self._open[alert["id"]] = [alert["created"], 0]
                self._schedule(alert["id"])
        if result["new"]:
            log.warning("alert %d raised: %s %s: %s", alert["id"], alert["severity"], alert["kind"], message)
            self.core.publish(TOPIC, {"event": "raised", "alert": alert})
            self._wake.set()
        return alert

    async def add_note(self, alert_id: int | str, text: str, words: Words | None = None) -> dict[str, Any]:
        """Add what was learnt since to an alert's message, and ``words`` to its texts (its severity and state
        stay); event 'updated'."""
        alert_id = _alert_id(alert_id)
        async with self._lock:
            said = None
            if words is not None:
                current = await self.core.store.call(store.get_alert, alert_id)
                scene = scene_for(self.core, self.cfg.timezone, current and current["resident_id"])
                said = in_every_language(words, scene)
            alert = await self.core.store.call(store.append_message, alert_id, text, MAX_MESSAGE, said)
        if alert is None:
            raise AlertNotFound(f"no alert with id {alert_id}")
        log.warning("alert %d: %s", alert_id, text)
        self.core.publish(TOPIC, {"event": "updated", "alert": alert})
        return alert

    async def acknowledge(self, alert_id: int | str, by: str) -> dict[str, Any]:
        """Acknowledge an open alert (its ladder stops); TransitionError (409) if it is not open."""
        return await self._transition(alert_id, "ack", by)

    async def resolve(self, alert_id: int | str, by: str) -> dict[str, Any]:
        """Resolve an alert (its ladder stops); TransitionError (409) if it is resolved already."""
        return await self._transition(alert_id, "resolve", by)

    async def _transition(self, alert_id: int | str, action: str, by: str) -> dict[str, Any]:
        alert_id = _alert_id(alert_id)
        async with self._lock:
            alert = await self.core.store.call(store.get_alert, alert_id)
            if alert is None:
                raise AlertNotFound(f"no alert with id {alert_id}")
            state = next_state(State(alert["state"]), action)
            now = self.core.epoch_now()
            alert = await self.core.store.call(store.set_state, alert_id, state.value, now, by)
            self._open.pop(alert_id, None)
            notices = [] if self._closing else await self.core.store.call(store.insert_notices, alert_id, state.value, now)
        self.core.publish(TOPIC, {"event": state.value, "alert": alert})
        self._wake.set()
        for delivery_id in notices:  # the webhook receivers the ladder reached learn it too
            self._launch(await self.core.store.call(store.get_delivery, delivery_id))
        return alert

    # ---- queries ---------------------------------------------------------------------------------
    async def get(self, alert_id: int | str) -> dict[str, Any]:
        """An alert with its ladder steps, their deliveries and when the next step falls due."""
        alert_id = _alert_id(alert_id)

        def read(conn: Any) -> dict[str, Any] | None:
            alert = store.get_alert(conn, alert_id)
            if alert is None:
                return None
            return {**alert, "steps": store.steps_of(conn, alert_id), "deliveries": store.deliveries(conn, alert_id=alert_id)}

        alert = await self.core.store.call(read)
        if alert is None:
            raise AlertNotFound(f"no alert with id {alert_id}")
        progress = self._open.get(alert_id)
        due = None if progress is None else self.ladder.next_due(*progress)
        alert["next_step_at"] = store.iso(due)
        return alert

    async def list(self, states: list[str], kinds: list[str], since: float | None) -> list[dict[str, Any]]:
        return await self.core.store.call(store.list_alerts, states, kinds, since, self.cfg.list_limit)

    # ---- the ladder ------------------------------------------------------------------------------
    def _schedule(self, alert_id: int) -> None:
        """Put the open alert's next step into the heap of due times (entries left by earlier steps are skipped)."""
        progress = self._open.get(alert_id)
        due = None if progress is None else self.ladder.next_due(*progress)
        if due is not None:
            heapq.heappush(self._due, (due, alert_id, int(progress[1])))

    def _pop_due(self, now: float) -> list[tuple[int, StepDue]]:
        """Every step due by ``now``, over all open alerts, from the heap (O(log n) each, not a scan of all)."""
        out = []
        while self._due and self._due[0][0] <= now:
            _, alert_id, sent = heapq.heappop(self._due)
            progress = self._open.get(alert_id)
            if progress is not None and progress[1] == sent:
                out += [(alert_id, step) for step in self.ladder.due(progress[0], sent, now)]
        return out

    async def _run_ladder(self) -> None:
        while True:
            self._wake.clear()
            now = self.core.epoch_now()
            due = self._pop_due(now)
            if due:
                await self._send_steps(due, now)
            wait = None if not self._due else self._due[0][0] - self.core.epoch_now()
            if not due:
                await self._sleep_or_wake(wait)

    async def _sleep_or_wake(self, seconds: float | None) -> None:
        woken = asyncio.ensure_future(self._wake.wait())
        waits: set[asyncio.Future[Any]] = {woken}
        if seconds is not None:
            waits.add(asyncio.ensure_future(self.core.sleep(max(seconds, 0.0))))
        try:
            await asyncio.wait(waits, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for w in waits:
                w.cancel()

    async def _send_steps(self, due: list[tuple[int, StepDue]], now: float) -> None:
        """Record the steps due, over every alert, and their deliveries in one transaction (so no step is sent
        twice), then deliver them all at once: none waits for another's."""
        async with self._lock:
            due = [(alert_id, step) for alert_id, step in due if alert_id in self._open]
            if self._closing or not due:
                return
            rows = [(alert_id, s.n, s.step, s.repeat, s.due, now,
                     [(name, self.senders[name].type) for name in self.cfg.ladder[s.step].targets])
                    for alert_id, s in due]
            sent = await self.core.store.call(store.insert_steps, rows, self._message)
            for alert_id, step in due:
                if alert_id in self._open:
                    self._open[alert_id][1] = step.n + 1
                    self._schedule(alert_id)
            self.steps_sent += len(due)
        for alert, step, deliveries in sent:
            log.info("alert %d: escalation step %d (repeat %d) to %s", alert["id"], step["step"], step["repeat"],
                     ", ".join(step["targets"]))
            for delivery in deliveries:
                self._launch(delivery, alert, step)

    def _message(self, target: str, alert: dict[str, Any], step: dict[str, Any], at: float) -> tuple[str, str] | None:
        """The target's message for a step being stored; one that cannot be made fails that delivery alone, when it
        is sent, not the transaction of every step due."""
        try:
            return self.senders[target].message(alert, step, at)
        except Exception as err:  # noqa: BLE001 - the ladder's other steps and targets must still be stored and sent
            log.error("alert %s: no message for %s yet: %s", alert.get("id"), target, err)
            return None

    def _launch(
        self, delivery: dict[str, Any], alert: dict[str, Any] | None = None, step: dict[str, Any] | None = None
    ) -> None:
        """Deliver in a task of its own; ``alert`` and ``step`` as just stored (else they are read first)."""
        sender = self.senders.get(delivery["target"])
        if sender is None or self._closing:
            return
        task = asyncio.ensure_future(self._deliver(sender, delivery, alert, step))
        self._inflight.add(task)
        task.add_done_callback(self._inflight.discard)

    async def _deliver(
        self, sender: Sender, delivery: dict[str, Any], alert: dict[str, Any] | None, step: dict[str, Any] | None
    ) -> None:
        def read(conn: Any) -> tuple[Any, Any]:
            steps = store.steps_of(conn, delivery["alert_id"])
            return store.get_alert(conn, delivery["alert_id"]), next((s for s in steps if s["id"] == delivery["step_id"]), None)

        if alert is None:
            alert, step = await self.core.store.batch(read)
        try:
            await sender.deliver(delivery, alert, step or {})
        except asyncio.CancelledError:
            raise
        except Exception as err:  # noqa: BLE001 - one target's failure must not stop the others
            log.error("delivery %d to %s failed: %s", delivery["id"], sender.name, err)
            await sender.record(delivery["id"], state="failed", detail=f"{type(err).__name__}: {err}"[:500])

    async def replay(self, delivery_id: int, webhook_only: bool = False) -> dict[str, Any]:
        """Send a stored delivery again (same message), now; returns the delivery as it is queued."""
        delivery = await self.core.store.call(store.get_delivery, delivery_id)
        if delivery is None or (webhook_only and delivery["type"] != "webhook"):
            raise AlertNotFound(f"no {'webhook ' if webhook_only else ''}delivery with id {delivery_id}")
        sender = self.senders.get(delivery["target"])
        if sender is None:
            raise InvalidRequest("id", f"target {delivery['target']!r} of delivery {delivery_id} is not configured now")
        await sender.replay(delivery)
        delivery = await self.core.store.call(store.get_delivery, delivery_id)
        self._launch(delivery)
        return delivery
