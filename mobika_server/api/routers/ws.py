"""WebSocket /api/v1/ws: subscribe to topics with a rate; the first message is the full state."""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
from typing import Any

from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from pydantic import ValidationError

from ...auth import Role
from ...errors import InvalidRequest
from ...hardware.interfaces import TOPIC_SCAN
from ...runtime import Robot
from ...scopes import Principal, Scope, role_principal
from ..deps import principal_for
from ..rpc.session import RpcEndpoint
from ..schemas import PersonsBatch
from ..streams import state_delta
from ..v1 import V1

router = APIRouter(prefix=V1, tags=["stream"])

TOPICS = {"state": 5.0, "scan": 10.0, "persons": 5.0, "events": 0.0, "apps": 0.0}
TOPIC_EVENTS = "events"
TOPIC_APPS = "apps"  # apps' own events (JSON-RPC emit), each shown only to subscribers holding its scope
TOPIC_APP_EVENTS = "app_events"  # the robot's events for apps (apps.events.AppEvent), each as its scopes show it
TOPIC_SCOPES = {"state": Scope.ROBOT_READ, "scan": Scope.MAP_READ, "persons": Scope.PERSONS_READ,
                "events": Scope.ROBOT_READ, "apps": Scope.ROBOT_READ}
CLOSE_UNAUTHORIZED, CLOSE_FORBIDDEN, CLOSE_STALE, CLOSE_BUSY = 4401, 4403, 4408, 4429
CLOSE_UNSUPPORTED, CLOSE_INVALID, CLOSE_TOO_BIG = 1003, 1007, 1009  # RFC 6455 section 7.4.1
MAX_MESSAGE_CHARS = 65536


def _authenticate(robot: Robot, ws: WebSocket) -> tuple[Principal | None, str | None, str | None]:
    """The client (role and scopes), its paired device id (None for a role token) and its bearer token (None for a
    ticket): JSON-RPC calls carry the token, so a staff login's name and a tablet's device count as over HTTP."""
    ticket = ws.query_params.get("ticket")
    if ticket:
        entry = robot.tokens.redeem_ticket_entry(ticket)
        if entry is None:
            return None, None, None
        app = None if entry.app is None else robot.tokens.app_of_id(entry.app)
        if entry.app is not None and app is None:  # revoked between the ticket and the stream
            return None, None, None
        principal = role_principal(entry.role) if app is None else Principal(Role.APP, app.scopes, app.id, app.name)
        return principal, entry.device, None
    header = ws.headers.get("authorization", "")
    if header.lower().startswith("bearer "):
        token = header[7:].strip()
        return principal_for(robot, token), robot.tokens.device_of(token), token
    return None, None, None


def topic_scopes(robot: Robot) -> dict[str, Scope]:
    """Every topic a client may subscribe to, with the scope it needs."""
    return {**TOPIC_SCOPES, **robot.ws_topics()}


