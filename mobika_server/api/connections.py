"""Connection limits below HTTP: caps per client and in all, read deadlines, room kept for trusted clients."""

from __future__ import annotations

import asyncio
from collections import OrderedDict
from collections.abc import Callable
from typing import Any, Protocol

from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

REQUEST_TIMEOUT = b"HTTP/1.1 408 Request Timeout\r\ncontent-length: 0\r\nconnection: close\r\n\r\n"


class Connection(Protocol):
    def closed(self) -> bool: ...
    def evict(self) -> None: ...


class ConnectionTable:
    """Which connections are open, from which address, and which of them may be closed to make room.

    A new connection over a cap is not refused while an *untrusted* one (no request with an operator, tablet or
    detector token yet) holds a slot: the oldest untrusted connection of the same address (per-address cap) or of
    any address (total cap) is evicted instead. So idle or half-sent connections cannot lock out a client with a
    valid token, while a client's trusted connections are never closed to make room.
    """

    def __init__(self, max_total: int, max_per_client: int) -> None:
        self.max_total, self.max_per_client = max_total, max_per_client
        self._addr: dict[Connection, str] = {}
        self._by_addr: dict[str, OrderedDict[Connection, None]] = {}
        self._untrusted: OrderedDict[Connection, None] = OrderedDict()
        self._handed_over: set[Connection] = set()
        self.refused = 0
        self.evicted = 0

    def __len__(self) -> int:
        return len(self._addr)

    def admit(self, conn: Connection, addr: str) -> list[Connection] | None:
        """Register ``conn``; returns the connections to evict for it, or None if it must be refused."""
        self._purge()
        victims: list[Connection] = []
        same = self._by_addr.get(addr, OrderedDict())
        if len(same) >= self.max_per_client:
            victim = next((c for c in same if c in self._untrusted), None)
            if victim is None:
                self.refused += 1
                return None
            victims.append(victim)
            self.release(victim)
        if len(self._addr) >= self.max_total:
            victim = next(iter(self._untrusted), None)
            if victim is None:
                self.refused += 1
                return None
            victims.append(victim)
            self.release(victim)
        self._addr[conn] = addr
        self._by_addr.setdefault(addr, OrderedDict())[conn] = None
        self._untrusted[conn] = None
        self.evicted += len(victims)
        return victims

    def trust(self, conn: Connection) -> None:
        self._untrusted.pop(conn, None)

    def hand_over(self, conn: Connection) -> None:
        """``conn`` became a WebSocket: its slot is freed when a later admission finds it closed."""
        if conn in self._addr:
            self._handed_over.add(conn)

    def release(self, conn: Connection) -> None:
        addr = self._addr.pop(conn, None)
        if addr is None:
            return
        self._untrusted.pop(conn, None)
        self._handed_over.discard(conn)
        same = self._by_addr[addr]
        same.pop(conn, None)
        if not same:
            del self._by_addr[addr]

    def _purge(self) -> None:
        """Forget WebSockets that closed since (their protocol no longer tells us)."""
        for conn in [c for c in self._handed_over if c.closed()]:
            self.release(conn)

    def stats(self) -> dict[str, Any]:
        return {
            "open": len(self._addr),
            "untrusted": len(self._untrusted),
            "clients": len(self._by_addr),
            "refused": self.refused,
            "evicted": self.evicted,
        }


def guarded_protocol(
    table: ConnectionTable, header_timeout: float, body_timeout: float, trusted: Callable[[str], bool]
) -> type[HttpToolsProtocol]:
    """uvicorn's httptools protocol with the table's admission and read deadlines (header and body)."""

    class GuardedHttpProtocol(HttpToolsProtocol):
        _deadline: asyncio.TimerHandle | None = None
        _upgraded = False

        def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
            super().connection_made(transport)
            victims = table.admit(self, self.client[0] if self.client else "local")
            if victims is None:
                transport.abort()
                return
            for victim in victims:
                victim.evict()
            self._arm(header_timeout)

        def connection_lost(self, exc: Exception | None) -> None:
            transport = self.transport
            self._disarm()
            table.release(self)
            super().connection_lost(exc)
            _free_without_gc(transport)

        def closed(self) -> bool:
            return self.transport is None or self.transport.is_closing()

        def evict(self) -> None:
            self._disarm()
            if self.transport is not None:
                self.transport.abort()

        def on_message_begin(self) -> None:
            super().on_message_begin()
            self._arm(header_timeout)

        def on_headers_complete(self) -> None:
            token = _bearer(self.headers)
            if token and trusted(token):
                table.trust(self)
            super().on_headers_complete()
            if self.parser is not None and self._expects_body():
                self._arm(body_timeout)
            else:
                self._disarm()

        def on_message_complete(self) -> None:
            self._disarm()
            super().on_message_complete()

        def handle_websocket_upgrade(self) -> None:
            self._disarm()
            self._upgraded = True
            table.hand_over(self)
            super().handle_websocket_upgrade()

        def _expects_body(self) -> bool:
            for name, value in self.headers:
                if name == b"transfer-encoding" or (name == b"content-length" and value.strip() != b"0"):
                    return True
            return False

        def _arm(self, seconds: float) -> None:
            self._disarm()
            self._deadline = self.loop.call_later(seconds, self._timed_out)

        def _disarm(self) -> None:
            if self._deadline is not None:
                self._deadline.cancel()
                self._deadline = None

        def _timed_out(self) -> None:
            self._deadline = None
            if self.transport is None or self.transport.is_closing() or self._upgraded:
                return
            if self.cycle is None or not self.cycle.response_started:
                self.transport.write(REQUEST_TIMEOUT)
            self.transport.close()

    return GuardedHttpProtocol


def _free_without_gc(transport: asyncio.BaseTransport | None) -> None:
    """Break the reference cycle CPython 3.11's selector transport keeps to itself (``_read_ready_cb`` is one of its
    own bound methods), so a closed connection is freed at once instead of by the cyclic collector: under a flood of
    connections those collections took 3–16 ms of loop time each, several times a second."""
    if transport is not None and hasattr(transport, "_read_ready_cb"):
        transport._read_ready_cb = None


def _bearer(headers: list[tuple[bytes, bytes]]) -> str | None:
    for name, value in headers:
        if name == b"authorization":
            scheme, _, token = value.decode("latin-1").partition(" ")
            return token.strip() if scheme.lower() == "bearer" else None
    return None
