"""One keep-alive HTTP/1.1 connection to a webhook endpoint (the standard library's http.client): POST, read the answer."""

from __future__ import annotations

import base64
import codecs
import http.client
import select
import socket
import ssl
import threading
from dataclasses import dataclass
from urllib.parse import quote, unquote, urlsplit

MAX_BODY = 64 * 1024  # [bytes] of a response read; a longer one is cut and its connection closed
# a kept-alive connection the server closed between the check before sending and the answer
STALE = (ConnectionResetError, ConnectionAbortedError, BrokenPipeError, ssl.SSLEOFError, ssl.SSLZeroReturnError)
SAFE = "/%:@!$&'()*+,;=~-._?"  # characters of a path and query sent as they are (RFC 3986); others percent-encoded


class PostError(Exception):
    """A request that got no HTTP answer (refused, reset, timed out, bad TLS, not HTTP); the text says which."""


@dataclass(frozen=True)
class Endpoint:
    """Where a webhook URL points: ``target`` is the path with the query (no fragment), percent-encoded; ``auth`` a
    Basic ``Authorization`` value from the URL's userinfo, as browsers and HTTP clients send it."""

    https: bool
    host: str
    port: int
    target: str
    auth: str | None


@dataclass(frozen=True)
class Answer:
    status: int
    text: str  # the body, decoded by its charset (UTF-8 if none), cut at MAX_BODY bytes
    retry_after: str | None


def parse_endpoint(url: str) -> Endpoint:
    """The endpoint of an ``http://`` or ``https://`` URL; ValueError naming what is wrong."""
    parts = urlsplit(url)
    scheme = parts.scheme.lower()
    if scheme not in ("http", "https"):
        raise ValueError("must be an http:// or https:// URL")
    if not parts.hostname:
        raise ValueError("has no host")
    if parts.port == 0:  # parts.port raises ValueError if it is not a number from 0 to 65535
        raise ValueError("port 0 is not a port to connect to")
    port = parts.port or (443 if scheme == "https" else 80)
    auth = None
    if parts.username is not None:
        pair = f"{unquote(parts.username)}:{unquote(parts.password or '')}".encode()
        auth = "Basic " + base64.b64encode(pair).decode("ascii")
    target = quote(parts.path or "/", safe=SAFE) + (f"?{quote(parts.query, safe=SAFE)}" if parts.query else "")
    return Endpoint(scheme == "https", parts.hostname, port, target, auth)


def _charset(content_type: str | None) -> str:
    """The text encoding a Content-Type names, if Python has it (not base64, zlib, ...); else UTF-8."""
    for param in (content_type or "").split(";")[1:]:
        name, _, value = param.strip().partition("=")
        if name.lower() == "charset" and value:
            try:
                info = codecs.lookup(value.strip('"'))
            except LookupError:
                break
            return info.name if getattr(info, "_is_text_encoding", True) else "utf-8"
    return "utf-8"


def _decode(data: bytes, content_type: str | None) -> str:
    try:
        return data.decode(_charset(content_type), errors="replace")
    except (LookupError, UnicodeError):  # an encoding that refuses even with errors="replace" (idna, undefined)
        return data.decode("utf-8", errors="replace")


def _closed_by_peer(sock: socket.socket) -> bool:
    """An idle kept-alive socket with something to read: the server closed it (or broke the protocol)."""
    try:
        readable, _, _ = select.select([sock], [], [], 0.0)
    except (OSError, ValueError):
        return True
    return bool(readable)


class Connection:
    """One endpoint's connection, owned by one worker thread: opened at the first POST, kept alive between POSTs,
    opened afresh when the server has closed it while idle (checked before sending; if it closes between that check
    and the answer, the request is sent once more on a new connection, never a first request: receivers deduplicate
    by webhook-id)."""

    def __init__(self, endpoint: Endpoint, timeout: float, user_agent: str, context: ssl.SSLContext | None) -> None:
        self.endpoint, self.timeout, self.user_agent, self.context = endpoint, timeout, user_agent, context
        self._conn: http.client.HTTPConnection | None = None
        self._lock = threading.Lock()  # _conn between the worker and close() from another thread
        self._closed = False

    def _open(self) -> http.client.HTTPConnection:
        e = self.endpoint
        if e.https:
            conn: http.client.HTTPConnection = http.client.HTTPSConnection(
                e.host, e.port, timeout=self.timeout, context=self.context)
        else:
            conn = http.client.HTTPConnection(e.host, e.port, timeout=self.timeout)
        conn.auto_open = 0  # connected here, never behind the owner's back (after a close() from another thread)
        return conn

    def _current(self) -> tuple[http.client.HTTPConnection, bool]:
        """The connection to send on and whether it carried a request before; a closed or stale one replaced."""
        with self._lock:
            if self._closed:
                raise PostError("the connection is closed")
            conn = self._conn
            reused = conn is not None and conn.sock is not None
            if reused and _closed_by_peer(conn.sock):
                conn.close()
                reused = False
            if not reused:
                conn = self._conn = self._open()
        if conn.sock is None:
            conn.connect()
        return conn, reused

    def post(self, body: bytes, headers: dict[str, str]) -> Answer:
        """POST ``body``; the answer whatever its status, PostError if there is none."""
        hdrs = {"user-agent": self.user_agent, **headers}
        if self.endpoint.auth is not None:
            hdrs["authorization"] = self.endpoint.auth
        try:
            conn, reused = self._current()
            try:
                return self._exchange(conn, body, hdrs)
            except STALE:
                if not reused:
                    raise
                self._drop(conn)
                conn, _ = self._current()
                return self._exchange(conn, body, hdrs)
        except http.client.InvalidURL as err:
            self.close(final=False)
            raise PostError("InvalidURL: the URL's host or path cannot be sent") from err
        except (OSError, http.client.HTTPException, UnicodeError) as err:
            self.close(final=False)
            raise PostError(f"{type(err).__name__}: {err}") from err

    def _exchange(self, conn: http.client.HTTPConnection, body: bytes, hdrs: dict[str, str]) -> Answer:
        conn.request("POST", self.endpoint.target, body=body, headers=hdrs)
        response = conn.getresponse()
        if response.status < 200:  # an interim answer (103 Early Hints): the final one is not read here
            self._drop(conn)
            raise http.client.HTTPException(f"interim answer {response.status} {response.reason}")
        data = b""
        try:
            while not response.isclosed() and len(data) <= MAX_BODY:
                more = response.read(MAX_BODY + 1 - len(data))
                if not more:
                    break
                data += more
        except (OSError, http.client.HTTPException):  # the status came: that is the answer, its body cut short
            self._drop(conn)
        if len(data) > MAX_BODY or not response.isclosed():
            self._drop(conn)  # the rest of a long answer is not read: the connection cannot carry another request
        ctype = response.getheader("content-type")
        return Answer(response.status, _decode(data[:MAX_BODY], ctype), response.getheader("retry-after"))

    def _drop(self, conn: http.client.HTTPConnection) -> None:
        """Close ``conn``; the next request opens a new connection."""
        with self._lock:
            if self._conn is conn:
                self._conn = None
        conn.close()

    def close(self, final: bool = True) -> None:
        """Close the connection, from any thread: a request waiting on it fails at once with PostError; ``final``:
        no request is sent on this object again."""
        with self._lock:
            self._closed = self._closed or final
            conn, self._conn = self._conn, None
        if conn is None:
            return
        if conn.sock is not None:
            try:
                conn.sock.shutdown(socket.SHUT_RDWR)  # wakes a worker blocked reading the answer
            except OSError:
                pass
        conn.close()
