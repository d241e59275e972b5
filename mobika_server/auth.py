"""Roles and bearer tokens: tokens are kept as SHA-256 hashes; browsers get one-shot WebSocket tickets; staff
sessions (mobika_server/staff.py) are asked after the role and device tokens."""

from __future__ import annotations

import hashlib
import hmac
import json
import secrets
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any
from enum import StrEnum
from pathlib import Path

from .errors import ConfigError, StoreError
from .store.files import private_dir, write_private


class Role(StrEnum):
    OPERATOR = "operator"
    TABLET = "tablet"
    DETECTOR = "detector"
    APP = "app"
    SENSOR = "sensor"  # stationary sensors (fall mats, bed-exit, door, wearables): may only report emergencies
    GUEST = "guest"  # a guest link's token (telepresence): only its own calls; never a role token of its own


ROLE_TOKENS = tuple(r for r in Role if r is not Role.GUEST)  # the roles with a token in the file or environment


ENV_PREFIX = "MOBIKA_TOKEN_"


def hash_token(token: str) -> str:
    """The stored form of a token (tokens are 256-bit random, so a plain SHA-256 suffices)."""
    return "sha256:" + hashlib.sha256(token.encode("utf-8")).hexdigest()


@dataclass
class Ticket:
    role: Role
    expires: float
    device: str | None = None  # the paired device whose token asked for it (presence: which kiosk is online)
    app: str | None = None  # the registered app whose token asked for it (its scopes hold on the stream)


@dataclass(frozen=True)
class Device:
    """A token added at runtime (a paired tablet): kept in the token file with an id to revoke it by."""

    id: str
    role: Role
    hash: str
    label: str
    created: str

    def entry(self) -> dict[str, str]:
        return {"role": self.role.value, "hash": self.hash, "id": self.id, "label": self.label, "created": self.created}

    def view(self) -> dict[str, str]:
        return {"id": self.id, "role": self.role.value, "label": self.label, "created": self.created}


class TokenStore:
    """Maps token hashes to roles; issues and redeems short-lived one-shot tickets; adds and revokes devices."""

    def __init__(
        self,
        hashes: Mapping[str, Role],
        ticket_ttl: float = 30.0,
        path: Path | None = None,
        devices: Mapping[str, Device] | None = None,
        base: Mapping[str, Role] | None = None,
    ) -> None:
        self._roles = dict(hashes)
        self.ticket_ttl = ticket_ttl
        self._tickets: dict[str, Ticket] = {}
        self.path = path  # the token file devices are written to (None: devices live until the process ends)
        self._devices = dict(devices or {})
        self._base = dict(base or {})  # the file's own role tokens, written back unchanged beside the devices
        self.sessions: Any = None  # staff.Sessions once the runtime has opened the user store: logged-in staff
        self.apps: Any = None  # apps.registry.AppFile once the apps component runs: registered apps' tokens
        for device in self._devices.values():
            self._roles[device.hash] = device.role

    def add_device(self, role: Role, label: str, created: str) -> tuple[Device, str]:
        """A new random token for ``role``, stored hashed (and in the token file); returns it in plain once."""
        token = secrets.token_urlsafe(32)
        device = Device(secrets.token_hex(6), role, hash_token(token), label, created)
        devices = {**self._devices, device.id: device}
        self._persist(devices)
        self._devices = devices
        self._roles[device.hash] = role
        return device, token

    def revoke_device(self, device_id: str) -> Device | None:
        """Forget a device's token (its requests get 401 from now on); None if there is no such device."""
        device = self._devices.get(device_id)
        if device is None:
            return None
        devices = {k: v for k, v in self._devices.items() if k != device_id}
        self._persist(devices)
        self._devices = devices
        self._roles.pop(device.hash, None)
        return device

    def devices(self) -> list[Device]:
        return sorted(self._devices.values(), key=lambda d: d.created)

    def _persist(self, devices: Mapping[str, Device]) -> None:
        if self.path is None:
            return
        entries = [{"role": r.value, "hash": h} for h, r in self._base.items()] + [d.entry() for d in devices.values()]
        try:
            private_dir(self.path.parent)
            write_private(self.path, json.dumps({"version": 1, "tokens": entries}, indent=2) + "\n")
        except OSError as err:
            raise StoreError(f"{self.path}: cannot write the token file ({err.strerror or err})") from err

    def role_of(self, token: str) -> Role | None:
        digest = hash_token(token)
        for known, role in self._roles.items():
            if hmac.compare_digest(known, digest):
                return role
        if self.app_of(token) is not None:
            return Role.APP
        session = None if self.sessions is None else self.sessions.get(token)
        return None if session is None else session.role

    def app_of(self, token: str) -> Any:
        """The registered app (``apps.registry.App``) holding ``token``, or None (revoked apps hold none)."""
        return None if self.apps is None else self.apps.find(hash_token(token))

    def app_of_id(self, app_id: str) -> Any:
        """The registered app ``app_id`` while it is not revoked, else None."""
        return None if self.apps is None else self.apps.by_id(app_id)

    def staff_of(self, token: str) -> Any:
        """The staff session (username, name, role) of ``token``, or None for a role or device token."""
        return None if self.sessions is None else self.sessions.get(token)

    def device_of(self, token: str) -> str | None:
        """The id of the paired device holding ``token``, or None for a role token (or an unknown one)."""
        digest = hash_token(token)
        return next((d.id for d in self._devices.values() if hmac.compare_digest(d.hash, digest)), None)

    def roles_configured(self) -> set[Role]:
        return set(self._roles.values())

    def issue_ticket(
        self, role: Role, now: float | None = None, device: str | None = None, app: str | None = None
    ) -> str:
        now = time.monotonic() if now is None else now
        self._tickets = {k: v for k, v in self._tickets.items() if v.expires > now}
        ticket = secrets.token_urlsafe(24)
        self._tickets[hash_token(ticket)] = Ticket(role, now + self.ticket_ttl, device, app)
        return ticket

    def redeem_ticket(self, ticket: str, now: float | None = None) -> Role | None:
        """The ticket's role if it is valid; a ticket works once."""
        entry = self.redeem_ticket_entry(ticket, now)
        return None if entry is None else entry.role

    def redeem_ticket_entry(self, ticket: str, now: float | None = None) -> Ticket | None:
        """The ticket (role, device) if it is valid; a ticket works once."""
        now = time.monotonic() if now is None else now
        entry = self._tickets.pop(hash_token(ticket), None)
        if entry is None or entry.expires < now:
            return None
        return entry


