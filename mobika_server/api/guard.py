"""ASGI middleware in front of every route: the token before the body, a body limit while reading, safe headers."""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Iterable

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from ..auth import Role
from .head import BASE_HEADERS, BodyLimits, HeadCheck, Refusal, body_limit, is_json
from .hosts import HostCheck
from .jsonroute import json_problem
from .lane import SlowLane

TOO_BIG = object()  # what _read_body returns for a body over the limit
FAST_PATHS = frozenset({"/api/v1/stop"})  # never in the slow lane, whoever sends them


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
        limits: Callable[[], BodyLimits] | None = None,
        hosts: HostCheck | None = None,
        public: Iterable[str] = (),
        lane: SlowLane | None = None,
        frame_src: Iterable[str] = (),
        head: HeadCheck | None = None,
    ) -> None:
        """``head`` (the one the connection protocol shares) or else ``limits``, ``hosts``, ``public`` and
        ``frame_src`` (see ``HeadCheck``) say what is checked."""
        self.app = app
        if head is None:
            if limits is None or hosts is None:
                raise ValueError("RequestGuard needs a HeadCheck or the limits and hosts to build one")
            head = HeadCheck(limits, hosts, public, frame_src)
        self.head = head
        self.role_of = role_of
        self.lane = lane or SlowLane()

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = dict(scope["headers"])
        if scope["type"] == "websocket":
            refused = self.head.host_refusal(headers)
            if refused is not None:  # before the handshake is accepted: an HTTP 403
                await send({"type": "websocket.close", "code": 1008, "reason": "Host not allowed"})
                return
            await self.app(scope, receive, send)
            return
        path: str = scope["path"]
        send = _with_headers(send, self.head.csp(path))
        role = self._role(headers.get(b"authorization", b""))
        refused = self.head.refusal(path, headers, role)
        if refused is not None:
            await _reply(send, refused)
            return
        slow = role is not Role.OPERATOR and path not in FAST_PATHS
        limits = self.head.limits()
        public = self.head.is_public(path)
        limit, named = body_limit(limits, public, is_json(headers.get(b"content-type")))
        if b"content-length" not in headers and b"transfer-encoding" not in headers:
            if slow:
                await self.lane.enter()
            await self.app(scope, receive, send)
            return
        timeout = limits.public_body_timeout if public else limits.body_timeout
        try:
            async with asyncio.timeout(timeout):
                body = await _read_body(receive, limit)
        except TimeoutError:
            await _reply(send, Refusal(408, "request_timeout", f"the body did not arrive within {timeout:g} s"))
            return
        if body is None:  # the client went away
            return
        if not isinstance(body, bytes):  # TOO_BIG
            await _reply(send, Refusal(413, "payload_too_large", f"body exceeds the limit of {limit} bytes ({named})"))
            return
        problem = json_problem(body) if body and is_json(headers.get(b"content-type")) else None
        if problem is not None:
            details = ({"field": "body", "message": problem},)
            await _reply(send, Refusal(422, "invalid_request", problem, details=details))
            return
        if slow:
            await self.lane.enter()
        await self.app(scope, _replay(body, receive), send)

    def _role(self, header: bytes) -> Role | None:
        """The role of the request's bearer token; None without one or for an unknown one."""
        scheme, _, token = header.decode("latin-1").partition(" ")
        token = token.strip()
        return self.role_of(token) if scheme.lower() == "bearer" and token else None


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


async def _reply(send: Send, refusal: Refusal) -> None:
    body = refusal.body()
    await send({"type": "http.response.start", "status": refusal.status, "headers": refusal.start_headers(body)})
    await send({"type": "http.response.body", "body": body})
