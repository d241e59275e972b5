"""ASGI middleware in front of every route: the token before the body, a body limit while reading, safe headers."""

from __future__ import annotations

import asyncio
import json
from collections.abc import Callable, Iterable
from typing import Any, Protocol

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from ..auth import Role
from .errors import error_body
from .hosts import HostCheck
from .jsonroute import JSON_MAX_BYTES, json_problem
from .lane import SlowLane

TOO_BIG = object()  # what _read_body returns for a body over the limit
API_PREFIX = "/api/"
DOCS_PATHS = ("/docs", "/redoc", "/static-docs/")
KIOSK = "/tablet/"
FAST_PATHS = frozenset({"/api/v1/stop"})  # never in the slow lane, whoever sends them
# the dashboard and kiosk load only their own scripts and styles; the map is drawn from blob:/data: images; the
# kiosk's service worker and web-app manifest come from its own directory
PAGE_CSP = (
    "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data: blob:; "
    "connect-src 'self' ws: wss:; media-src 'self' data: blob:; worker-src 'self'; manifest-src 'self'; "
    "object-src 'none'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'"
)
# Swagger UI starts from one inline script that FastAPI writes into the page
DOCS_CSP = (
    "default-src 'self'; script-src 'self' 'unsafe-inline'; style-src 'self' 'unsafe-inline'; "
    "img-src 'self' data:; connect-src 'self'; object-src 'none'; base-uri 'none'; frame-ancestors 'none'"
)
BASE_HEADERS = (
    (b"x-content-type-options", b"nosniff"),
    (b"x-frame-options", b"DENY"),
    (b"referrer-policy", b"no-referrer"),
    (b"cross-origin-opener-policy", b"same-origin"),
)


class BodyLimits(Protocol):
    """What the guard reads of ``[server]`` at each request (so a test or a reload can change it)."""

    max_body_bytes: int
    public_max_body_bytes: int
    body_timeout: float
    public_body_timeout: float


class RequestGuard:
    """Checks what can be checked before the app runs, so an unauthenticated client costs next to nothing.

    * ``/api/`` requests need a known bearer token before any byte of the body is read (401 otherwise), except
      the paths in ``public`` (e.g. pairing) and WebSocket upgrades (which authenticate with a ticket).
    * Every request's body is counted before the app sees it: a request without a token (a public path, a page)
      may send ``public_max_body_bytes`` within ``public_body_timeout``, one with a token ``max_body_bytes`` within
      ``body_timeout``, a JSON body at most ``JSON_MAX_BYTES`` in either case. Over the limit is 413 as soon as the
      Content-Length or the bytes read say so (a chunked body is cut there), too slow is 408; both close the
      connection.
    * The JSON body is checked to decode before the app parses it: malformed, non-UTF-8, nested too deeply or with
      integers beyond Python's limit gets 422 with the error shape, never 400.
    * A Host header that is not one of ``[server] allowed_hosts`` gets 400 (a WebSocket handshake 403), so a page
      on a rebound DNS name cannot use a browser on the LAN against the API.
    * Every request but an operator's and the e-stop's enters the app through the slow lane (``lane``): a few per
      turn of the event loop, so a burst from many low-privilege connections cannot hold the loop while an
      e-stop or an operator waits.
    * Every response gets no-sniff, no-framing and a content security policy.
    """

    def __init__(
        self,
        app: ASGIApp,
        role_of: Callable[[str], Role | None],
        limits: Callable[[], BodyLimits],
        hosts: HostCheck,
        public: Iterable[str] = (),
        lane: SlowLane | None = None,
        frame_src: Iterable[str] = (),
    ) -> None:
        self.app = app
        # the kiosk frames the apps' pages from these origins only ([apps] page_origins); every other page none
        origins = " ".join(frame_src)
        self.kiosk_csp = PAGE_CSP + (f"; frame-src {origins}" if origins else "")
        self.role_of = role_of
        self.lane = lane or SlowLane()
        self.limits = limits
        self.hosts = hosts
        self.public = frozenset(public)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = dict(scope["headers"])
        host = headers.get(b"host")
        if host is not None and not self.hosts.allows(host.decode("latin-1")):
            await _refuse_host(scope, send, host.decode("latin-1"))
            return
        if scope["type"] == "websocket":
            await self.app(scope, receive, send)
            return
        path: str = scope["path"]
        csp = PAGE_CSP if not path.startswith(KIOSK) else self.kiosk_csp
        csp = DOCS_CSP if path.startswith(DOCS_PATHS) else csp
        send = _with_headers(send, csp)
        public = not path.startswith(API_PREFIX) or path in self.public
        role = self._role(headers.get(b"authorization", b""))
        if not public and role is None:
            await _reply(send, 401, "unauthorized", "missing or unknown bearer token", [(b"www-authenticate", b"Bearer")])
            return
        slow = role is not Role.OPERATOR and path not in FAST_PATHS
        limits = self.limits()
        is_json = _is_json(headers.get(b"content-type"))
        limit, named = body_limit(limits, public, is_json)
        too_big = f"exceeds the limit of {limit} bytes ({named})"
        length = headers.get(b"content-length")
        if length is not None:
            try:
                declared = int(length)
            except ValueError:
                await _reply(send, 400, "bad_request", "Content-Length is not a number")
                return
            if declared > limit:
                await _reply(send, 413, "payload_too_large", f"body of {declared} bytes {too_big}")
                return
        elif b"transfer-encoding" not in headers:
            if slow:
                await self.lane.enter()
            await self.app(scope, receive, send)
            return
        timeout = limits.public_body_timeout if public else limits.body_timeout
        try:
            async with asyncio.timeout(timeout):
                body = await _read_body(receive, limit)
        except TimeoutError:
            await _reply(send, 408, "request_timeout", f"the body did not arrive within {timeout:g} s")
            return
        if body is None:  # the client went away
            return
        if not isinstance(body, bytes):  # TOO_BIG
            await _reply(send, 413, "payload_too_large", f"body {too_big}")
            return
        problem = json_problem(body) if body and is_json else None
        if problem is not None:
            details = [{"field": "body", "message": problem}]
            await _reply(send, 422, "invalid_request", problem, details=details)
            return
        if slow:
            await self.lane.enter()
        await self.app(scope, _replay(body, receive), send)

    def _role(self, header: bytes) -> Role | None:
        """The role of the request's bearer token; None without one or for an unknown one."""
        scheme, _, token = header.decode("latin-1").partition(" ")
        token = token.strip()
        return self.role_of(token) if scheme.lower() == "bearer" and token else None