class Session:
    """One client: its subscriptions, each a sender task at the client's rate."""

    def __init__(
        self, robot: Robot, ws: WebSocket, principal: Principal, device: str | None = None, token: str | None = None
    ) -> None:
        self.robot, self.ws, self.principal, self.device, self.token = robot, ws, principal, device, token
        self.role = principal.role
        self.rpc = RpcEndpoint(ws.app, self)
        self.rpc_used = False  # the client speaks JSON-RPC: malformed JSON is answered -32700, not closed
        self.rpc_topics: set[str] = set()  # topics subscribed with JSON-RPC: delivered as notifications
        self.senders: dict[str, asyncio.Task[None]] = {}
        self.lock = asyncio.Lock()
        self.beating = False  # the client heartbeats: it is pinged, and closed when silent for stale_after

    async def send_text(self, text: str) -> None:
        async with self.lock:
            await self.ws.send_text(text)

    async def send(self, obj: dict[str, Any]) -> None:
        await self.send_text(json.dumps(obj, separators=(",", ":")))

    def subscribe(self, topic: str, rate: float) -> None:
        self.unsubscribe(topic)
        senders = {"state": self._state, "scan": self._scan, "persons": self._persons}
        coro = senders[topic](rate) if topic in senders else self._events(topic)
        self.senders[topic] = asyncio.create_task(coro, name=f"ws.{topic}")

    def unsubscribe(self, topic: str) -> None:
        task = self.senders.pop(topic, None)
        if task is not None:
            task.cancel()

    def close(self) -> None:
        for topic in list(self.senders):
            self.unsubscribe(topic)

    async def _state(self, rate: float) -> None:
        period = 1.0 / rate
        previous: dict[str, Any] | None = None
        loop = asyncio.get_running_loop()
        while True:
            t0 = loop.time()
            current = self.robot.status()
            if previous is None:
                await self.send({"type": "state", "full": True, "data": current})
            else:
                await self.send({"type": "state", "full": False, "data": state_delta(previous, current)})
            previous = current
            await asyncio.sleep(max(0.0, period - (loop.time() - t0)))

    async def _scan(self, rate: float) -> None:
        period = 1.0 / rate
        sub = self.robot.hub.subscribe(TOPIC_SCAN)
        loop = asyncio.get_running_loop()
        last = -math.inf
        try:
            while True:
                scan = await sub.get()
                now = loop.time()
                if now - last < period * 0.9:
                    continue
                last = now
                await self.send_text(self.ws.app.state.scan_cache.text(scan, self.robot.pose()))
        finally:
            sub.close()

    async def _pings(self) -> None:
        """Heartbeat the client: a ping every ping_interval, answered by any message (a pong, usually)."""
        while True:
            await self.send({"type": "ping"})
            await asyncio.sleep(self.robot.cfg.websocket.ping_interval)

    async def heartbeat(self, msg: dict[str, Any]) -> None:
        if not self.beating:
            self.beating = True
            self.senders["ping"] = asyncio.create_task(self._pings(), name="ws.ping")
        if msg["op"] == "ping":
            await self.send({"type": "pong"})

    async def _persons(self, rate: float) -> None:
        while True:
            await self.send({"type": "persons", "data": self.robot.persons.tracks()})
            await asyncio.sleep(1.0 / rate)

    async def _events(self, topic: str) -> None:
        """An event-driven topic: every message, in order (``events``, ``apps`` or a component's topic); as JSON-RPC
        notifications when subscribed with JSON-RPC."""
        sub = self.robot.hub.subscribe(topic, maxsize=256)
        kind = "event" if topic == TOPIC_EVENTS else topic
        try:
            while True:
                data = await sub.get()
                if topic == TOPIC_APPS and data.get("scope") not in self.principal.scopes:
                    continue
                if topic == TOPIC_APP_EVENTS:
                    data = data.message(self.principal.scopes)
                    if data is None:
                        continue
                if topic in self.rpc_topics:
                    await self.send({"jsonrpc": "2.0", "method": "event", "params": {"topic": topic, "data": data}})
                else:
                    await self.send({"type": kind, "data": data})
        finally:
            sub.close()

    async def rpc_subscription(self, topic: Any, on: bool) -> str | None:
        """Subscribe to (or leave) an event-driven topic for JSON-RPC notifications; why not, or None."""
        needs = topic_scopes(self.robot)
        if topic not in needs:
            return f"params.topic: unknown topic {topic!r} (known: {', '.join(needs)})"
        if needs[topic] not in self.principal.scopes:
            return f"topic: {self.principal.who()} may not subscribe to {topic!r}"
        if TOPICS.get(topic, 0.0) > 0.0:
            return f"params.topic: {topic!r} streams at a rate: subscribe with {{\"op\": \"subscribe\"}}"
        if on:
            self.rpc_topics.add(topic)
            self.subscribe(topic, 0.0)
        else:
            self.rpc_topics.discard(topic)
            self.unsubscribe(topic)
        return None

    async def publish_persons(self, msg: dict[str, Any]) -> None:
        """A detector's batch over the stream: the same checks as POST /persons; answered with ack or error."""
        try:
            batch = PersonsBatch.model_validate(msg.get("batch"))
            accepted = self.robot.persons.ingest(batch)
        except ValidationError as err:
            first = err.errors()[0]
            where = ".".join(str(p) for p in first["loc"]) or "batch"
            await self.send({"type": "error", "message": f"batch.{where}: {first['msg']}"})
            return
        except InvalidRequest as err:
            await self.send({"type": "error", "message": f"batch.{err}"})
            return
        await self.send({"type": "ack", "accepted": accepted})

    async def handle(self, msg: Any) -> None:
        if self.principal.app is not None and self.robot.tokens.app_of_id(self.principal.app) is None:
            await self.ws.close(CLOSE_UNAUTHORIZED, "this app's token is revoked")
            return
        if isinstance(msg, list) or (isinstance(msg, dict) and "jsonrpc" in msg):
            self.rpc_used = True
            await self.rpc.handle(msg)
            return
        if isinstance(msg, dict) and msg.get("op") in ("ping", "pong"):
            await self.heartbeat(msg)
            return
        owner = _component_ops(self.robot).get(msg.get("op")) if isinstance(msg, dict) else None
        if owner is not None:  # a component's op (a call's signalling): the component authorises it
            await owner.ws_message(self, msg)
            return
        scopes = self.principal.scopes
        if isinstance(msg, dict) and msg.get("op") == "persons" and Scope.PERSONS_REPORT in scopes:
            await self.publish_persons(msg)
            return
        if not scopes & set(topic_scopes(self.robot).values()):
            await self.send({"type": "error",
                             "message": f"{self.principal.who()} may only send {{\"op\": \"persons\"}}"})
            return
        if not isinstance(msg, dict) or msg.get("op") not in ("subscribe", "unsubscribe"):
            await self.send({"type": "error", "message": "expected {\"op\": \"subscribe\"|\"unsubscribe\", \"topic\": ...}"})
            return
        topic = msg.get("topic")
        extra = self.robot.ws_topics()
        needs = topic_scopes(self.robot)
        if topic not in needs:
            known = ", ".join(needs)
            await self.send({"type": "error", "message": f"topic: unknown topic {topic!r} (known: {known})"})
            return
        if needs[topic] not in scopes:
            await self.send({"type": "error",
                             "message": f"topic: {self.principal.who()} may not subscribe to {topic!r}"})
            return
        if msg["op"] == "unsubscribe":
            self.unsubscribe(topic)
            await self.send({"type": "unsubscribed", "topic": topic})
            return
        rate = msg.get("rate", TOPICS.get(topic, 0.0))
        if TOPICS.get(topic, 0.0) == 0.0 or topic in extra:
            self.subscribe(topic, 0.0)
            await self.send({"type": "subscribed", "topic": topic})
            return
        max_rate = self.robot.cfg.websocket.max_rate
        if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not math.isfinite(rate) or not 0 < rate <= max_rate:
            await self.send({"type": "error", "message": f"rate: must be a number in (0, {max_rate}] Hz"})
            return
        self.subscribe(topic, float(rate))
        await self.send({"type": "subscribed", "topic": topic, "rate": float(rate)})


