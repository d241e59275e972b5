"""The calls component: the call log, ringing and timeouts, signalling between a call's two parties, the control
lease for driving in a call, and emergencies preempting guests."""

from __future__ import annotations

import asyncio
import logging
import math
import secrets
import time
from typing import Any

import segno

from ..auth import Role
from ..component import Component, Core
from ..config_base import Section
from ..errors import Conflict, InvalidRequest
from ..care.reminders.store import iso
from ..scopes import Scope
from . import store
from .guests import GuestConflict, GuestDenied, check_pin, check_usable, new_link, public_view, visit_window
from .hours import check_hours, local_time
from .machine import FINAL, LIVE, Call, CallState, CallStateError, Timeouts
from .model import MAX_VALID, CallBody, GuestLinkBody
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
        self.links: dict[str, dict[str, Any]] = {}
        self.lines = Lines()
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
        for link in await self.core.store.call(store.load_links):
            self.links[link["id"]] = link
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
                link = self._link_for_call(body.link)
                call = self._new("resident", "remote", self._guest_remote(link), t, f"tablet:{device or '-'}",
                                 resident_id=link["resident_id"], permissions=dict(link["permissions"]),
                                 max_length=self._call_length(link, t))
            elif body.to == "staff":
                call = self._new("resident", "remote", {"type": "staff", "name": "the nurse"}, t,
                                 f"tablet:{device or '-'}", resident_id=body.resident_id,
                                 permissions={"drive": True, "locations": sorted(self.core.locations()),
                                              "tablet_height": True})
            else:
                raise InvalidRequest("to", "whom the resident calls: staff or guest")
        else:
            link = self.guest_link(device)
            zone = (link.get("hours") or {}).get("timezone") or self._zone(link["resident_id"])
            check_usable(link, t, when=lambda x: local_time(x, zone))
            if body.model_fields_set - {"pin", "name"}:
                raise InvalidRequest("kind", "a guest calls the robot: give only the link's pin")
            if not await asyncio.to_thread(check_pin, link, body.pin):  # PBKDF2: off the event loop
                await self._log_use(link, "wrong_pin", {})
                await self.core.store.call(store.save_link, link)
                raise GuestDenied(403, "wrong PIN" if body.pin else "this link needs its PIN",
                                  "wrong_pin" if body.pin else "pin_needed")
            if self._guest_blocked():
                raise GuestConflict("the robot is needed for an emergency now: please try again later", "emergency")
            link["uses"] += 1
            await self.core.store.call(store.save_link, link)
            call = self._new("guest", "robot", self._guest_remote(link), t, f"guest:{link['id']}",
                             resident_id=link["resident_id"], permissions=dict(link["permissions"]),
                             max_length=self._call_length(link, t))
            await self._log_use(link, "call", {"call": call.id})
        await self._changed(call, call.transitions[-1])
        if call.auto_accept:
            await self._changed(call, call.accept(self.core.epoch_now(), "auto-accept"))
        return self.view(call)

    def _guest_remote(self, link: dict[str, Any]) -> dict[str, Any]:
        """A guest as the other side of a call: name, link and the photo of the resident's contact they are."""
        remote = {"type": "guest", "name": link["name"], "link": link["id"]}
        photo = self._contact(link["resident_id"], link.get("contact") or link["name"]).get("photo")
        if photo:
            remote["photo"] = f"/api/v1/residents/{link['resident_id']}/photos/{photo}"
        return remote

    def _contact(self, resident_id: str, name: str) -> dict[str, Any]:
        if not self.core.has_component("residents"):
            return {}
        resident = self.core.component("residents").find(resident_id) or {}
        return next((c for c in resident.get("contacts", ()) if c["name"] == name), {})

    def _call_length(self, link: dict[str, Any], t: float) -> float:
        """A guest's call lasts the link's call length, and not beyond the end of the visiting window."""
        end, _ = visit_window(link, t)
        return max(1.0, min(link["call_length"], end - t)) if end is not None else link["call_length"]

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

    def _party(self, call: Call, role: Role, device: str | None) -> str:
        """Which side of ``call`` a request or a session speaks for; 403 if neither."""
        if role is Role.TABLET:
            return "robot"
        remote = call.remote
        if role is Role.OPERATOR and remote["type"] == "staff":
            return "remote"
        if role is Role.GUEST and remote["type"] == "guest":
            link = self.links.get(remote["link"])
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
                link = self.guest_link(session.device) if session.role is Role.GUEST else None
                if link is None:
                    raise GuestDenied(403, "only a guest's page listens for calls")
                self.lines.listen(link["id"], session)
                await send(session, {"type": "call", "event": "listening", "link": public_guest(link)})
                return
            call = self._call(str(msg.get("call")))
            party = self._party(call, session.role, session.device)
            if party == "staff":
                raise GuestDenied(403, f"not a party of call {call.id}")
            if session.role is Role.GUEST:
                check_usable(self.links[call.remote["link"]], self.core.epoch_now(), uses=False)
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
        await self._log_use(link, "go", {"call": call.id, "location": location, "task": task.id})
        return task.as_dict()

    async def axis(self, link: dict[str, Any], preset: str) -> dict[str, Any]:
        call = self._guest_call(link)
        if not link["permissions"]["tablet_height"]:
            raise GuestDenied(403, "this link may not move the tablet", "no_tablet")
        target = await self.core.move_axis(preset)
        await self._log_use(link, "axis", {"call": call.id, "preset": preset})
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

    # ---- guest links -----------------------------------------------------------------------------
    async def create_link(self, body: GuestLinkBody, base_url: str) -> dict[str, Any]:
        t = self.core.epoch_now()
        if self.core.has_component("residents") and self.core.component("residents").find(body.resident_id) is None:
            raise InvalidRequest("resident_id", f"no resident {body.resident_id!r}")
        known = self.core.locations()
        for name in body.permissions.locations:
            if name not in known:
                raise InvalidRequest("permissions.locations", f"unknown location {name!r}")
        if body.call_length > self.cfg.max_length:
            raise InvalidRequest("call_length", f"at most [calls] max_length = {self.cfg.max_length:g} s")
        if body.hours is None and body.valid_for > MAX_VALID:
            raise InvalidRequest("valid_for", f"at most {MAX_VALID:g} s (24 h) without visiting hours")
        if body.contact is not None and not self._contact(body.resident_id, body.contact):
            raise InvalidRequest("contact", f"{body.resident_id} has no contact {body.contact!r}")
        hours = None if body.hours is None else check_hours(body.hours.model_dump(), self._zone(body.resident_id))
        start = body.start()
        if start is not None and not t - 3600 <= start <= t + 30 * 86400:
            raise InvalidRequest("valid_from", "within the next 30 days")
        open_links = [lk for lk in self.links.values() if lk.get("revoked_t") is None and lk["valid_until"] > t]
        if len(open_links) >= self.cfg.max_guest_links:
            raise Conflict(f"{len(open_links)} guest links are open ([calls] max_guest_links): revoke one first")
        device, token = self.core.tokens.add_device(Role.GUEST, f"guest {body.name}", iso(t))
        fields = {**body.model_dump(), "valid_from": start, "hours": hours}
        link = await asyncio.to_thread(new_link, fields, device.id, t)
        self.links[link["id"]] = link
        await self.core.store.call(store.save_link, link)
        await self._log_use(link, "created", {})
        url = f"{base_url.rstrip('/')}/call/#token={token}"
        qr = segno.make(url, error="m").svg_data_uri(scale=5, border=2, dark="#000", light="#fff",
                                                     title=f"Call link for {body.name}")
        return {**self.link_view(link), "token": token, "url": url, "qr_svg": qr}

    def _zone(self, resident_id: str) -> str:
        """The resident's IANA zone, in which their visiting hours run."""
        resident = self.core.component("residents").find(resident_id) if self.core.has_component("residents") else None
        return (resident or {}).get("timezone", "Europe/Berlin")

    def link_view(self, link: dict[str, Any]) -> dict[str, Any]:
        view = public_view(link)
        t = self.core.epoch_now()
        return {**view, "valid_from": iso(link["valid_from"]), "valid_until": iso(link["valid_until"]),
                "created": iso(link["created_t"]), "revoked": iso(link.get("revoked_t")),
                "active": link.get("revoked_t") is None and link["valid_from"] <= t < link["valid_until"],
                "online": self.lines.online(link["id"]), **visit_view(link, t)}

    def guest_view(self, link: dict[str, Any]) -> dict[str, Any]:
        """A guest's own link, with the allowed locations' poses [m, rad] for the map."""
        known = self.core.locations()
        places = {n: {"x": known[n].x, "y": known[n].y, "theta": known[n].theta}
                  for n in link["permissions"]["locations"] if n in known}
        return {**public_guest(link), **visit_view(link, self.core.epoch_now()), "locations": places}

    def all_links(self, resident_id: str | None) -> list[dict[str, Any]]:
        return [self.link_view(lk) for lk in self.links.values() if resident_id in (None, lk["resident_id"])]

    async def revoke(self, link_id: str) -> dict[str, Any]:
        link = self.links.get(link_id)
        if link is None:
            raise InvalidRequest("link", f"no guest link {link_id!r}")
        if link.get("revoked_t") is None:
            link["revoked_t"] = self.core.epoch_now()
            self.core.tokens.revoke_device(link["device_id"])
            await self.core.store.call(store.save_link, link)
            await self._log_use(link, "revoked", {})
            for call in [c for c in self.calls.values() if c.remote.get("link") == link_id]:
                await self._changed(call, call.hang_up(self.core.epoch_now(), "staff", "the guest link was revoked"))
        return self.link_view(link)

    async def uses(self, link_id: str) -> list[dict[str, Any]]:
        if link_id not in self.links:
            raise InvalidRequest("link", f"no guest link {link_id!r}")
        return [{**u, "t": iso(u["t"])} for u in await self.core.store.call(store.uses_of, link_id)]

    def guest_link(self, device: str | None) -> dict[str, Any]:
        """The link a guest token belongs to, usable now (GuestDenied 401/403 otherwise)."""
        link = next((lk for lk in self.links.values() if lk["device_id"] == device), None)
        if link is None:
            raise GuestDenied(401, "unknown guest link", "unknown")
        check_usable(link, self.core.epoch_now(), uses=False)
        return link

    def _link_for_call(self, link_id: str | None) -> dict[str, Any]:
        link = self.links.get(link_id or "")
        if link is None:
            raise InvalidRequest("link", f"no guest link {link_id!r}")
        t = self.core.epoch_now()
        try:
            check_usable(link, t, uses=False)
            if t < link["valid_from"] or visit_window(link, t)[0] is None:
                raise GuestDenied(403, f"{link['name']}'s visiting hours are not now")
        except GuestDenied as err:
            raise InvalidRequest("link", str(err)) from err
        if not self.lines.online(link["id"]):
            raise Conflict(f"{link['name']} does not have the call page open now")
        return link

    async def _log_use(self, link: dict[str, Any], event: str, detail: dict[str, Any]) -> None:
        await self.core.store.call(store.log_use, link["id"], self.core.epoch_now(), event, detail)

    def contacts(self, resident_id: str | None) -> list[dict[str, Any]]:
        """Whom the resident can call from the tablet: the nurse, and their guests whose call page is open."""
        out: list[dict[str, Any]] = [{"to": "staff", "name": "the nurse"}]
        t = self.core.epoch_now()
        for lk in self.links.values():
            usable = lk.get("revoked_t") is None and lk["valid_from"] <= t and visit_window(lk, t)[0] is not None
            if usable and self.lines.online(lk["id"]) and resident_id in (None, lk["resident_id"]):
                out.append({"to": "guest", "link": lk["id"], "name": lk["name"], **self._guest_remote(lk)})
        return out


def public_guest(link: dict[str, Any]) -> dict[str, Any]:
    """What a guest's own page is told of its link."""
    return {"id": link["id"], "name": link["name"], "valid_until": iso(link["valid_until"]),
            "call_length": link["call_length"], "pin": link["pin_hash"] is not None,
            "permissions": link["permissions"], "notes": link["notes"]}


def visit_view(link: dict[str, Any], t: float) -> dict[str, Any]:
    """The visiting hours as the pages show them: open now and until when, or when the next window opens."""
    end, nxt = visit_window(link, t)
    hours = link.get("hours")
    return {"hours": None if hours is None else {k: hours[k] for k in ("start", "rrule", "duration", "timezone")},
            "open_now": end is not None and t >= link["valid_from"], "open_until": iso(end), "next_open": iso(nxt)}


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
