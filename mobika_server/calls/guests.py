"""Guest links (pure): the validity window, uses, the PIN with a bounded number of tries, what a guest may do."""

from __future__ import annotations

import hashlib
import hmac
import secrets
from typing import Any

from ..care.reminders.store import iso
from ..errors import Conflict, MobikaError
from .hours import window

PIN_TRIES = 5


class GuestDenied(MobikaError):
    """A guest link that cannot be used now: ``status`` 401 (revoked, unknown) or 403 (outside its window,
    used up, wrong PIN, not permitted). ``message`` is the engineers' line; ``code`` and ``params`` are the stable
    reason the guest's page words in its own language (the API's ``error.reason``)."""

    def __init__(self, status: int, message: str, code: str = "not_allowed", **params: Any) -> None:
        super().__init__(message)
        self.status = status
        self.reason = {"code": code, "params": params}


class GuestConflict(Conflict):
    """A guest's request the robot cannot carry out now (409), with a stable reason ``code`` and ``params``."""

    def __init__(self, message: str, code: str, **params: Any) -> None:
        super().__init__(message)
        self.status = 409
        self.reason = {"code": code, "params": params}


def hash_pin(pin: str, salt: str) -> str:
    return hashlib.pbkdf2_hmac("sha256", pin.encode(), bytes.fromhex(salt), 100_000).hex()


def new_link(body: dict[str, Any], device_id: str, t: float) -> dict[str, Any]:
    """The stored form of a link made from a validated body at UNIX time ``t``."""
    salt = secrets.token_hex(16)
    start = body["valid_from"] if body.get("valid_from") is not None else t
    return {
        "id": secrets.token_hex(6), "device_id": device_id, "created_t": t, "revoked_t": None, "uses": 0,
        "resident_id": body["resident_id"], "name": body["name"], "valid_from": start,
        "valid_until": start + body["valid_for"], "call_length": body["call_length"],
        "single_use": body["single_use"], "notes": body.get("notes", ""),
        "permissions": body["permissions"], "pin_salt": salt, "hours": body.get("hours"),
        "contact": body.get("contact"),
        "pin_hash": None if not body.get("pin") else hash_pin(body["pin"], salt), "pin_failures": 0,
    }


def visit_window(link: dict[str, Any], t: float) -> tuple[float | None, float | None]:
    """(end of the visiting window open at ``t``, None), or (None, the next window's start, None if none is left
    before the link expires); a link without visiting hours is open until it expires."""
    start, until = link["valid_from"], link["valid_until"]
    if t >= until:
        return None, None
    hours = link.get("hours")
    if hours is None:
        return (until, None) if t >= start else (None, start)
    if t < start:
        end, nxt = window(hours, start)
        end, nxt = None, (start if end is not None else nxt)
    else:
        end, nxt = window(hours, t)
    if nxt is not None and nxt >= until:
        nxt = None
    return (None if end is None else min(end, until)), nxt


def check_usable(link: dict[str, Any], t: float, uses: bool = True, when: Any = None) -> None:
    """GuestDenied unless the link may be used at ``t`` (``uses``: to start a call, so a spent one-call link is
    refused, the window and visiting hours are kept; its call, once started, goes on; a guest's page may load
    before its window to say when it opens). ``when`` formats an instant."""
    if link.get("revoked_t") is not None:
        raise GuestDenied(401, "this guest link was revoked", "revoked")
    if uses and t < link["valid_from"]:
        raise GuestDenied(403, f"this guest link is not valid yet: it opens at {(when or str)(link['valid_from'])}",
                          "not_yet", opens=iso(link["valid_from"]))
    if t >= link["valid_until"]:
        raise GuestDenied(403, "this guest link has expired", "expired")
    if uses and link["single_use"] and link["uses"] >= 1:
        raise GuestDenied(403, "this guest link was for one call and has been used", "used")
    if link["pin_failures"] >= PIN_TRIES:
        raise GuestDenied(403, f"the PIN was wrong {PIN_TRIES} times: ask the care home for a new link", "pin_locked",
                          tries=PIN_TRIES)
    if uses and link.get("hours") is not None:
        end, nxt = visit_window(link, t)
        if end is None:
            at = f": the next visit opens at {(when or str)(nxt)}" if nxt is not None else ": no visit is left"
            raise GuestDenied(403, f"outside the visiting hours{at}", "outside_hours", next=iso(nxt))


def check_pin(link: dict[str, Any], pin: str | None) -> bool:
    """Whether ``pin`` opens the link (always, for a link without a PIN); counts a wrong one."""
    if link["pin_hash"] is None:
        return True
    if pin is not None and hmac.compare_digest(hash_pin(pin, link["pin_salt"]), link["pin_hash"]):
        link["pin_failures"] = 0
        return True
    link["pin_failures"] += 1
    return False


def public_view(link: dict[str, Any]) -> dict[str, Any]:
    """What staff see of a link (never the PIN's hash)."""
    hidden = ("pin_hash", "pin_salt")
    return {**{k: v for k, v in link.items() if k not in hidden}, "pin": link["pin_hash"] is not None}
