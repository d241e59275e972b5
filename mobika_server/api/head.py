"""What the request guard decides from a request's head alone (Host, token, declared length), and its answer's bytes."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from http import HTTPStatus
from typing import Protocol

from ..auth import Role
from .errors import error_body
from .hosts import HostCheck
from .jsonroute import JSON_MAX_BYTES

API_PREFIX = "/api/"
DOCS_PATHS = ("/docs", "/redoc", "/static-docs/")
KIOSK = "/tablet/"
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
CLOSING = frozenset({400, 401, 408, 413})  # an unread body is not worth reading: close after the answer


class BodyLimits(Protocol):
    """What the guard reads of ``[server]`` at each request (so a test or a reload can change it)."""

    max_body_bytes: int
    public_max_body_bytes: int
    body_timeout: float
    public_body_timeout: float


@dataclass(frozen=True)
class Refusal:
    """An error answer with the project's error shape."""

    status: int
    code: str
    message: str
    headers: tuple[tuple[bytes, bytes], ...] = ()
    details: tuple[dict[str, str], ...] = ()  # each {"field": …, "message": …}

    def body(self) -> bytes:
        extra = {"details": list(self.details)} if self.details else {}
        return json.dumps(error_body(self.code, self.message, **extra)).encode()

    def start_headers(self, body: bytes) -> list[tuple[bytes, bytes]]:
        start = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()), *self.headers]
        if self.status in CLOSING:
            start.append((b"connection", b"close"))
        return start


class HeadCheck:
    """The checks of a request that need only its path, its headers and its token's role: the Host header
    (``[server] allowed_hosts``), a token for every ``/api/`` path but the ``public`` ones, and a declared
    ``Content-Length`` within the body limit. The guard runs them in the app; the connection protocol runs them
    before uvicorn builds the request, so a flood of refused requests costs the loop no ASGI task."""

    def __init__(self, limits: Callable[[], BodyLimits], hosts: HostCheck, public: Iterable[str] = (),
                 frame_src: Iterable[str] = ()) -> None:
        self.limits = limits
        self.hosts = hosts
        self.public = frozenset(public)
        # the kiosk frames the apps' pages from these origins only ([apps] page_origins); every other page none
        origins = " ".join(frame_src)
        self.kiosk_csp = PAGE_CSP + (f"; frame-src {origins}" if origins else "")

    def csp(self, path: str) -> str:
        if path.startswith(DOCS_PATHS):
            return DOCS_CSP
        return self.kiosk_csp if path.startswith(KIOSK) else PAGE_CSP

    def is_public(self, path: str) -> bool:
        """Whether ``path`` is answered without a token (a page, or one of the public API paths)."""
        return not path.startswith(API_PREFIX) or path in self.public

    def host_refusal(self, headers: Mapping[bytes, bytes]) -> Refusal | None:
        host = headers.get(b"host")
        if host is None or self.hosts.allows(host.decode("latin-1")):
            return None
        message = f"Host {host.decode('latin-1')[:100]!r} is not one this robot answers to ([server] allowed_hosts)"
        return Refusal(400, "host_not_allowed", message)

    def refusal(self, path: str, headers: Mapping[bytes, bytes], role: Role | None) -> Refusal | None:
        """The answer an HTTP request gets from its head alone; None if it may go on (to its body, to the app)."""
        refused = self.host_refusal(headers)
        if refused is not None:
            return refused
        public = self.is_public(path)
        if not public and role is None:
            return Refusal(401, "unauthorized", "missing or unknown bearer token", ((b"www-authenticate", b"Bearer"),))
        length = headers.get(b"content-length")
        if length is None:
            return None
        try:
            declared = int(length)
        except ValueError:
            return Refusal(400, "bad_request", "Content-Length is not a number")
        limit, named = body_limit(self.limits(), public, is_json(headers.get(b"content-type")))
        if declared > limit:
            return Refusal(413, "payload_too_large", f"body of {declared} bytes exceeds the limit of {limit} bytes "
                                                     f"({named})")
        return None


def encode_response(refusal: Refusal, csp: str, default_headers: Iterable[tuple[bytes, bytes]] = ()) -> bytes:
    """``refusal`` as HTTP/1.1 bytes with the headers the guard gives every response (and uvicorn's ``date``)."""
    body = refusal.body()
    headers = [*default_headers, *refusal.start_headers(body), *BASE_HEADERS, (b"content-security-policy", csp.encode())]
    status = f"HTTP/1.1 {refusal.status} {HTTPStatus(refusal.status).phrase}\r\n".encode()
    return b"".join([status, *(name + b": " + value + b"\r\n" for name, value in headers), b"\r\n", body])


def body_limit(limits: BodyLimits, public: bool, is_json: bool) -> tuple[int, str]:
    """The most bytes a request's body may have, and which setting says so."""
    limit, named = (
        (limits.public_max_body_bytes, "[server] public_max_body_bytes") if public
        else (limits.max_body_bytes, "[server] max_body_bytes")
    )
    if is_json and JSON_MAX_BYTES < limit:
        return JSON_MAX_BYTES, "JSON bodies"
    return limit, named


def is_json(content_type: bytes | None) -> bool:
    if content_type is None:
        return False  # FastAPI takes a body without a content type as bytes (strict content type), never as JSON
    main = content_type.split(b";")[0].strip().lower()
    return main == b"application/json" or main.endswith(b"+json")
