"""The MQTT bridge component: one supervised connection with backoff; the control loop only ever fills a queue."""

from __future__ import annotations

import asyncio
import json
import logging
import ssl
from typing import TYPE_CHECKING, Any

from ...auth import Role
from ...component import Component, Core
from ...errors import MobikaError
from . import commands, payloads
from .config import MqttConfig
from .discovery import discovery_messages
from .outbox import Message, Outbox
from .stationary import StationarySensors

if TYPE_CHECKING:
    import aiomqtt

log = logging.getLogger(__name__)


class MqttComponent(Component):
    """Publishes state, battery, task, alerts and emergencies; takes commands; turns sensor messages into reports."""

    name = "mqtt"
    cfg: MqttConfig

    def __init__(self, core: Core, cfg: MqttConfig) -> None:
        super().__init__(core, cfg)
        self.base = cfg.base()
        self.outbox = Outbox(cfg.state_queue)
        self.role = Role(cfg.role)
        self.sensors = StationarySensors(core, cfg.sensors)
        self.connected = False
        self._client: aiomqtt.Client | None = None
        self.last_error: str | None = None
        self.stats = {"connects": 0, "announced": 0, "published": 0, "commands": 0, "refused": 0}

    # ---- lifecycle -------------------------------------------------------------------------------
    async def start(self) -> None:
        self.core.spawn("mqtt.link", self._link)
        self.core.spawn("mqtt.state", self._sample)
        self.core.spawn("mqtt.alerts", lambda: self._forward("alerts", "alerts"))
        self.core.spawn("mqtt.emergencies", lambda: self._forward("emergencies", "emergencies"))
        self.core.spawn("mqtt.heartbeats", self._watch)

    async def close(self) -> None:
        """Say offline (retained) while still connected; the link's clean DISCONNECT then keeps the will unsent."""
        client, self._client = self._client, None
        if client is not None and self.connected:
            import aiomqtt
            try:
                await asyncio.wait_for(client.publish(f"{self.base}/availability", "offline", 1, retain=True), 2.0)
            except (aiomqtt.MqttError, TimeoutError) as err:
                log.info("mqtt: offline not published at shutdown: %s", err)

    def diagnostics(self) -> dict[str, Any]:
        return {
            **self.cfg.redacted(), "connected": self.connected, "last_error": self.last_error, **self.stats,
            "state_queued": len(self.outbox.state), "state_dropped": self.outbox.dropped,
            "events_queued": len(self.outbox.events), **self.sensors.diagnostics(),
        }

    # ---- the connection --------------------------------------------------------------------------
    def _client_for(self) -> aiomqtt.Client:
        import aiomqtt  # the client library loads with a configured bridge's first connection, not at every start

        c = self.cfg
        tls = None
        if c.tls:
            tls = aiomqtt.TLSParameters(ca_certs=c.ca_file, certfile=c.cert_file, keyfile=c.key_file,
                                        cert_reqs=ssl.CERT_REQUIRED)
        will = aiomqtt.Will(f"{self.base}/availability", "offline", c.qos, retain=True)
        return aiomqtt.Client(
            c.host, c.port, username=c.username, password=c.password, identifier=c.client_id, will=will,
            keepalive=c.keepalive, tls_params=tls, timeout=10.0, logger=log,
        )

    async def _link(self) -> None:
        """Connect, announce, subscribe, then read and write until the connection breaks; retry with backoff."""
        import aiomqtt

        delay = self.cfg.backoff_initial
        while True:
            try:
                async with self._client_for() as client:
                    self._client = client
                    self.connected, self.last_error, delay = True, None, self.cfg.backoff_initial
                    self.stats["connects"] += 1
                    log.info("mqtt: connected to %s:%d", self.cfg.host, self.cfg.port)
                    await self._announce(client)
                    async with asyncio.TaskGroup() as group:
                        group.create_task(self._read(client))
                        group.create_task(self._write(client))
            except* aiomqtt.MqttError as errs:
                self.last_error = "; ".join(str(e) for e in errs.exceptions)
                log.warning("mqtt: %s:%d: %s; again in %.1f s", self.cfg.host, self.cfg.port, self.last_error, delay)
            finally:
                self.connected = False
            await asyncio.sleep(delay)  # the network's time, not the robot's
            delay = min(2.0 * delay, self.cfg.backoff_max)

    async def _announce(self, client: aiomqtt.Client) -> None:
        qos = self.cfg.qos
        await client.publish(f"{self.base}/availability", "online", qos, retain=True)
        for topic, payload in discovery_messages(self.cfg, sorted(self.core.locations()), self.cfg.discovery):
            await client.publish(topic, payload, qos, retain=True)
        await client.subscribe(f"{self.base}/command", qos)
        for topic in self.sensors.topics():
            await client.subscribe(topic, qos)
        self.sensors.connected()
        self.stats["announced"] += 1
        self._active("alerts")
        self._active("emergencies")

    async def _write(self, client: aiomqtt.Client) -> None:
        while True:
            msg = await self.outbox.next()
            await client.publish(msg.topic, msg.payload, msg.qos, retain=msg.retain)
            self.outbox.done(msg)
            self.stats["published"] += 1

    async def _read(self, client: aiomqtt.Client) -> None:
        async for message in client.messages:
            topic = message.topic.value
            payload = message.payload if isinstance(message.payload, bytes) else str(message.payload).encode()
            if topic == f"{self.base}/command":
                await self._command(payload)
            else:
                await self.sensors.message(topic, payload)

    # ---- outgoing --------------------------------------------------------------------------------
    def _state(self, sub: str, data: Any) -> None:
        self.outbox.put_state(Message(f"{self.base}/{sub}", json.dumps(data), 0, True))

    def _event(self, sub: str, data: Any, retain: bool = False) -> None:
        text = data if isinstance(data, str) else json.dumps(data)
        self.outbox.put_event(Message(f"{self.base}/{sub}", text, self.cfg.qos, retain))

    async def _sample(self) -> None:
        while True:
            status = self.core.status()
            self._state("state", payloads.state(status))
            battery = payloads.battery(status)
            if battery is not None:
                self._state("battery", battery)
            self._state("task", payloads.task(status))
            await self.core.sleep(self.cfg.state_interval)

    def _active(self, service: str) -> None:
        if self.core.has_component(service):
            open_now = self.core.component(service).diagnostics().get("open", 0)
            self._event(f"{service}/active", payloads.on_off(open_now > 0), retain=True)

    async def _forward(self, hub_topic: str, sub: str) -> None:
        """Every message of a hub topic to the broker (the subscription is deep: the bridge drains it at once)."""
        feed = self.core.subscribe(hub_topic, maxsize=10000)
        try:
            while True:
                self._event(sub, await feed.get())
                self._active(sub)
        finally:
            feed.close()

    def _reply(self, cid: str | None, command: str | None, result: dict[str, Any] | None,
               error: commands.CommandRefused | None = None) -> None:
        body: dict[str, Any] = {"id": cid, "command": command, "ok": error is None}
        if error is None:
            body["result"] = result
        else:
            body["error"] = {"code": error.code, "message": str(error)}
        self._event("reply", body)

    # ---- commands --------------------------------------------------------------------------------
    async def _command(self, payload: bytes) -> None:
        self.stats["commands"] += 1
        cmd = None
        try:
            cmd = commands.parse(payload)
            commands.authorise(cmd, self.role, self.cfg.allow_release)
            result = await self._carry_out(cmd)
        except commands.CommandRefused as err:
            self.stats["refused"] += 1
            log.warning("mqtt: command refused (%s): %s", err.code, err)
            self._reply(cmd.id if cmd else commands.correlation(payload), cmd.command if cmd else None, None, err)
            return
        except MobikaError as err:  # an unknown location, the e-stop latched: as the API would answer it
            self.stats["refused"] += 1
            log.warning("mqtt: command %s refused: %s", cmd.command, err)
            self._reply(cmd.id, cmd.command, None, commands.CommandRefused.of(err))
            return
        self._reply(cmd.id, cmd.command, result)

    async def _carry_out(self, cmd: Any) -> dict[str, Any]:
        by = f"mqtt ({self.role.value})"
        if isinstance(cmd, commands.GoTo):
            return (await self.core.navigate_to(cmd.location, cmd.priority)).as_dict()
        if isinstance(cmd, commands.Stop):
            return {"estop": True, "stored": await self.core.estop(cmd.reason, by)}
        return {"estop": False, "stored": await self.core.release_estop(by)}

    async def _watch(self) -> None:
        while True:
            await self.core.sleep(self.cfg.silence_check)
            if self.connected:
                await self.sensors.check()
