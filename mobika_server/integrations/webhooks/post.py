"""One keep-alive HTTP/1.1 connection to a webhook endpoint (the standard library's http.client): POST, read the answer."""

from __future__ import annotations

import base64
import codecs
import http.client
import ssl
from dataclasses import dataclass
from urllib.parse import unquote, urlsplit

MAX_BODY = 64 * 1024  # [bytes] of a response read; a longer one is cut and its connection closed
STALE = (ConnectionResetError, ConnectionAbortedError, BrokenPipeError)  # a kept-alive connection the server closed


class PostError(Exception):
    """A request that got no HTTP answer (refused, reset, timed out, bad TLS, not HTTP); the text says which."""


@dataclass(frozen=True)
class Endpoint:
    """Where a webhook URL points: ``target`` is the path with the query (no fragment), ``auth`` a Basic
    ``Authorization`` value from the URL's userinfo, as browsers and HTTP clients send it."""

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
    if parts.scheme not in ("http", "https"):
        raise ValueError("must be an http:// or https:// URL")
    if not parts.hostname:
        raise ValueError("has no host")
    port = parts.port or (443 if parts.scheme == "https" else 80)  # parts.port raises ValueError if not a number
    auth = None
    if parts.username is not None:
        pair = f"{unquote(parts.username)}:{unquote(parts.password or '')}".encode()
        auth = "Basic " + base64.b64encode(pair).decode("ascii")
    target = (parts.path or "/") + (f"?{parts.query}" if parts.query else "")
    return Endpoint(parts.scheme == "https", parts.hostname, port, target, auth)


def _charset(content_type: str | None) -> str:
    """The charset a Content-Type names, if Python knows it; else UTF-8."""
    for param in (content_type or "").split(";")[1:]:
        name, _, value = param.strip().partition("=")
        if name.lower() == "charset" and value:
            try:
                return codecs.lookup(value.strip('"')).name
            except LookupError:
                break
    return "utf-8"


class Connection:
    """One endpoint's connection, owned by one thread: opened at the first POST, kept alive between POSTs, opened
    afresh when the server closed it while idle (the request sent again once: it never reached the server)."""

    def __init__(self, endpoint: Endpoint, timeout: float, user_agent: str, context: ssl.SSLContext | None) -> None:
        self.endpoint, self.timeout, self.user_agent, self.context = endpoint, timeout, user_agent, context
        self._conn: http.client.HTTPConnection | None = None

    def _open(self) -> http.client.HTTPConnection:
        e = self.endpoint
        if e.https:
            return http.client.HTTPSConnection(e.host, e.port, timeout=self.timeout, context=self.context)
        return http.client.HTTPConnection(e.host, e.port, timeout=self.timeout)

    def post(self, body: bytes, headers: dict[str, str]) -> Answer:
        """POST ``body``; the answer whatever its status, PostError if there is none."""
        hdrs = {"user-agent": self.user_agent, **headers}
        if self.endpoint.auth is not None:
            hdrs["authorization"] = self.endpoint.auth
        reused = self._conn is not None and self._conn.sock is not None  # open since an earlier answer
        try:
            try:
                return self._exchange(body, hdrs)
            except STALE:
                if not reused:
                    raise
                self.close()
                return self._exchange(body, hdrs)
        except (OSError, http.client.HTTPException, UnicodeError) as err:
            self.close()
            raise PostError(f"{type(err).__name__}: {err}") from err

    def _exchange(self, body: bytes, hdrs: dict[str, str]) -> Answer:
        conn = self._conn
        if conn is None:
            conn = self._conn = self._open()
        conn.request("POST", self.endpoint.target, body=body, headers=hdrs)
        response = conn.getresponse()
        data = response.read(MAX_BODY + 1)
        while not response.isclosed() and len(data) <= MAX_BODY:
            more = response.read(MAX_BODY + 1 - len(data))
            if not more:
                break
            data += more
        if len(data) > MAX_BODY or not response.isclosed():
            self.close()  # the rest of a long answer is not read: the connection cannot carry another request
        text = data[:MAX_BODY].decode(_charset(response.getheader("content-type")), errors="replace")
        return Answer(response.status, text, response.getheader("retry-after"))

    def close(self) -> None:
        """Close the connection (from any thread: a request on it then fails with PostError)."""
        conn, self._conn = self._conn, None
        if conn is not None:
            conn.close()
