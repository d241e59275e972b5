"""The app's link to the robot: a WebSocket stream opened with a one-shot ticket (POST /api/v1/auth/ws-ticket with
the app's token), JSON-RPC 2.0 on it: ``identify``, ``rpc.register`` of the app's methods, and answering the calls
the robot forwards; it reconnects with backoff and registers again."""

from __future__ import annotations

import asyncio
import json
import logging
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from typing import Any

import httpx
import websockets

log = logging.getLogger(__name__)
INVALID_PARAMS, INTERNAL = -32602, -32603


class ParamsError(ValueError):
    """Bad params of a call to one of the app's methods: answered -32602 with the message (it names the field)."""


@dataclass(frozen=True)
class Method:
    name: str  # "mood.record"
    scope: str  # what a caller must hold (one the app holds itself)
    description: str
    handler: Callable[[Any], Awaitable[Any]]


class RobotLink:
    """``await link.run()`` keeps the stream open; ``link.ready`` is set while the methods are registered."""

    def __init__(self, base: str, token: str, methods: list[Method], version: str = "0.1.0") -> None:
        self.base, self.token, self.version = base.rstrip("/"), token, version
        self.methods = {m.name: m for m in methods}
        self.ready = asyncio.Event()
        self._ids = 0

    def rest(self) -> httpx.AsyncClient:
        return httpx.AsyncClient(base_url=f"{self.base}/api/v1", headers={"Authorization": f"Bearer {self.token}"},
                                 timeout=10.0)

    async def run(self) -> None:
        wait = 1.0
        while True:
            try:
                await self._session()
                wait = 1.0
            except (OSError, httpx.HTTPError, websockets.WebSocketException, RuntimeError) as err:
                log.warning("robot link: %s; again in %.0f s", err, wait)
            self.ready.clear()
            await asyncio.sleep(wait)
            wait = min(wait * 2, 30.0)

    async def _session(self) -> None:
        async with self.rest() as client:
            r = await client.post("/auth/ws-ticket")
            if r.status_code != 200:
                raise RuntimeError(f"ws-ticket: HTTP {r.status_code} {r.text[:200]}")
            ticket = r.json()["ticket"]
        url = self.base.replace("http", "ws", 1) + f"/api/v1/ws?ticket={ticket}"
        async with websockets.connect(url) as ws:
            waiting = {await self._send_id(ws, "identify", {"name": "Mood check-in", "version": self.version})}
            for m in self.methods.values():
                waiting.add(await self._send_id(ws, "rpc.register",
                                                {"method": m.name, "scope": m.scope, "description": m.description}))
            async for text in ws:
                msg = json.loads(text)
                if isinstance(msg, dict) and msg.get("type") == "ping":
                    await ws.send('{"op": "pong"}')
                elif isinstance(msg, dict) and msg.get("jsonrpc") == "2.0" and "method" in msg and "id" in msg:
                    asyncio.create_task(self._serve(ws, msg))
                elif isinstance(msg, dict) and msg.get("id") in waiting:
                    waiting.discard(msg["id"])
                    if "error" in msg:
                        raise RuntimeError(f"the robot refused a registration: {msg['error'].get('message')}")
                    if not waiting:
                        log.info("robot link: methods %s registered", ", ".join(self.methods))
                        self.ready.set()

    async def _send_id(self, ws: Any, method: str, params: dict[str, Any]) -> int:
        self._ids += 1
        await ws.send(json.dumps({"jsonrpc": "2.0", "method": method, "params": params, "id": self._ids}))
        return self._ids

    async def _serve(self, ws: Any, msg: dict[str, Any]) -> None:
        method = self.methods.get(msg["method"])
        try:
            if method is None:
                raise ParamsError(f"method: {msg['method']!r} is not one of this app's")
            answer: dict[str, Any] = {"result": await method.handler(msg.get("params"))}
        except ParamsError as err:
            answer = {"error": {"code": INVALID_PARAMS, "message": str(err)}}
        except Exception as err:  # noqa: BLE001 - a failing handler answers the caller, the link stays up
            log.exception("method %s failed", msg["method"])
            answer = {"error": {"code": INTERNAL, "message": f"{type(err).__name__}: {err}"}}
        await ws.send(json.dumps({"jsonrpc": "2.0", "id": msg["id"], **answer}))
