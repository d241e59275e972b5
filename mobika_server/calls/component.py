"""The calls component: the call log, ringing and timeouts, signalling between a call's two parties, the control
lease for driving in a call, and emergencies preempting guests."""

from __future__ import annotations

import asyncio
import logging
import math
import secrets
import time
from typing import Any

from ..auth import Role
from ..component import Component, Core
from ..config_base import Section
from ..errors import Conflict, InvalidRequest
from ..care.reminders.store import iso
from ..scopes import Scope
from . import store
from .guests import GuestConflict, GuestDenied, check_pin, check_usable
from .hours import local_time
from .links import GuestLinks, call_length, public_guest
from .machine import FINAL, LIVE, Call, CallState, CallStateError, Timeouts
from .model import CallBody
from .router import router
from .signalling import Lines, send, send_all
from .turn import ice_servers

log = logging.getLogger(__name__)
TOPIC = "calls"
RELAYED = ("offer", "answer", "ice", "bye")
GUEST_TASK_PRIORITY = 10  # a guest's "go to": below every care task


class CallNotFound(InvalidRequest):
    def __init__(self, call_id: str) -> None:
        super().__init__("call", f"no call {call_id!r}")


class CallsComponent(Component):
    """Calls between the robot's tablet (the ``robot`` party) and staff or a guest (the ``remote`` party)."""

    name = "calls"
    routers = (router,)
    topics = {TOPIC: Scope.CALLS_READ}
    migrations = store.MIGRATIONS
    ws_ops = ("call",)

    def __init__(self, core: Core, cfg: Section) -> None:
        super().__init__(core, cfg)
        self.calls: dict[str, Call] = {}  # calls not final
        self.finished: dict[str, Call] = {}  # the last calls that ended, for a clear 409 to a late message
        self.lines = Lines()
        self.guests = GuestLinks(core, cfg, self.lines)
        self.lease = core.lease
        self.timeouts = Timeouts(cfg.ring_timeout, cfg.connect_timeout, cfg.reconnect_timeout)
        self.stats = {"calls": 0, "drive": 0, "drive_refused": 0, "relayed": 0, "preempted": 0}
        self.guest_tasks: dict[str, str] = {}  # a guest's call → the task its last "go" started
        self.drive_log: list[tuple[str, float]] = []  # the last drive commands' (path, latency [ms])

    @classmethod
    def section(cls, cfg: Any) -> Section | None:
        sec = getattr(cfg, cls.name, None)
        return sec if sec is not None and sec.enabled else None

    async def start(self) -> None:
        t = self.core.epoch_now()
        await self.guests.load()
        for call_id in await self.core.store.call(store.unfinished_calls, tuple(s.value for s in FINAL)):
            row = (await self.core.store.call(store.query_calls, 1, call_id))[0]
            row["state"] = CallState.FAILED.value
            entry = {"state": "failed", "at": t, "by": "restart", "reason": "the daemon stopped during the call"}
            await self.core.store.call(store.save_call, row, [entry], t)
        self.core.spawn("calls.tick", self._ticker)
        if self.core.has_component("emergencies"):
            self.core.spawn("calls.emergencies", self._follow_emergencies)

    async def close(self) -> None:
        t = self.core.epoch_now()
        for call in list(self.calls.values()):
            await self._changed(call, call.fail(t, "shutdown", "the daemon is stopping"))

    def diagnostics(self) -> dict[str, Any]:
        return {**self.stats, "open": len(self.calls), "lease": self.lease.view(), "drive_latency": self._latency()}

    def _latency(self) -> dict[str, Any]:
        """The last drive commands' caller → daemon latency [ms] by path (p50, p95, count)."""
        out: dict[str, Any] = {}
        for via in ("datachannel", "ws"):
            values = sorted(v for w, v in self.drive_log if w == via)
            if values:
                out[via] = {"p50": _quantile(values, 0.5), "p95": _quantile(values, 0.95), "count": len(values)}
        return out

    # ---- the call log ----------------------------------------------------------------------------
    def view(self, call: Call) -> dict[str, Any]:
        return {
            "id": call.id, "kind": call.kind, "state": call.state.value, "callee": call.callee,
            "remote": call.remote, "auto_accept": call.auto_accept, "resident_id": call.resident_id,
            "emergency_id": call.emergency_id, "permissions": call.permissions,
            "created": iso(call.created), "created_t": call.created,
            "deadline": None if call.deadline is None else round(call.deadline - self.core.epoch_now(), 1),
            "transitions": [{**e, "at": iso(e["at"])} for e in call.transitions],
            "lease": self.lease.lease is not None and self.lease.lease.call_id == call.id,
        }

    async def list(self) -> list[dict[str, Any]]:
        rows = await self.core.store.call(store.query_calls, self.cfg.list_limit)
        return [self.view(self.calls[r["id"]]) if r["id"] in self.calls else _stored_view(r) for r in rows]

    async def get(self, call_id: str) -> dict[str, Any]:
        if call_id in self.calls:
            return self.view(self.calls[call_id])
        rows = await self.core.store.call(store.query_calls, 1, call_id)
        if not rows:
            raise CallNotFound(call_id)
        return _stored_view(rows[0])

    async def _changed(self, call: Call, entry: dict[str, Any] | None) -> None:
        """Store the transition, tell the topic and both parties; a final call releases the lease."""
        if entry is None:
            return
        view = self.view(call)
        await self.core.store.call(store.save_call, view, [entry], entry["at"])
        if call.final:
            self.calls.pop(call.id, None)
            self.finished = {**dict(list(self.finished.items())[-99:]), call.id: call}
            if self.lease.release(call.id):
                self.core.stop_teleop()
        event = {"event": "state", "call": view}
        self.core.publish(TOPIC, event)
        targets = self.lines.sessions(call.id)
        link = call.remote.get("link")
        if link is not None:
            targets += [s for s in self.lines.listening.get(link, ()) if s not in targets]
        await send_all(targets, {"type": "call", **event})
        if call.final:
            self.lines.hang_up(call.id)
        log.info("call %s (%s) %s by %s %s", call.id, call.kind, entry["state"], entry["by"], entry["reason"])

    async def _ticker(self) -> None:
        while True:
            t = self.core.epoch_now()
            for call in list(self.calls.values()):
                await self._changed(call, call.step(t))
            await self.core.sleep(self.cfg.tick)

    # ---- placing, answering, ending ----------------------------------------------------------------
    async def place(self, body: CallBody, role: Role, device: str | None) -> dict[str, Any]:
        t = self.core.epoch_now()
        if role is Role.OPERATOR:
            if body.to is not None or body.link is not None or body.pin is not None:
                raise InvalidRequest("to", "staff call the robot: give kind (staff, look_in, emergency), "
                                     "not to/link/pin")
            kind = body.kind or "staff"
            auto = kind in self.cfg.auto_accept
            remote = {"type": "staff", "name": body.name or "Staff"}
            call = self._new(kind, "robot", remote, t, "operator", auto_accept=auto,
                             resident_id=body.resident_id, emergency_id=body.emergency_id,
                             permissions={"drive": True, "locations": sorted(self.core.locations()),
                                          "tablet_height": True})
        elif role is Role.TABLET:
            if body.kind is not None or body.pin is not None:
                raise InvalidRequest("kind", "the tablet calls with to = staff or guest")
            if body.to == "guest":
                link = self.guests.to_call(body.link)
                call = self._new("resident", "remote", self.guests.remote(link), t, f"tablet:{device or '-'}",
                                 resident_id=link["resident_id"], permissions=dict(link["permissions"]),
                                 max_length=call_length(link, t))
            elif body.to == "staff":
                call = self._new("resident", "remote", {"type": "staff", "name": "the nurse"}, t,
                                 f"tablet:{device or '-'}", resident_id=body.resident_id,
                                 permissions={"drive": True, "locations": sorted(self.core.locations()),
                                              "tablet_height": True})
            else:
                raise InvalidRequest("to", "whom the resident calls: staff or guest")
        else:
            link = self.guests.of_device(device)
            zone = (link.get("hours") or {}).get("timezone") or self.guests.zone(link["resident_id"])
            check_usable(link, t, when=lambda x: local_time(x, zone))
            if body.model_fields_set - {"pin", "name"}:
                raise InvalidRequest("kind", "a guest calls the robot: give only the link's pin")
            if not await asyncio.to_thread(check_pin, link, body.pin):  # PBKDF2: off the event loop
                await self.guests.log_use(link, "wrong_pin", {})
                await self.core.store.call(store.save_link, link)
                raise GuestDenied(403, "wrong PIN" if body.pin else "this link needs its PIN",
                                  "wrong_pin" if body.pin else "pin_needed")
            if self._guest_blocked():
                raise GuestConflict("the robot is needed for an emergency now: please try again later", "emergency")
            link["uses"] += 1
            await self.core.store.call(store.save_link, link)
            call = self._new("guest", "robot", self.guests.remote(link), t, f"guest:{link['id']}",
                             resident_id=link["resident_id"], permissions=dict(link["permissions"]),
                             max_length=call_length(link, t))
            await self.guests.log_use(link, "call", {"call": call.id})
        await self._changed(call, call.transitions[-1])
        if call.auto_accept:
            await self._changed(call, call.accept(self.core.epoch_now(), "auto-accept"))
        return self.view(call)

    def _new(self, kind: str, callee: str, remote: dict[str, Any], t: float, by: str, **kw: Any) -> Call:
        if self.calls and kind != "emergency":
            busy = next(iter(self.calls.values()))
            if by.startswith("guest:"):  # a guest is not told who else calls
                raise GuestConflict("the robot is in another call now: please try again in a few minutes", "busy")
            raise Conflict(f"the robot is in a call already ({busy.kind} with {busy.remote.get('name', '?')}, "
                           f"{busy.state.value}, call {busy.id}): one call at a time; hang that one up first")
        max_length = min(kw.pop("max_length", self.cfg.max_length), self.cfg.max_length)
        call = Call.ring(t, by, id=secrets.token_hex(6), kind=kind, callee=callee, remote=remote,
                         timeouts=self.timeouts, max_length=max_length, **kw)
        self.calls[call.id] = call
        self.stats["calls"] += 1
        return call

    def _call(self, call_id: str) -> Call:
        call = self.calls.get(call_id)
        if call is None and call_id in self.finished:
            raise CallStateError(f"call {call_id} has {self.finished[call_id].state.value}: it is over")
        if call is None:
            raise CallNotFound(call_id)
        return call

    def _link_calls(self, link_id: str, asked: Any) -> list[Call]:
        """The calls of a guest link going on, and the one its page asks about (``listen`` with ``call``: the page
        was away and learns how that call stands, even if it ended meanwhile)."""
        going = [c for c in self.calls.values() if c.remote.get("link") == link_id]
        old = self.finished.get(asked) if isinstance(asked, str) else None
        return going + ([old] if old is not None and old.remote.get("link") == link_id else [])

    def _party(self, call: Call, role: Role, device: str | None) -> str:
        """Which side of ``call`` a request or a session speaks for; 403 if neither."""
        if role is Role.TABLET:
            return "robot"
        remote = call.remote
        if role is Role.OPERATOR and remote["type"] == "staff":
            return "remote"
        if role is Role.GUEST and remote["type"] == "guest":
            link = self.guests.links.get(remote["link"])
            if link is not None and link["device_id"] == device and link.get("revoked_t") is None:
                return "remote"
        if role is Role.OPERATOR:
            return "staff"  # staff may end any call (not answer a guest's)
        raise GuestDenied(403, f"not a party of call {call.id}")

    async def answer(self, call_id: str, accept: bool, role: Role, device: str | None) -> dict[str, Any]:
        call = self._call(call_id)
        party = self._party(call, role, device)
        if party != call.callee:
            raise GuestDenied(403, f"call {call_id} is answered by the {call.callee} side, not the {party} side")
        t = self.core.epoch_now()
        by = _who(role, device)
        await self._changed(call, call.accept(t, by) if accept else call.decline(t, by, "declined"))
        return self.view(call)

    async def hang_up(self, call_id: str, role: Role, device: str | None, reason: str) -> dict[str, Any]:
        call = self._call(call_id)
        self._party(call, role, device)
        await self._changed(call, call.hang_up(self.core.epoch_now(), _who(role, device), reason or "hung up"))
        return self.view(call)

    # ---- signalling (the WebSocket op "call") ---------------------------------------------------------
    async def ws_message(self, session: Any, msg: dict[str, Any]) -> None:
        kind = msg.get("kind")
        try:
            if kind == "listen":
                link = self.guests.of_device(session.device) if session.role is Role.GUEST else None
                if link is None:
                    raise GuestDenied(403, "only a guest's page listens for calls")
                self.lines.listen(link["id"], session)
                await send(session, {"type": "call", "event": "listening", "link": public_guest(link)})
                for call in self._link_calls(link["id"], msg.get("call")):
                    await send(session, {"type": "call", "event": "state", "call": self.view(call)})  # a page back
                return
            call = self._call(str(msg.get("call")))
            party = self._party(call, session.role, session.device)
            if party == "staff":
                raise GuestDenied(403, f"not a party of call {call.id}")
            if session.role is Role.GUEST:
                check_usable(self.guests.links[call.remote["link"]], self.core.epoch_now(), uses=False)
            await self._signal(call, party, session, kind, msg)
        except (InvalidRequest, CallStateError, GuestDenied, Conflict) as err:
            reason = {"reason": err.reason} if isinstance(err, (GuestDenied, GuestConflict)) else {}
            await send(session, {"type": "call", "event": "error", "call": msg.get("call"), "kind": kind,
                                 "message": str(err), **reason})

    async def _signal(self, call: Call, party: str, session: Any, kind: Any, msg: dict[str, Any]) -> None:
        if kind == "join":
            if call.state not in LIVE:
                raise CallStateError(f"call {call.id} is {call.state.value}: join once it is accepted")
            old = self.lines.join(call.id, party, session)
            if old is not None:
                await send(old, {"type": "call", "event": "replaced", "call": call.id})
            polite = party == "robot"
            servers = ice_servers(self.cfg.ice_servers, self.cfg.turn_secret, call.id, self.core.epoch_now(),
                                  self.cfg.turn_ttl)
            await send(session, {"type": "call", "event": "joined", "call": self.view(call), "party": party,
                                 "polite": polite, "ice_servers": servers,
                                 "peer": self.lines.other(call.id, party) is not None})
            peer = self.lines.other(call.id, party)
            if peer is not None:
                await send(peer, {"type": "call", "event": "peer_joined", "call": call.id})
            return
        if self.lines.party_of(call.id, session) != party:
            raise InvalidRequest("kind", f"join call {call.id} first")
        if kind in RELAYED:
            peer = self.lines.other(call.id, party)
            payload = {k: msg[k] for k in ("description", "candidate", "reason") if k in msg}
            if peer is not None:
                self.stats["relayed"] += 1
                await send(peer, {"type": "call", "event": kind, "call": call.id, "from": party, **payload})
            if kind == "bye":
                reason = str(msg.get("reason", "bye"))[:200]
                await self._changed(call, call.hang_up(self.core.epoch_now(), party, reason))
            return
        if kind == "peer":
            state = msg.get("state")
            if not isinstance(state, str):
                raise InvalidRequest("state", "the RTCPeerConnection's connectionState")
            try:
                entry = call.report(party, state, self.core.epoch_now())
            except ValueError as err:
                raise InvalidRequest("state", str(err)) from err
            await self._changed(call, entry)
            return
        if kind == "drive":
            await send(session, {"type": "call", "event": "drive", "call": call.id, **self.drive(call, party, msg)})
            return
        raise InvalidRequest("kind", f"unknown kind {kind!r} (join, offer, answer, ice, bye, peer, drive, listen)")

    def ws_closed(self, session: Any) -> None:
        for call_id, party in self.lines.gone(session):
            call = self.calls.get(call_id)
            if call is not None and call.state is CallState.CONNECTED:
                call.peers[party] = "disconnected"

    # ---- driving ---------------------------------------------------------------------------------
    def drive(self, call: Call, party: str, msg: dict[str, Any]) -> dict[str, Any]:
        """A drive command of the call's remote party, relayed by the kiosk (data channel) or sent by the remote
        itself (the WebSocket fallback). Guests drive slower; one driver holds the lease (staff over guests)."""
        holder = "staff" if call.remote["type"] == "staff" else "guest"
        linear, angular = msg.get("linear"), msg.get("angular")
        if not all(_finite(v) for v in (linear, angular)):
            raise InvalidRequest("linear", "linear [m/s] and angular [rad/s] must be finite numbers")
        if call.state not in (CallState.CONNECTED, CallState.RECONNECTING):
            raise CallStateError(f"call {call.id} is {call.state.value}: drive once it is connected")
        if not call.permissions.get("drive"):
            raise GuestDenied(403, "this call may not drive the robot", "no_drive")
        active = self.core.active_task()
        if holder == "guest" and active is not None and active.params.get("call_id") != call.id:
            self.stats["drive_refused"] += 1
            raise GuestConflict(f"the robot is busy ({active.type}): it cannot be driven now", "robot_busy")
        if holder == "guest" and self.core.teleop_active() and self.lease.lease is None:
            self.stats["drive_refused"] += 1
            raise GuestConflict("staff are driving the robot from the dashboard", "staff_driving")
        granted, taken = self.lease.acquire(call.id, holder, self.core.now())
        if not granted:
            self.stats["drive_refused"] += 1
            raise GuestConflict("staff are driving the robot", "staff_driving")
        if taken is not None:
            self.core.spawn(f"calls.lease_lost.{taken.call_id}", lambda: self._lease_lost(taken.call_id), restart=False)
        if holder == "guest":
            linear = max(-self.cfg.guest_max_linear, min(self.cfg.guest_max_linear, float(linear)))
            angular = max(-self.cfg.guest_max_angular, min(self.cfg.guest_max_angular, float(angular)))
        cmd = self.core.teleop(float(linear), float(angular))
        self.stats["drive"] += 1
        sent = msg.get("sent")
        if isinstance(sent, (int, float)) and not isinstance(sent, bool) and msg.get("via") in ("datachannel", "ws"):
            latency = time.time() * 1000.0 - float(sent)  # [ms] the caller's clock to the daemon's (one host: exact)
            self.drive_log = [*self.drive_log[-999:], (msg["via"], latency)]
        return {"linear": cmd.linear, "angular": cmd.angular, "seq": msg.get("seq"), "estop": self.core.estop_latched()}

    async def _lease_lost(self, call_id: str) -> None:
        await send_all(self.lines.sessions(call_id), {"type": "call", "event": "lease", "call": call_id,
                                                      "message": "staff have taken over driving"})

    async def go(self, link: dict[str, Any], location: str) -> dict[str, Any]:
        call = self._guest_call(link)
        if location not in link["permissions"]["locations"]:
            raise GuestDenied(403, f"this link may not send the robot to {location!r}", "place_not_allowed",
                              location=location)
        active = self.core.active_task()
        if active is not None and active.params.get("call_id") != call.id:
            raise GuestConflict(f"the robot is busy ({active.type}): it cannot go now", "robot_busy")
        task = await self.core.navigate_to(location, GUEST_TASK_PRIORITY)
        task.params["call_id"] = call.id
        self.guest_tasks = {**dict(list(self.guest_tasks.items())[-99:]), call.id: task.id}
        await self.guests.log_use(link, "go", {"call": call.id, "location": location, "task": task.id})
        return task.as_dict()

    async def axis(self, link: dict[str, Any], preset: str) -> dict[str, Any]:
        call = self._guest_call(link)
        if not link["permissions"]["tablet_height"]:
            raise GuestDenied(403, "this link may not move the tablet", "no_tablet")
        target = await self.core.move_axis(preset)
        await self.guests.log_use(link, "axis", {"call": call.id, "preset": preset})
        return {"target": target, "preset": preset}

    async def where(self, link: dict[str, Any]) -> dict[str, Any]:
        """Where the robot is, for the guest's map: only during the guest's connected call."""
        call = self._guest_call(link)
        pose = self.core.pose()
        task = self.core.task(self.guest_tasks.get(call.id, ""))
        going = task.params.get("location") if task is not None and task.state.value in ("queued", "running") else None
        return {"pose": {"x": round(pose.x, 3), "y": round(pose.y, 3), "theta": round(pose.theta, 3)},
                "going_to": going}

    def _guest_call(self, link: dict[str, Any]) -> Call:
        call = next((c for c in self.calls.values() if c.remote.get("link") == link["id"]), None)
        if call is None or call.state not in (CallState.CONNECTED, CallState.RECONNECTING):
            raise GuestConflict("only during a connected call", "not_in_call")
        return call

    # ---- emergencies preempt guests and call staff in ----------------------------------------------
    def _guest_blocked(self) -> bool:
        return any(c.kind == "emergency" for c in self.calls.values())

    async def _follow_emergencies(self) -> None:
        sub = self.core.subscribe("emergencies", 64)
        seen: set[str] = set()
        try:
            while True:
                e = await sub.get()
                if e.get("id") in seen or e.get("state") in ("resolved", "nobody_found", "canceled"):
                    continue
                seen.add(e["id"])
                await self.preempt(e)
        finally:
            sub.close()

    async def preempt(self, emergency: dict[str, Any]) -> None:
        """End guests' calls (they are told why) and call staff in, accepted on the robot's side by itself."""
        t = self.core.epoch_now()
        reason = "the robot is needed for an emergency; the care staff will call you back"
        for call in [c for c in self.calls.values() if c.remote["type"] == "guest"]:
            await send_all(self.lines.sessions(call.id), {"type": "call", "event": "bye", "call": call.id,
                                                          "from": "robot", "reason": reason, "code": "emergency"})
            self.stats["preempted"] += 1
            await self._changed(call, call.hang_up(t, "emergency", reason))
        if "emergency" not in self.cfg.auto_accept or any(c.kind == "emergency" for c in self.calls.values()):
            return
        for call in list(self.calls.values()):  # a staff call gives way too: the emergency call replaces it
            await self._changed(call, call.hang_up(t, "emergency", "replaced by the emergency call"))
        call = self._new("emergency", "remote", {"type": "staff", "name": "care staff"}, t, "emergency",
                         auto_accept=True, resident_id=emergency.get("resident_id"), emergency_id=emergency["id"],
                         permissions={"drive": True, "locations": sorted(self.core.locations()),
                                      "tablet_height": True})
        await self._changed(call, call.transitions[-1])


    async def revoke(self, link_id: str) -> dict[str, Any]:
        """Revoke a guest link: its token gets 401 and its call ends."""
        link, now = await self.guests.revoke(link_id)
        if now:
            for call in [c for c in self.calls.values() if c.remote.get("link") == link_id]:
                await self._changed(call, call.hang_up(self.core.epoch_now(), "staff", "the guest link was revoked"))
        return self.guests.view(link)


def _finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _quantile(ordered: list[float], q: float) -> float:
    return round(ordered[min(len(ordered) - 1, int(q * len(ordered)))], 1)


def _who(role: Role, device: str | None) -> str:
    return role.value if device is None else f"{role.value}:{device}"


def _stored_view(row: dict[str, Any]) -> dict[str, Any]:
    row = {**row, "deadline": None, "lease": False}
    row["transitions"] = [{**e, "at": iso(e["at"])} for e in row["transitions"]]
    return row
