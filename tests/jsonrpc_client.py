"""A small JSON-RPC 2.0 client over a WebSocket, written from the specification (jsonrpc.org/specification), not
from the server's code: requests, notifications, batches, errors; requests the server sends are answered by handlers.
Messages that are not JSON-RPC (the stream's own ``{"type": ...}`` pushes) are kept apart in ``other``."""

from __future__ import annotations

import asyncio
import itertools
import json
from collections.abc import Awaitable, Callable
from typing import Any

import websockets


class JsonRpcError(Exception):
    def __init__(self, error: dict[str, Any]) -> None:
        super().__init__(f"{error.get('code')}: {error.get('message')}")
        self.code = error.get("code")
        self.message = error.get("message")
        self.data = error.get("data")


class JsonRpcClient:
    """``async with JsonRpcClient(url, headers) as c``: ``await c.call(method, params)``."""

    def __init__(self, url: str, headers: dict[str, str] | None = None, timeout: float = 10.0) -> None:
        self.url, self.headers, self.timeout = url, headers, timeout
        self._ids = itertools.count(1)
        self._waiting: dict[Any, asyncio.Future[Any]] = {}
        self.notifications: asyncio.Queue[dict[str, Any]] = asyncio.Queue()
        self.unmatched: asyncio.Queue[Any] = asyncio.Queue()  # responses with a null id, batches, anything else
        self.other: list[dict[str, Any]] = []
        self.handlers: dict[str, Callable[[Any], Awaitable[Any]]] = {}

    async def __aenter__(self) -> JsonRpcClient:
        self.ws = await websockets.connect(self.url, additional_headers=self.headers)
        self._reader = asyncio.create_task(self._read())
        return self

    async def __aexit__(self, *exc: Any) -> None:
        self._reader.cancel()
        await self.ws.close()

    async def _read(self) -> None:
        async for text in self.ws:
            message = json.loads(text)
            if isinstance(message, list):
                await self.unmatched.put(message)
            elif not isinstance(message, dict) or message.get("jsonrpc") != "2.0":
                self.other.append(message)
            elif "method" in message and "id" in message:
                asyncio.create_task(self._serve(message))
            elif "method" in message:
                await self.notifications.put(message)
            elif message.get("id") in self._waiting:
                self._waiting.pop(message["id"]).set_result(message)
            else:
                await self.unmatched.put(message)

    async def _serve(self, request: dict[str, Any]) -> None:
        handler = self.handlers.get(request["method"])
        if handler is None:
            answer = {"jsonrpc": "2.0", "error": {"code": -32601, "message": "Method not found"}, "id": request["id"]}
        else:
            answer = {"jsonrpc": "2.0", "result": await handler(request.get("params")), "id": request["id"]}
        await self.ws.send(json.dumps(answer))

    async def request(self, method: str, params: Any = None) -> dict[str, Any]:
        """The whole response object of one request."""
        req_id = next(self._ids)
        fut: asyncio.Future[Any] = asyncio.get_running_loop().create_future()
        self._waiting[req_id] = fut
        message: dict[str, Any] = {"jsonrpc": "2.0", "method": method, "id": req_id}
        if params is not None:
            message["params"] = params
        await self.ws.send(json.dumps(message))
        return await asyncio.wait_for(fut, self.timeout)

    async def call(self, method: str, params: Any = None) -> Any:
        response = await self.request(method, params)
        if "error" in response:
            raise JsonRpcError(response["error"])
        return response["result"]

    async def notify(self, method: str, params: Any = None) -> None:
        message: dict[str, Any] = {"jsonrpc": "2.0", "method": method}
        if params is not None:
            message["params"] = params
        await self.ws.send(json.dumps(message))

    async def batch(self, messages: list[Any]) -> list[dict[str, Any]]:
        """Send a batch as given; the array of responses (the server may order them as it likes)."""
        await self.ws.send(json.dumps(messages))
        return await asyncio.wait_for(self.unmatched.get(), self.timeout)

    async def send_raw(self, text: str) -> Any:
        """Send text as it is and return the next unmatched answer."""
        await self.ws.send(text)
        return await asyncio.wait_for(self.unmatched.get(), self.timeout)

    async def notification(self) -> dict[str, Any]:
        return await asyncio.wait_for(self.notifications.get(), self.timeout)