async def _refuse_host(scope: Scope, send: Send, host: str) -> None:
    if scope["type"] == "websocket":  # before the handshake is accepted: an HTTP 403
        await send({"type": "websocket.close", "code": 1008, "reason": "Host not allowed"})
        return
    message = f"Host {host[:100]!r} is not one this robot answers to ([server] allowed_hosts)"
    await _reply(send, 400, "host_not_allowed", message)


def body_limit(limits: BodyLimits, public: bool, is_json: bool) -> tuple[int, str]:
    """The most bytes a request's body may have, and which setting says so."""
    limit, named = (
        (limits.public_max_body_bytes, "[server] public_max_body_bytes") if public
        else (limits.max_body_bytes, "[server] max_body_bytes")
    )
    if is_json and JSON_MAX_BYTES < limit:
        return JSON_MAX_BYTES, "JSON bodies"
    return limit, named


def _is_json(content_type: bytes | None) -> bool:
    if content_type is None:
        return False  # FastAPI takes a body without a content type as bytes (strict content type), never as JSON
    main = content_type.split(b";")[0].strip().lower()
    return main == b"application/json" or main.endswith(b"+json")


async def _read_body(receive: Receive, limit: int) -> bytes | object | None:
    """The whole body, ``TOO_BIG`` as soon as it passes ``limit`` (nothing more is read), None on a disconnect."""
    chunks, size = [], 0
    while True:
        message = await receive()
        if message["type"] == "http.disconnect":
            return None
        chunk = message.get("body", b"")
        size += len(chunk)
        if size > limit:
            return TOO_BIG
        chunks.append(chunk)
        if not message.get("more_body", False):
            return b"".join(chunks)


def _replay(body: bytes, receive: Receive) -> Receive:
    sent = False

    async def replay() -> Message:
        nonlocal sent
        if not sent:
            sent = True
            return {"type": "http.request", "body": body, "more_body": False}
        return await receive()

    return replay


def _with_headers(send: Send, csp: str) -> Send:
    extra = (*BASE_HEADERS, (b"content-security-policy", csp.encode()))

    async def wrapped(message: Message) -> None:
        if message["type"] == "http.response.start":
            present = {k.lower() for k, _ in message.get("headers", [])}
            message["headers"] = [*message.get("headers", []), *(h for h in extra if h[0] not in present)]
        await send(message)

    return wrapped


async def _reply(send: Send, status: int, code: str, message: str, headers: Any = (), **extra: Any) -> None:
    body = json.dumps(error_body(code, message, **extra)).encode()
    start = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()), *headers]
    if status in (400, 401, 408, 413):  # an unread body is not worth reading: close after the answer
        start.append((b"connection", b"close"))
    await send({"type": "http.response.start", "status": status, "headers": start})
    await send({"type": "http.response.body", "body": body})