def _component_ops(robot: Robot) -> dict[str, Any]:
    return {op: c for c in robot.components.values() for op in c.ws_ops}


@router.websocket("/ws")
async def stream(ws: WebSocket) -> None:
    robot: Robot | None = getattr(ws.app.state, "robot", None)
    await ws.accept()
    if robot is None:
        await ws.close(1013, "robot not running")
        return
    principal, device, token = _authenticate(robot, ws)
    if principal is None:
        await ws.close(CLOSE_UNAUTHORIZED, "missing, unknown or used token/ticket")
        return
    role = principal.role
    quota = getattr(robot.cfg.websocket.quotas, role.value)
    if quota == 0:
        await ws.close(CLOSE_FORBIDDEN, f"not allowed: the {role.value} role has no stream ([websocket.quotas])")
        return
    if robot.ws_clients[role] >= quota:
        await ws.close(CLOSE_BUSY, f"too many {role.value} clients ({quota})")
        return
    session = Session(robot, ws, principal, device, token)
    robot.ws_clients[role] += 1
    tablet = robot.components.get("tablet") if role is Role.TABLET else None
    kiosk = device or role.value
    if tablet is not None:
        tablet.kiosk_connected(kiosk)
    try:
        topics = {t: TOPICS.get(t, 0.0) for t, scope in topic_scopes(robot).items() if scope in principal.scopes}
        await session.send({"type": "hello", "role": role.value, "topics": topics})
        if Scope.ROBOT_READ in principal.scopes:
            session.subscribe("state", TOPICS["state"])
        while True:
            silence = robot.cfg.websocket.stale_after if session.beating else None
            try:
                message = await asyncio.wait_for(ws.receive(), silence)
            except TimeoutError:
                with contextlib.suppress(Exception):  # a dead link may not take the close frame either
                    await asyncio.wait_for(ws.close(CLOSE_STALE, "heartbeat timeout"), 1.0)
                break
            if message["type"] == "websocket.disconnect":
                break
            if tablet is not None:
                tablet.kiosk_seen(kiosk)
            text = message.get("text")
            if text is None:
                await ws.close(CLOSE_UNSUPPORTED, "binary frames are not supported: send JSON text")
                break
            if len(text) > MAX_MESSAGE_CHARS:
                await ws.close(CLOSE_TOO_BIG, f"message over {MAX_MESSAGE_CHARS} characters")
                break
            try:
                msg = json.loads(text)
            except (ValueError, RecursionError) as err:
                if session.rpc_used:  # a JSON-RPC client is answered as the specification says
                    await session.rpc.parse_error(type(err).__name__)
                    continue
                await ws.close(CLOSE_INVALID, f"malformed JSON: {type(err).__name__}")
                break
            await session.handle(msg)
    except WebSocketDisconnect:
        pass
    finally:
        robot.ws_clients[role] -= 1
        session.close()
        ws.app.state.rpc_hub.gone(session)
        for comp in robot.components.values():
            comp.ws_closed(session)
        if tablet is not None:
            tablet.kiosk_gone(kiosk)
