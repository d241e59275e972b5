"""The mood check-in: its two methods on the robot's stream (``mood.record`` for its page on the tablet,
``mood.results`` for staff), its page in the kiosk's Activities, and the staff page with the results."""

from __future__ import annotations

import asyncio
import hmac
import json
import threading
from datetime import UTC, datetime
from html import escape
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, urlsplit

from .robot import Method, ParamsError, RobotLink
from .store import MOODS, MoodStore

SCOPES = ["robot:read", "tablet:page", "tablet:home", "residents:read"]
TITLES = {"de": "Wie geht es Ihnen?", "en": "How are you today?"}
ICON = ("data:image/svg+xml;base64,PHN2ZyB4bWxucz0iaHR0cDovL3d3dy53My5vcmcvMjAwMC9zdmciIHZpZXdCb3g9IjAgMCAyNCAyNCI+"
        "PGNpcmNsZSBjeD0iMTIiIGN5PSIxMiIgcj0iMTAiIGZpbGw9IiMxYjVlMjAiLz48cGF0aCBkPSJNNyAxNHE1IDUgMTAgMCIgc3Ryb2tlPSIj"
        "ZmZmIiBzdHJva2Utd2lkdGg9IjIiIGZpbGw9Im5vbmUiLz48L3N2Zz4=")


def check_record(params: Any) -> tuple[str | None, int]:
    """(resident_id, mood) of a ``mood.record`` call, or ParamsError naming the field."""
    if not isinstance(params, dict):
        raise ParamsError("params: an object {resident_id?, mood}")
    mood = params.get("mood")
    if isinstance(mood, bool) or not isinstance(mood, int) or mood not in MOODS:
        raise ParamsError("params.mood: an integer 1 (very bad) to 5 (very good)")
    rid = params.get("resident_id")
    if rid is not None and (not isinstance(rid, str) or not 1 <= len(rid) <= 64):
        raise ParamsError("params.resident_id: 1 to 64 characters, or null")
    return rid, mood


class MoodApp:
    """``await app.run()``: sets its kiosk page, keeps its stream to the robot, serves its pages."""

    def __init__(self, robot: str, token: str, listen: tuple[str, int], public_url: str, db: Path,
                 staff_key: str) -> None:
        self.store = MoodStore(db)
        self.public_url, self.staff_key = public_url.rstrip("/"), staff_key
        self.link = RobotLink(robot, token, [
            Method("mood.record", "tablet:home", "the tablet page's answer: {resident_id?, mood: 1..5}", self.record),
            Method("mood.results", "residents:read", "moods per day and resident, newest first: {days?}",
                   self.results),
        ])
        self.http = ThreadingHTTPServer(listen, self._handler())
        self.address = self.http.server_address

    async def record(self, params: Any) -> dict[str, Any]:
        rid, mood = check_record(params)
        at = datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
        return await asyncio.to_thread(self.store.add, at, rid, mood)

    async def results(self, params: Any) -> list[dict[str, Any]]:
        days = (params or {}).get("days", 14) if isinstance(params, dict) else 14
        if isinstance(days, bool) or not isinstance(days, int) or not 1 <= days <= 366:
            raise ParamsError("params.days: an integer 1 to 366")
        return await asyncio.to_thread(self.store.results, days)

    async def set_page(self) -> dict[str, Any]:
        """Show the app's page in the kiosk's Activities (PUT /apps/{own id}/page)."""
        async with self.link.rest() as client:
            me = (await client.get("/auth/whoami")).json()
            page = {"url": f"{self.public_url}/mood/", "title": TITLES, "icon": ICON}
            r = await client.put(f"/apps/{me['app']}/page", json=page)
            if r.status_code != 200:
                raise RuntimeError(f"the robot refused the page: HTTP {r.status_code} {r.text[:300]}")
            return r.json()

    async def run(self) -> None:
        threading.Thread(target=self.http.serve_forever, name="mood-http", daemon=True).start()
        try:
            await self.set_page()
            await self.link.run()
        finally:
            self.http.shutdown()
            self.http.server_close()
            self.store.close()

    def _handler(self) -> type[BaseHTTPRequestHandler]:
        app = self
        page = resources.files("mood_checkin").joinpath("page.html").read_bytes()

        class Handler(BaseHTTPRequestHandler):
            def _send(self, status: int, body: bytes, ctype: str) -> None:
                self.send_response(status)
                self.send_header("content-type", ctype)
                self.send_header("content-length", str(len(body)))
                self.send_header("cache-control", "no-store")
                self.end_headers()
                self.wfile.write(body)

            def _staff(self, query: dict[str, list[str]]) -> bool:
                given = (query.get("key") or [""])[0] or self.headers.get("authorization", "").removeprefix("Bearer ")
                return hmac.compare_digest(given.encode(), app.staff_key.encode())

            def do_GET(self) -> None:
                parts = urlsplit(self.path)
                query = parse_qs(parts.query)
                if parts.path == "/mood/":
                    self._send(200, page, "text/html; charset=utf-8")
                elif parts.path in ("/results", "/results.json"):
                    if not self._staff(query):
                        self._send(401, b'{"error": "staff key needed: ?key= or Authorization: Bearer"}',
                                   "application/json")
                        return
                    rows = app.store.results()
                    if parts.path == "/results.json":
                        self._send(200, json.dumps(rows).encode(), "application/json")
                    else:
                        self._send(200, results_html(rows).encode(), "text/html; charset=utf-8")
                else:
                    self._send(404, b'{"error": "not found"}', "application/json")

            def log_message(self, *args: Any) -> None:
                pass

        return Handler


def results_html(rows: list[dict[str, Any]]) -> str:
    """The staff page: a table of moods per day and resident."""
    body = "".join(
        f"<tr><td>{escape(r['day'])}</td><td>{escape(r['resident_id'] or '–')}</td><td>{r['answers']}</td>"
        f"<td>{r['mean']}</td><td>{escape(r['last_label'])}</td></tr>" for r in rows)
    return ("<!doctype html><html lang=\"en\"><meta charset=\"utf-8\"><title>Mood check-in</title>"
            "<h1>Mood check-in</h1><table><tr><th>day</th><th>resident</th><th>answers</th><th>mean (1–5)</th>"
            f"<th>last</th></tr>{body}</table></html>")
