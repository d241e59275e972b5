"""The residents component: persisted residents, validated against the robot's named locations."""

from __future__ import annotations

import json
import secrets
import sqlite3
import uuid
from collections.abc import Callable
from typing import Any, ClassVar

from ...component import Component
from ...config_base import Section
from ...errors import Conflict, InvalidRequest
from ...scopes import Scope
from ...store.db import utc_now
from . import photos
from .model import ResidentBody
from .router import router

MIGRATIONS = (
    """
    CREATE TABLE residents (
        id TEXT PRIMARY KEY,
        body TEXT NOT NULL,
        created_at TEXT NOT NULL,
        updated_at TEXT NOT NULL,
        deleted_at TEXT
    );
    """,
    photos.MIGRATION,
)


class UnknownResident(LookupError):
    """No (live) resident has this id."""


class Residents(Component):
    """Residents in memory, written through to the store; a deleted resident's row stays (marked) for history."""

    name = "residents"
    routers = (router,)
    topics: ClassVar = {"residents": Scope.RESIDENTS_READ}  # {"event": "saved"|"deleted", ...}
    migrations = MIGRATIONS

    def __init__(self, core: Any, cfg: Section) -> None:
        super().__init__(core, cfg)
        self._live: dict[str, dict[str, Any]] = {}
        self._on_delete: list[Callable[[str], Any]] = []

    @classmethod
    def section(cls, cfg: Any) -> Section | None:
        sec = getattr(cfg, cls.name, None)
        return sec if sec is not None and sec.enabled else None

    async def start(self) -> None:
        rows = await self.core.store.call(
            lambda c: c.execute(
                "SELECT id, body, created_at, updated_at FROM residents WHERE deleted_at IS NULL ORDER BY id"
            ).fetchall()
        )
        for rid, body, created, updated in rows:
            self._live[rid] = _view(rid, json.loads(body), created, updated)

    def on_delete(self, callback: Callable[[str], Any]) -> None:
        """Call ``await callback(resident_id)`` before a resident is deleted (reminders end theirs)."""
        self._on_delete.append(callback)

    # ---- reads -----------------------------------------------------------------------------------
    def all(self) -> list[dict[str, Any]]:
        return list(self._live.values())

    def get(self, resident_id: str) -> dict[str, Any]:
        try:
            return self._live[resident_id]
        except KeyError:
            raise UnknownResident(resident_id) from None

    def find(self, resident_id: str) -> dict[str, Any] | None:
        return self._live.get(resident_id)

    async def name_of(self, resident_id: str) -> str | None:
        """The name of a resident, deleted ones too (for the history)."""
        if resident_id in self._live:
            return self._live[resident_id]["name"]
        row = await self.core.store.call(
            lambda c: c.execute("SELECT body FROM residents WHERE id = ?", (resident_id,)).fetchone()
        )
        return None if row is None else json.loads(row[0])["name"]

    # ---- writes ----------------------------------------------------------------------------------
    def _check(self, body: ResidentBody, resident_id: str | None, stored: set[str]) -> None:
        known = self.core.locations()
        for field, name in [("room", body.room)] + [(f"usual_places.{i}", n) for i, n in enumerate(body.usual_places)]:
            if name not in known:
                raise InvalidRequest(field, f"no named location {name!r} (define it with PUT /api/v1/locations/{name})")
        for i, contact in enumerate(body.contacts):
            if contact.photo is not None and contact.photo not in stored:
                raise InvalidRequest(f"contacts.{i}.photo", f"no photo {contact.photo!r} of this resident: upload it")
        if body.person_id is not None:
            for other in self._live.values():
                if other["person_id"] == body.person_id and other["id"] != resident_id:
                    raise InvalidRequest("person_id", f"{body.person_id!r} is resident {other['id']!r} already")

    async def create(self, body: ResidentBody, resident_id: str | None) -> dict[str, Any]:
        rid = resident_id or uuid.uuid4().hex[:12]
        if len(self._live) >= self.cfg.max_residents:
            raise Conflict(f"{self.cfg.max_residents} residents at most ([residents] max_residents)")
        self._check(body, rid, await self.core.store.call(photos.ids, rid))
        data = body.model_dump(exclude={"id"})
        now = utc_now()

        def insert(c: sqlite3.Connection) -> bool:
            if c.execute("SELECT 1 FROM residents WHERE id = ?", (rid,)).fetchone():
                return False
            c.execute("INSERT INTO residents VALUES (?, ?, ?, ?, NULL)", (rid, json.dumps(data), now, now))
            return True

        if not await self.core.store.call(insert):
            raise Conflict(f"resident id {rid!r} is taken (ids of deleted residents stay taken: their history)")
        self._live[rid] = _view(rid, data, now, now)
        self.core.publish("residents", {"event": "saved", "resident": self._live[rid]})
        return self._live[rid]

    async def replace(self, resident_id: str, body: ResidentBody) -> dict[str, Any]:
        old = self.get(resident_id)
        self._check(body, resident_id, await self.core.store.call(photos.ids, resident_id))
        data = body.model_dump()
        now = utc_now()
        used = {c.photo for c in body.contacts if c.photo}
        await self.core.store.call(photos.prune, resident_id, used, self.core.epoch_now())
        await self.core.store.call(
            lambda c: c.execute("UPDATE residents SET body = ?, updated_at = ? WHERE id = ?", (json.dumps(data), now, resident_id))
        )
        self._live[resident_id] = _view(resident_id, data, old["created_at"], now)
        self.core.publish("residents", {"event": "saved", "resident": self._live[resident_id]})
        return self._live[resident_id]

    async def delete(self, resident_id: str) -> None:
        self.get(resident_id)
        for cb in self._on_delete:
            await cb(resident_id)
        now = utc_now()
        await self.core.store.call(lambda c: c.execute("UPDATE residents SET deleted_at = ? WHERE id = ?", (now, resident_id)))
        await self.core.store.call(photos.prune, resident_id, set(), float("inf"))
        del self._live[resident_id]
        self.core.publish("residents", {"event": "deleted", "id": resident_id})

    # ---- contacts' photos --------------------------------------------------------------------------
    async def add_photo(self, resident_id: str, data: bytes, content_type: str) -> dict[str, Any]:
        """Store a contact's photo (JPEG, PNG or WebP, at most ``photo_max_bytes``); a contact names it by its id."""
        self.get(resident_id)
        if len(data) > self.cfg.photo_max_bytes:
            raise InvalidRequest("photo", f"{len(data)} bytes: {self.cfg.photo_max_bytes} at most "
                                 "([residents] photo_max_bytes; the dashboard scales photos down before sending)")
        mime = photos.sniff(data, content_type)
        photo_id = secrets.token_hex(8)
        await self.core.store.call(photos.insert, photo_id, resident_id, mime, data, self.core.epoch_now())
        url = f"/api/v1/residents/{resident_id}/photos/{photo_id}"
        return {"photo": photo_id, "type": mime, "bytes": len(data), "url": url}

    async def photo(self, resident_id: str, photo_id: str) -> tuple[str, bytes]:
        found = await self.core.store.call(photos.load, resident_id, photo_id)
        if found is None:
            raise InvalidRequest("photo", f"no photo {photo_id!r} of resident {resident_id!r}")
        return found

    def diagnostics(self) -> dict[str, Any]:
        return {"residents": len(self._live)}


def _view(rid: str, data: dict[str, Any], created: str, updated: str) -> dict[str, Any]:
    return {"id": rid, "form_of_address": "", **data, "created_at": created, "updated_at": updated}
