"""The tablet component: pairing codes → tablet tokens, the kiosks' presence, the home context, the activation log."""

from __future__ import annotations

import logging
import math
from typing import Any, ClassVar


from ...auth import Role
from ...component import Component, Core
from ...config_base import Section
from ...errors import Conflict, InvalidRequest, MobikaError
from ...store.db import utc_now
from ..reminders.store import iso
from .model import ActivityBody
from .online import KioskPresence
from .pairing import BadCode, PairingCodes, RateLimited, SlidingWindow
from .presence import Presence
from .router import router
from .store import MIGRATIONS, insert_activity, query_activities

log = logging.getLogger(__name__)
REDEEM_PATH = "/api/v1/pairing/redeem"
LANGUAGES = ("de", "en")
ON_MY_WAY = ("reminder", "approach", "emergency")  # task types that drive to a person
INTERRUPTED_NOTICE = 900.0  # [s] after a restart that interrupted a task, the home screen says so this long


class TabletComponent(KioskPresence, Component):
    """Pairs kiosks (single-use six-digit codes, QR codes), knows which are online, tells the kiosk's home screen
    what to show, logs games."""

    name = "tablet"
    routers = (router,)
    migrations = MIGRATIONS
    public_paths: ClassVar = (REDEEM_PATH,)

    def __init__(self, core: Core, cfg: Section) -> None:
        super().__init__(core, cfg)
        self.codes = PairingCodes(cfg.code_ttl, cfg.max_codes)
        self.limits = SlidingWindow(cfg.redeem_per_client, cfg.redeem_total, cfg.rate_window)
        self._last_shown: tuple[str, float] | None = None  # (resident id, robot monotonic time [s])
        self._interrupted_until = -math.inf  # [s] robot time
        self.stats = {"codes": 0, "paired": 0, "refused": 0, "limited": 0, "activities": 0}
        self.presence = Presence(core.cfg.websocket.stale_after, core.host_now())  # host time
        self._alerted = None

    @classmethod
    def section(cls, cfg: Any) -> Section | None:
        sec = getattr(cfg, cls.name, None)
        return sec if sec is not None and sec.enabled else None

    async def start(self) -> None:
        if self.core.start_report().get("interrupted_tasks"):
            self._interrupted_until = self.core.now() + INTERRUPTED_NOTICE
        if self.core.has_component("reminders"):
            self.core.spawn("tablet.reminders", self._follow_reminders)
        if self.cfg.require_kiosk:
            self.core.spawn("tablet.presence", self._watch_presence)

    async def _follow_reminders(self) -> None:
        """A reminder shown means the robot stands at that resident: remember whom, for the home screen."""
        sub = self.core.subscribe("reminders", 64)
        try:
            while True:
                event = await sub.get()
                if event.get("event") == "show" and event.get("resident"):
                    self._last_shown = (event["resident"]["id"], self.core.now())
        finally:
            sub.close()

    def diagnostics(self) -> dict[str, Any]:
        return {
            **self.stats, "open_codes": self.codes.open_count(self.core.now()), "tablets": len(self.tablets()),
            "online": self.presence.online(self.core.host_now()), "offline_for": round(self.offline_for(), 1),
        }

    # ---- pairing ---------------------------------------------------------------------------------
    def create_code(self, label: str, base_url: str) -> dict[str, Any]:
        """A pairing code and the QR code of the kiosk URL that carries it (SVG, as a data: URI)."""
        t = self.core.now()
        entry = self.codes.issue(label, t)
        self.stats["codes"] += 1
        base = (self.cfg.kiosk_url or base_url).rstrip("/")
        url = f"{base}/tablet/#pair={entry.code}"
        import segno  # loaded with the first pairing code, not at start

        qr = segno.make(url, error="m")
        return {
            "code": entry.code,
            "label": label,
            "url": url,
            "expires_in": round(entry.expires - t, 3),
            "expires_at": iso(self.core.epoch_now() + entry.expires - t),
            "qr_svg": qr.svg_data_uri(scale=6, border=2, dark="#000", light="#fff", title=f"Pair a tablet: {url}"),
        }

    def redeem(self, code: str, client: str) -> dict[str, Any]:
        """A new tablet token for a valid code (the code is spent); rate-limited per client address and in total."""
        t = self.core.now()
        wait = self.limits.allow(client, t)
        if wait > 0:
            self.stats["limited"] += 1
            raise RateLimited(f"too many pairing attempts: try again in {math.ceil(wait)} s", wait)
        if not (len(code) == 6 and code.isascii() and code.isdigit()):
            raise InvalidRequest("code", "six digits, as the dashboard shows them")
        tokens = self.core.tokens
        if sum(d.role is Role.TABLET for d in tokens.devices()) >= self.cfg.max_tablets:  # before the code is spent
            raise Conflict(f"{self.cfg.max_tablets} tablets are paired ([tablet] max_tablets): revoke one first")
        entry = self.codes.redeem(code, t)
        if entry is None:
            self.stats["refused"] += 1
            raise BadCode("no such pairing code: it is wrong, used or expired (make a new one on the dashboard)")
        device, token = tokens.add_device(Role.TABLET, entry.label, utc_now())
        self.stats["paired"] += 1
        log.info("tablet %s (%s) paired from %s", device.id, device.label, client)
        return {"token": token, "role": Role.TABLET.value, "device": device.view()}

    def tablets(self) -> list[dict[str, Any]]:
        """Paired tablets, each with online (connected and heartbeating) and last_seen."""
        return [{**d.view(), **self.kiosk_view(d.id)} for d in self.core.tokens.devices() if d.role is Role.TABLET]

    def revoke(self, device_id: str) -> dict[str, Any] | None:
        device = self.core.tokens.revoke_device(device_id)
        if device is not None:
            self.presence.forget(device_id, self.core.host_now())
        return None if device is None else device.view()

    # ---- the home screen -------------------------------------------------------------------------
    def resident_here(self) -> dict[str, Any] | None:
        """The resident the robot is with: the nearest one tracked within ``near_distance``, else the last one a
        reminder was shown to within ``shown_memory``."""
        if not self.core.has_component("residents"):
            return None
        residents = self.core.component("residents")
        pose = self.core.pose()
        best, best_d = None, self.cfg.near_distance
        for r in residents.all():
            seen = self.core.person(r["person_id"]) if r.get("person_id") else None
            if seen is not None:
                d = math.hypot(seen["x"] - pose.x, seen["y"] - pose.y)
                if d <= best_d:
                    best, best_d = r, d
        if best is None and self._last_shown is not None:
            rid, at = self._last_shown
            if self.core.now() - at <= self.cfg.shown_memory:
                best = residents.find(rid)
        return best

    async def home(self) -> dict[str, Any]:
        resident = self.resident_here()
        language = self.cfg.language
        if resident is not None and resident["language"].split("-")[0] in LANGUAGES:
            language = resident["language"].split("-")[0]
        status = self.core.status()
        battery = status.get("battery")
        known = self.core.locations()
        destinations = [d for d in self.cfg.destinations if d in known]
        return {
            "time": iso(self.core.epoch_now()),
            "language": language,
            "resident": None if resident is None else {
                "id": resident["id"], "name": resident["name"], "language": resident["language"],
                "form_of_address": resident.get("form_of_address", ""),
                "timezone": resident["timezone"],
            },
            "next_appointment": await self._next_appointment(resident),
            "battery": None if battery is None else {
                "percent": round(100 * battery["percentage"]), "charging": battery["charging"], "low": battery["low"],
            },
            "doing": await self._doing(status),
            "destinations": destinations,
            "place_labels": {n: labels for n, labels in self.core.location_labels().items() if n in known},
            "services": {
                "help": self.core.has_component("emergencies"),
                "call": self.core.has_component("calls"),
                "take_me": bool(destinations) and not status.get("estop"),
                "care_services": self.core.has_component("services"),  # guide, transport, drinks round prompts
                "activities": True,
            },
            "apps": self.core.component("apps").kiosk_pages() if self.core.has_component("apps") else [],
        }

    async def _next_appointment(self, resident: dict[str, Any] | None) -> dict[str, Any] | None:
        if resident is None or not self.core.has_component("reminders"):
            return None
        now = self.core.epoch_now()
        occs = await self.core.component("reminders").occurrences(now, now + 86400.0, resident["id"], None)
        upcoming = sorted(
            (o for o in occs if o["kind"] == "appointment" and o["state"] in ("scheduled", "snoozed")),
            key=lambda o: o["due"],
        )
        return None if not upcoming else {"title": upcoming[0]["title"], "due": upcoming[0]["due"]}

    async def _doing(self, status: dict[str, Any]) -> dict[str, Any]:
        """What the robot is doing, for a plain sentence on the home screen."""
        task = status.get("task")
        battery = status.get("battery") or {}
        if status.get("estop"):
            return {"state": "stopped"}
        if task is not None or self.core.now() > self._interrupted_until:
            self._interrupted_until = -math.inf  # said until the next task runs, at most INTERRUPTED_NOTICE
        elif not battery.get("charging"):
            return {"state": "interrupted"}
        if task is None:
            return {"state": "charging" if battery.get("charging") else "idle"}
        if task["progress"].get("phase") in ("wait", "stay"):  # at the resident (a reminder, an emergency)
            return {"state": "idle"}
        if task["type"] in ON_MY_WAY:
            return {"state": "on_my_way", "to": await self._whom(task)}
        if task["type"] in ("navigate", "guide"):  # a guide says where it leads the resident
            full = self.core.task(task["id"])
            to = None if full is None else full.params.get("location") or full.params.get("to")
            return {"state": "driving", "to": to}
        return {"state": "busy"}

    async def _whom(self, task: dict[str, Any]) -> str | None:
        full = self.core.task(task["id"])
        if full is None or not self.core.has_component("residents"):
            return None
        residents = self.core.component("residents")
        rid = full.params.get("resident_id")
        lookups = (("occurrence_id", "reminders", "occurrence"), ("emergency_id", "emergencies", "get"))
        for param, service, method in lookups:  # a reminder's or an emergency's resident
            if rid is None and full.params.get(param) is not None and self.core.has_component(service):
                try:
                    rid = (await getattr(self.core.component(service), method)(full.params[param]))["resident_id"]
                except MobikaError:
                    rid = None
        if rid is None and full.params.get("person_id"):
            rid = next((r["id"] for r in residents.all() if r.get("person_id") == full.params["person_id"]), None)
        found = residents.find(rid) if rid else None
        return None if found is None else found["name"]

    # ---- the activation log ----------------------------------------------------------------------
    async def record_activity(self, body: ActivityBody, device: str) -> dict[str, Any]:
        resident_id = body.resident_id
        if resident_id is None:
            here = self.resident_here()
            resident_id = None if here is None else here["id"]
        elif not self.core.has_component("residents") or self.core.component("residents").find(resident_id) is None:
            raise InvalidRequest("resident_id", f"no resident {resident_id!r}")
        now = self.core.epoch_now()
        row = {
            "resident_id": resident_id, "activity": body.activity, "started": now - body.duration,
            "duration": body.duration, "score": body.score, "max_score": body.max_score, "level": body.level,
            "detail": body.detail(), "device": device, "created": now,
        }
        row["id"] = await self.core.store.call(insert_activity, row)
        self.stats["activities"] += 1
        return _view(row)

    async def activities(self, resident_id: str | None, since: float | None) -> list[dict[str, Any]]:
        rows = await self.core.store.call(query_activities, resident_id, since, self.cfg.activity_limit)
        return [_view(r) for r in rows]


def _view(row: dict[str, Any]) -> dict[str, Any]:
    return {**row, "started": iso(row["started"]), "created": iso(row["created"]), "duration": round(row["duration"], 1)}
