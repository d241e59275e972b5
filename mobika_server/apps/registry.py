"""The app file: registered apps (name, scopes, token hash), read again when it changes, so the CLI works while the
daemon runs; a revoked app stays listed with its revocation time and holds no token."""

from __future__ import annotations

import json
import os
import re
import secrets
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ..auth import hash_token
from ..errors import ConfigError, InvalidRequest, StoreError
from ..scopes import Scope, parse_scopes
from ..store.files import private_dir, write_private
from ..text import CONTROL

APP_ID = r"^[0-9a-f]{12}$"


@dataclass(frozen=True)
class App:
    id: str
    name: str
    scopes: frozenset[Scope]
    hash: str
    created: str
    revoked: str | None = None
    page: dict[str, Any] | None = None  # its page in the kiosk's Activities: {"url", "title": {"de", "en"}, "icon"}

    def entry(self) -> dict[str, Any]:
        return {**self.view(), "hash": self.hash}

    def view(self) -> dict[str, Any]:
        return {"id": self.id, "name": self.name, "scopes": sorted(self.scopes), "created": self.created,
                "revoked": self.revoked, "page": self.page}


def check_app(name: str, scopes: list[str]) -> frozenset[Scope]:
    """The scopes granted, or InvalidRequest naming the field that is wrong."""
    if not 1 <= len(name) <= 80 or CONTROL.search(name) is not None:
        raise InvalidRequest("name", "1 to 80 characters without control characters")
    if not scopes:
        raise InvalidRequest("scopes", "grant at least one scope")
    try:
        return parse_scopes(scopes)
    except ValueError as err:
        field, _, message = str(err).partition(": ")
        raise InvalidRequest(field, message) from err


class AppFile:
    """Apps by id in a JSON file (0600); ``find`` by token hash re-reads the file when its inode or mtime changed."""

    def __init__(self, path: Path, max_apps: int = 100) -> None:
        self.path = path
        self.max_apps = max_apps
        self._stamp: tuple[int, int] | None = None
        self._by_hash: dict[str, App] = {}

    def apps(self) -> dict[str, App]:
        try:
            raw = json.loads(self.path.read_text(encoding="utf-8"))
            return {
                str(a["id"]): App(str(a["id"]), str(a["name"]), frozenset(Scope(s) for s in a["scopes"]),
                                  str(a["hash"]), str(a["created"]), a.get("revoked"), a.get("page"))
                for a in raw["apps"]
            }
        except FileNotFoundError:
            return {}
        except OSError as err:
            raise ConfigError(f"{self.path}: cannot read the app file ({err.strerror or err})") from err
        except (ValueError, KeyError, TypeError) as err:
            raise ConfigError(f"{self.path}: not a valid app file: {err}") from err

    def _live(self) -> dict[str, App]:
        """Live apps by token hash: a stat per call, the file read again when its inode or mtime changed (an
        unreadable file counts as no apps: their tokens fail, never the daemon)."""
        try:
            st = os.stat(self.path)
            stamp: tuple[int, int] | None = (st.st_ino, st.st_mtime_ns)
        except OSError:
            stamp = None
        if stamp != self._stamp:
            try:
                apps = self.apps() if stamp is not None else {}
            except ConfigError:
                apps = {}
            self._by_hash = {a.hash: a for a in apps.values() if a.revoked is None}
            self._stamp = stamp
        return self._by_hash

    def find(self, digest: str) -> App | None:
        """The live app whose token hashes to ``digest``."""
        return self._live().get(digest)

    def by_id(self, app_id: str) -> App | None:
        """The live app ``app_id`` (None once revoked)."""
        return next((a for a in self._live().values() if a.id == app_id), None)

    def _write(self, apps: Mapping[str, App]) -> None:
        doc = {"version": 1, "apps": [a.entry() for a in apps.values()]}
        try:
            private_dir(self.path.parent)
            write_private(self.path, json.dumps(doc, indent=2, ensure_ascii=False) + "\n")
        except OSError as err:
            raise StoreError(f"{self.path}: cannot write the app file ({err.strerror or err})") from err

    def add(self, name: str, scopes: list[str], created: str) -> tuple[App, str]:
        """Register an app; its token is returned in plain this once (only its SHA-256 is kept)."""
        granted = check_app(name, scopes)
        apps = self.apps()
        if sum(a.revoked is None for a in apps.values()) >= self.max_apps:
            raise InvalidRequest("name", f"{self.max_apps} apps are registered: revoke one first ([apps] max_apps)")
        token = secrets.token_urlsafe(32)
        app = App(secrets.token_hex(6), name, granted, hash_token(token), created)
        self._write({**apps, app.id: app})
        return app, token

    def set_page(self, app_id: str, page: dict[str, Any] | None) -> App | None:
        """Give a live app its kiosk page (None: take it away); None if there is no such live app."""
        apps = self.apps()
        app = apps.get(app_id)
        if app is None or app.revoked is not None:
            return None
        app = replace(app, page=page)
        self._write({**apps, app_id: app})
        return app

    def revoke(self, app_id: str, when: str) -> App | None:
        """Revoke an app's token (its requests get 401 from now on); None if there is no such app."""
        if not re.match(APP_ID, app_id):
            return None
        apps = self.apps()
        app = apps.get(app_id)
        if app is None:
            return None
        if app.revoked is None:
            app = replace(app, revoked=when)
            self._write({**apps, app_id: app})
        return app
