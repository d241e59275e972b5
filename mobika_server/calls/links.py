"""Guest links: made by staff for a resident's visitors, listed, revoked, their uses logged, and whom the tablet can
call; the calls component asks them which link a guest's token or a resident's call belongs to."""

from __future__ import annotations

import asyncio
from typing import Any


from ..auth import Role
from ..component import Core
from ..config_base import Section
from ..errors import Conflict, InvalidRequest
from ..care.reminders.store import iso
from . import store
from .guests import GuestDenied, check_usable, new_link, public_view, visit_window
from .hours import check_hours
from .model import MAX_VALID, GuestLinkBody
from .signalling import Lines


class GuestLinks:
    """The guest links by id, kept in memory and in the store."""

    def __init__(self, core: Core, cfg: Section, lines: Lines) -> None:
        self.core, self.cfg, self.lines = core, cfg, lines
        self.links: dict[str, dict[str, Any]] = {}

    async def load(self) -> None:
        for link in await self.core.store.call(store.load_links):
            self.links[link["id"]] = link

    async def create(self, body: GuestLinkBody, base_url: str) -> dict[str, Any]:
        """A new link with its token (shown this once), the call page's URL and its QR code."""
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
        if body.contact is not None and not self.contact(body.resident_id, body.contact):
            raise InvalidRequest("contact", f"{body.resident_id} has no contact {body.contact!r}")
        hours = None if body.hours is None else check_hours(body.hours.model_dump(), self.zone(body.resident_id))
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
        await self.log_use(link, "created", {})
        url = f"{base_url.rstrip('/')}/call/#token={token}"
        import segno  # loaded with the first guest link, not at start

        qr = segno.make(url, error="m").svg_data_uri(scale=5, border=2, dark="#000", light="#fff",
                                                     title=f"Call link for {body.name}")
        return {**self.view(link), "token": token, "url": url, "qr_svg": qr}

    def zone(self, resident_id: str) -> str:
        """The resident's IANA zone, in which their visiting hours run."""
        resident = self.core.component("residents").find(resident_id) if self.core.has_component("residents") else None
        return (resident or {}).get("timezone", "Europe/Berlin")

    def contact(self, resident_id: str, name: str) -> dict[str, Any]:
        """The resident's contact called ``name`` ({} if none)."""
        if not self.core.has_component("residents"):
            return {}
        resident = self.core.component("residents").find(resident_id) or {}
        return next((c for c in resident.get("contacts", ()) if c["name"] == name), {})

    def remote(self, link: dict[str, Any]) -> dict[str, Any]:
        """A guest as the other side of a call: name, link and the photo of the resident's contact they are."""
        remote = {"type": "guest", "name": link["name"], "link": link["id"]}
        photo = self.contact(link["resident_id"], link.get("contact") or link["name"]).get("photo")
        if photo:
            remote["photo"] = f"/api/v1/residents/{link['resident_id']}/photos/{photo}"
        return remote

    def view(self, link: dict[str, Any]) -> dict[str, Any]:
        """A link as staff see it: without PIN and token, whether it is usable now and its guest online."""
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

    def all(self, resident_id: str | None) -> list[dict[str, Any]]:
        return [self.view(lk) for lk in self.links.values() if resident_id in (None, lk["resident_id"])]

    async def revoke(self, link_id: str) -> tuple[dict[str, Any], bool]:
        """Revoke a link and its token; returns the link and whether it was revoked just now."""
        link = self.get(link_id)
        if link.get("revoked_t") is not None:
            return link, False
        link["revoked_t"] = self.core.epoch_now()
        self.core.tokens.revoke_device(link["device_id"])
        await self.core.store.call(store.save_link, link)
        await self.log_use(link, "revoked", {})
        return link, True

    def get(self, link_id: str | None) -> dict[str, Any]:
        link = self.links.get(link_id or "")
        if link is None:
            raise InvalidRequest("link", f"no guest link {link_id!r}")
        return link

    async def uses(self, link_id: str) -> list[dict[str, Any]]:
        self.get(link_id)
        return [{**u, "t": iso(u["t"])} for u in await self.core.store.call(store.uses_of, link_id)]

    def of_device(self, device: str | None) -> dict[str, Any]:
        """The link a guest token belongs to, usable now (GuestDenied 401/403 otherwise)."""
        link = next((lk for lk in self.links.values() if lk["device_id"] == device), None)
        if link is None:
            raise GuestDenied(401, "unknown guest link", "unknown")
        check_usable(link, self.core.epoch_now(), uses=False)
        return link

    def to_call(self, link_id: str | None) -> dict[str, Any]:
        """The link the tablet calls a guest on: usable, in its visiting hours, and its call page open now."""
        link = self.get(link_id)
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

    async def log_use(self, link: dict[str, Any], event: str, detail: dict[str, Any]) -> None:
        await self.core.store.call(store.log_use, link["id"], self.core.epoch_now(), event, detail)

    def contacts(self, resident_id: str | None) -> list[dict[str, Any]]:
        """Whom the resident can call from the tablet: the nurse, and their guests whose call page is open."""
        out: list[dict[str, Any]] = [{"to": "staff", "name": "the nurse"}]
        t = self.core.epoch_now()
        for lk in self.links.values():
            usable = lk.get("revoked_t") is None and lk["valid_from"] <= t and visit_window(lk, t)[0] is not None
            if usable and self.lines.online(lk["id"]) and resident_id in (None, lk["resident_id"]):
                out.append({"to": "guest", "link": lk["id"], "name": lk["name"], **self.remote(lk)})
        return out


def call_length(link: dict[str, Any], t: float) -> float:
    """A guest's call lasts the link's call length, and not beyond the end of the visiting window."""
    end, _ = visit_window(link, t)
    return max(1.0, min(link["call_length"], end - t)) if end is not None else link["call_length"]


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
