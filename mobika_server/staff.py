"""Named staff accounts: a user file (data_dir/users.json, 0600) with scrypt password hashes and roles, and the
sessions a login opens (random bearer tokens, kept hashed, that expire), so every action names a person."""

from __future__ import annotations

import asyncio
import functools
import hashlib
import hmac
import json
import re
import secrets
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from .auth import Role, hash_token
from .errors import ConfigError, InvalidRequest, StoreError
from .store.files import private_dir, write_private
from .text import CONTROL

USERNAME = re.compile(r"^[a-z][a-z0-9._-]{1,31}$")
STAFF_ROLES = (Role.OPERATOR, Role.APP)  # operator: acts (nurse, admin); app: reads only (e.g. a ward display)
SCRYPT = {"n": 2**14, "r": 8, "p": 1}  # RFC 7914's interactive parameters: ~16 MiB and tens of ms per check
MIN_PASSWORD = 8
MAX_PASSWORD = 256


def hash_password(password: str, salt: bytes | None = None, n: int = SCRYPT["n"]) -> str:
    """``scrypt$n$r$p$salt$hash`` (hex) of ``password``."""
    salt = secrets.token_bytes(16) if salt is None else salt
    digest = hashlib.scrypt(password.encode("utf-8"), salt=salt, n=n, r=SCRYPT["r"], p=SCRYPT["p"], dklen=32)
    return f"scrypt${n}${SCRYPT['r']}${SCRYPT['p']}${salt.hex()}${digest.hex()}"


