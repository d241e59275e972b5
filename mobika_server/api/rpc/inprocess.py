"""Call one REST operation in-process through the app's own routing, dependencies and error handlers (below the
network guard, which the WebSocket passed once): the same validation, errors and scopes as over HTTP."""

from __future__ import annotations

import base64
import json
from typing import Any
from urllib.parse import quote, urlencode

from fastapi import FastAPI
from fastapi.middleware.asyncexitstack import AsyncExitStackMiddleware
from starlette.middleware.exceptions import ExceptionMiddleware
from starlette.types import ASGIApp

from ...scopes import Principal

PRINCIPAL_KEY = "mobika.principal"  # the ASGI scope key deps.get_principal takes the caller from (in-process only)


def handler_stack(app: FastAPI) -> ASGIApp:
    """The app's router wrapped in its exception handlers, as Starlette's stack has them inside the middlewares."""
    handlers = {k: v for k, v in app.exception_handlers.items() if k not in (500, Exception)}
    return ExceptionMiddleware(AsyncExitStackMiddleware(app.router), handlers=handlers)


async def call(
    app: FastAPI, stack: ASGIApp, method: str, path: str, query: dict[str, Any], body: Any, principal: Principal,
    has_body: bool, token: str | None = None,
) -> tuple[int, Any]:
    """(HTTP status, decoded answer): JSON as data, no content as None, anything else as {content_type, base64}.
    ``token``: the stream's bearer token, for what the handlers read of it (a staff login's name, a device)."""
    raw = json.dumps(body, allow_nan=False).encode("utf-8") if has_body else b""
    headers = [(b"host", b"localhost"), (b"content-length", str(len(raw)).encode())]
    if has_body:
        headers.append((b"content-type", b"application/json"))
    if token:
        headers.append((b"authorization", f"Bearer {token}".encode()))
    scope = {
        "type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1", "method": method, "scheme": "http",
        "path": path, "raw_path": path.encode("utf-8"), "root_path": "", "headers": headers,
        "query_string": urlencode(query, doseq=True).encode("ascii"), "client": ("jsonrpc", 0),
        "server": ("localhost", 80), "app": app, "state": {}, PRINCIPAL_KEY: principal,
    }
    sent = False
    status, chunks, ctype = 500, [], ""

    async def receive() -> dict[str, Any]:
        nonlocal sent
        if sent:
            return {"type": "http.disconnect"}
        sent = True
        return {"type": "http.request", "body": raw, "more_body": False}

    async def send(message: dict[str, Any]) -> None:
        nonlocal status, ctype
        if message["type"] == "http.response.start":
            status = message["status"]
            ctype = next((v.decode() for k, v in message.get("headers", ()) if k.lower() == b"content-type"), "")
        elif message["type"] == "http.response.body":
            chunks.append(message.get("body", b""))

    await stack(scope, receive, send)
    data = b"".join(chunks)
    if not data:
        return status, None
    if ctype.startswith("application/json"):
        return status, json.loads(data)
    return status, {"content_type": ctype, "base64": base64.b64encode(data).decode("ascii")}


def fill_path(template: str, values: dict[str, Any]) -> str:
    """``/tasks/{task_id}`` with its parameters, each quoted as one path segment."""
    out = template
    for name, value in values.items():
        out = out.replace("{" + name + "}", quote(str(value), safe=""))
    return out