def _read_token_file(path: Path) -> tuple[dict[str, Role], dict[str, Device]]:
    """The file's role tokens (hash -> role) and its devices (entries with an id) by id."""
    try:
        raw = json.loads(path.read_text(encoding="utf-8"))
        entries = raw["tokens"]
        base = {str(e["hash"]): Role(e["role"]) for e in entries if "id" not in e}
        devices = {
            str(e["id"]): Device(str(e["id"]), Role(e["role"]), str(e["hash"]), str(e["label"]), str(e["created"]))
            for e in entries if "id" in e
        }
        return base, devices
    except FileNotFoundError:
        return {}, {}
    except OSError as err:
        raise ConfigError(f"{path}: cannot read the token file ({err.strerror or err})") from err
    except (ValueError, KeyError, TypeError) as err:
        raise ConfigError(f"{path}: not a valid token file: {err}") from err


def _write_token_files(token_path: Path, plain: dict[Role, str]) -> Path:
    """The hashes to ``token_path`` and the plain tokens to credentials.txt beside it, both 0600."""
    creds = token_path.parent / "credentials.txt"
    doc = {"version": 1, "tokens": [{"role": r.value, "hash": hash_token(t)} for r, t in plain.items()]}
    lines = ["# mobika-server tokens generated on first run; keep this file private."]
    lines += [f"{role.value}={token}" for role, token in plain.items()]
    try:
        private_dir(token_path.parent)
        write_private(token_path, json.dumps(doc, indent=2) + "\n")
        write_private(creds, "\n".join(lines) + "\n")
    except OSError as err:
        raise ConfigError(f"{token_path}: cannot write the token files ({err.strerror or err})") from err
    return creds


def load_tokens(
    token_path: Path, generate: bool, environ: Mapping[str, str], ticket_ttl: float = 30.0
) -> tuple[TokenStore, dict[Role, str]]:
    """Build the token store: the token file (created when ``generate`` and absent), then environment overrides.

    Returns the store and any plain tokens generated just now (to be shown to the user once). Devices (tokens
    added at runtime, e.g. paired tablets) stay valid beside an environment override of their role.
    """
    hashes, devices = _read_token_file(token_path)
    file_base = dict(hashes)
    generated: dict[Role, str] = {}
    from_env = {role for role in ROLE_TOKENS if ENV_PREFIX + role.value.upper() in environ}
    if not hashes and generate and from_env != set(ROLE_TOKENS):
        generated = {role: secrets.token_urlsafe(32) for role in ROLE_TOKENS if role not in from_env}
        _write_token_files(token_path, generated)
        hashes = {hash_token(t): r for r, t in generated.items()}
        file_base = dict(hashes)
    for role in ROLE_TOKENS:
        token = environ.get(ENV_PREFIX + role.value.upper())
        if token is None:
            continue
        if len(token) < 16:
            raise ConfigError(f"{ENV_PREFIX}{role.value.upper()}: a token must have at least 16 characters")
        hashes = {h: r for h, r in hashes.items() if r != role}
        hashes[hash_token(token)] = role
    if not hashes:
        raise ConfigError(
            f"{token_path}: no tokens: set {ENV_PREFIX}OPERATOR (and TABLET, DETECTOR, APP) or enable auth.generate"
        )
    return TokenStore(hashes, ticket_ttl, token_path, devices, file_base), generated


def read_credentials(data_dir: Path) -> dict[str, str]:
    """Plain tokens from data_dir/credentials.txt (written on first run), for the login hint."""
    path = data_dir / "credentials.txt"
    out: dict[str, str] = {}
    try:
        for line in path.read_text(encoding="utf-8").splitlines():
            if "=" in line and not line.startswith("#"):
                k, v = line.split("=", 1)
                out[k.strip()] = v.strip()
    except OSError:
        return {}
    return out