def verify_password(password: str, stored: str) -> bool:
    """Whether ``password`` matches ``stored`` (constant time in the hash)."""
    try:
        scheme, n, r, p, salt, digest = stored.split("$")
        if scheme != "scrypt":
            return False
        got = hashlib.scrypt(password.encode("utf-8"), salt=bytes.fromhex(salt), n=int(n), r=int(r), p=int(p),
                             dklen=len(digest) // 2)
    except (ValueError, TypeError):
        return False
    return hmac.compare_digest(got.hex(), digest)


@functools.cache
def _dummy() -> str:
    """A hash checked for an unknown user, so that the answer takes as long (made at the first login, not at import)."""
    return hash_password("never-a-password", b"\0" * 16)


@dataclass(frozen=True)
class User:
    username: str
    name: str  # shown in the timeline: "acknowledged by Schwester Maria"
    role: Role
    password: str  # the scrypt hash

    def view(self) -> dict[str, str]:
        return {"username": self.username, "name": self.name, "role": self.role.value}


def check_user(username: str, name: str, role: str, password: str) -> None:
    """InvalidRequest naming the field that is wrong."""
    if not USERNAME.match(username):
        raise InvalidRequest(
            "username", "2 to 32 characters: lower-case letters, digits, '.', '_' or '-', a letter first"
        )
    if not 1 <= len(name) <= 80 or CONTROL.search(name) is not None:
        raise InvalidRequest("name", "1 to 80 characters without control characters")
    if role not in {r.value for r in STAFF_ROLES}:
        raise InvalidRequest("role", f"one of {', '.join(r.value for r in STAFF_ROLES)}")
    if not MIN_PASSWORD <= len(password) <= MAX_PASSWORD:
        raise InvalidRequest("password", f"{MIN_PASSWORD} to {MAX_PASSWORD} characters")


class UserStore:
    """The user file; read again on every login, so `mobika-server user add` works while the daemon runs."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.throttle = LoginThrottle()
        self.one_at_a_time = asyncio.Semaphore(1)  # logins are checked one after the other
        self._cached: tuple[tuple[int, int], dict[str, User]] | None = None  # ((inode, mtime), users) per request

    def current(self, username: str, password_hash: str) -> bool:
        """Whether the account still exists with this password (a stat per call; read again when the file changed)."""
        try:
            st = self.path.stat()
            mtime = (st.st_ino, st.st_mtime_ns)  # every write replaces the file: a new inode
        except OSError:
            return False
        if self._cached is None or self._cached[0] != mtime:
            try:
                self._cached = (mtime, self.users())
            except ConfigError:
                return False
        user = self._cached[1].get(username)
        return user is not None and user.password == password_hash

    def users(self) -> dict[str, User]:
        try:
            raw = json.loads(self.path.read_text(encoding="utf-8"))
            return {
                str(u["username"]): User(str(u["username"]), str(u["name"]), Role(u["role"]), str(u["password"]))
                for u in raw["users"]
            }
        except FileNotFoundError:
            return {}
        except OSError as err:
            raise ConfigError(f"{self.path}: cannot read the user file ({err.strerror or err})") from err
        except (ValueError, KeyError, TypeError) as err:
            raise ConfigError(f"{self.path}: not a valid user file: {err}") from err

    def _write(self, users: Mapping[str, User]) -> None:
        doc = {"version": 1, "users": [{**u.view(), "password": u.password} for u in users.values()]}
        try:
            private_dir(self.path.parent)
            write_private(self.path, json.dumps(doc, indent=2, ensure_ascii=False) + "\n")
        except OSError as err:
            raise StoreError(f"{self.path}: cannot write the user file ({err.strerror or err})") from err

    def add(self, username: str, name: str, role: str, password: str, replace: bool = False) -> User:
        check_user(username, name, role, password)
        users = self.users()
        if username in users and not replace:
            raise InvalidRequest("username", f"{username!r} exists already (--replace to set a new password)")
        user = User(username, name, Role(role), hash_password(password))
        self._write({**users, username: user})
        return user

    def remove(self, username: str) -> bool:
        users = self.users()
        if username not in users:
            return False
        self._write({k: v for k, v in users.items() if k != username})
        return True

    def check(self, username: str, password: str) -> User | None:
        """The user if the password is theirs (slow on purpose: run it off the event loop)."""
        user = self.users().get(username)
        ok = verify_password(password, user.password if user else _dummy())
        return user if ok and user is not None else None


@dataclass(frozen=True)
class Session:
    username: str
    name: str
    role: Role
    expires: float  # monotonic [s]
    password: str  # the account's hash at login: a new password or a removed account ends the session


class Sessions:
    """Bearer tokens of signed-in staff, kept as hashes; each lasts ``ttl`` seconds from its last use and only while
    ``valid(username, password_hash)`` (the account is unchanged in the user file)."""

    def __init__(self, ttl: float, valid: Callable[[str, str], bool] = lambda u, p: True) -> None:
        self.ttl = ttl
        self.valid = valid
        self._by_hash: dict[str, Session] = {}

    def open(self, user: User, now: float | None = None) -> str:
        now = time.monotonic() if now is None else now
        self._by_hash = {h: s for h, s in self._by_hash.items() if s.expires > now}
        token = secrets.token_urlsafe(32)
        self._by_hash[hash_token(token)] = Session(user.username, user.name, user.role, now + self.ttl, user.password)
        return token

    def get(self, token: str, now: float | None = None) -> Session | None:
        """The live session of ``token`` (its lifetime renewed), else None."""
        now = time.monotonic() if now is None else now
        digest = hash_token(token)
        session = self._by_hash.get(digest)
        if session is None:
            return None
        if session.expires <= now or not self.valid(session.username, session.password):
            del self._by_hash[digest]
            return None
        renewed = Session(session.username, session.name, session.role, now + self.ttl, session.password)
        self._by_hash[digest] = renewed
        return renewed

    def close(self, token: str) -> bool:
        return self._by_hash.pop(hash_token(token), None) is not None


class LoginThrottle:
    """After ``limit`` failed logins of one user name within ``window`` seconds, refuse it until the window passes."""

    def __init__(self, limit: int = 5, window: float = 60.0) -> None:
        self.limit = limit
        self.window = window
        self._failures: dict[str, list[float]] = {}

    def wait(self, username: str, now: float) -> float:
        """Seconds until ``username`` may try again (0: now)."""
        recent = [t for t in self._failures.get(username, []) if t > now - self.window]
        self._failures[username] = recent
        return 0.0 if len(recent) < self.limit else recent[0] + self.window - now

    def failed(self, username: str, now: float) -> None:
        if len(self._failures) > 10_000:  # names an attacker made up: forget the oldest
            self._failures.pop(next(iter(self._failures)))
        self._failures.setdefault(username, []).append(now)

    def succeeded(self, username: str) -> None:
        self._failures.pop(username, None)
