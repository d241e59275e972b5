"""Connection limits below HTTP: caps per client and in all, read deadlines, shares by role, the read lane."""

from __future__ import annotations

import asyncio
import urllib.parse
from collections import OrderedDict
from collections.abc import Callable, Mapping
from typing import Any, Protocol

import httptools
from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

from ..auth import Role
from .guard import FAST_PATHS
from .head import HeadCheck, encode_response
from .lane import ReadLane

REQUEST_TIMEOUT = b"HTTP/1.1 408 Request Timeout\r\ncontent-length: 0\r\nconnection: close\r\n\r\n"
_SHARE_FULL_BODY = (b'{"error": {"code": "role_share_full", "message": "every connection of this role is answering a '
                    b'request ([server.connection_shares]); retry later"}}')
SHARE_FULL = (b"HTTP/1.1 503 Service Unavailable\r\ncontent-type: application/json\r\nretry-after: 1\r\n"
              b"content-length: %d\r\nconnection: close\r\n\r\n%s" % (len(_SHARE_FULL_BODY), _SHARE_FULL_BODY))


# who a connection has shown itself to be, lowest first: lower roles are evicted first, an operator never
RANKS = (None, Role.GUEST, Role.SENSOR, Role.APP, Role.DETECTOR, Role.TABLET, Role.OPERATOR)
RANK = {role: i for i, role in enumerate(RANKS)}
OPERATOR = RANK[Role.OPERATOR]
OPERATOR_ADDRESSES = 64  # addresses remembered for having shown an operator's token (the least recent forgotten)
# request lines that never wait in the read lane (origin form, as every client sends them): the e-stop's
ESTOP_LINES = tuple(b"POST " + path.encode() for path in sorted(FAST_PATHS))


class Connection(Protocol):
    def closed(self) -> bool: ...
    def evict(self) -> None: ...
    def busy(self) -> bool: ...  # a request is being answered on it


class ConnectionTable:
    """Which connections are open, from which address and for which role, and which may be closed to make room.

    A connection has no role until a request on it carries a token; then it has the highest role it has shown.
    A role below operator holds at most its share of the slots (``shares``, a number of connections): when one
    more of its connections shows its token, that role's least recently used connection with no request being
    answered is closed (a stale one from a tablet that rebooted, say), else the newcomer itself. Closing a connection
    whose client waits for an answer would have it reconnect at once and close another in turn: a churn that
    costs the loop more than the requests do. A new connection over a cap
    is not refused while a connection below operator holds a slot of the same address (per-address cap) or of any
    (total cap): the oldest without a role goes first, then the oldest of the lowest role (sensor, app, detector,
    tablet). So an operator's new connection always gets a slot, and an operator's connections are never closed.
    """

    def __init__(self, max_total: int, max_per_client: int, shares: Mapping[Role, int] | None = None) -> None:
        self.max_total, self.max_per_client = max_total, max_per_client
        self.shares = {RANK[role]: n for role, n in (shares or {}).items() if role is not Role.OPERATOR}
        self._addr: dict[Connection, str] = {}
        self._rank: dict[Connection, int] = {}
        self._by_addr: dict[str, OrderedDict[Connection, None]] = {}
        self._by_rank: list[OrderedDict[Connection, None]] = [OrderedDict() for _ in RANKS]
        self._handed_over: set[Connection] = set()
        self._untrusted: dict[str, int] = {}  # connections without a role yet, per address
        self._operator_addrs: OrderedDict[str, None] = OrderedDict()  # addresses that showed an operator's token
        self.accepted = 0  # connections asyncio accepted and the table was asked to admit
        self.refused = 0
        self.evicted = 0
        self.answered_early = 0  # requests the protocol refused from their head, before uvicorn built them

    def __len__(self) -> int:
        return len(self._addr)

    def rank(self, conn: Connection) -> int | None:
        """The rank of the highest role ``conn`` has shown (0: none yet); None if it holds no slot."""
        return self._rank.get(conn)

    def admissible(self, addr: str) -> bool:
        """Whether a new connection from ``addr`` may be set up at all (asked at accept, before asyncio builds a
        transport): always while the table has room, and from an address that has shown an operator's token;
        when full, only from an address holding fewer than half the average of the connections without a role
        per address that holds any. So a flood from many addresses, reconnecting whatever is closed, is refused
        at accept once it holds its share, instead of closing another of its own connections for each new one
        (which reconnects and closes the next); an address with none or few (a nurse's new browser) still gets
        its slot from the oldest connection without a role. The per-address cap is ``admit``'s: a connection
        over it closes that address's oldest without a role, so an operator gets in even from a flooded address."""
        if len(self._addr) < self.max_total or addr in self._operator_addrs:
            return True
        held = self._untrusted.get(addr, 0)
        return held == 0 or 2 * held * len(self._untrusted) < len(self._by_rank[0])

    def admit(self, conn: Connection, addr: str) -> list[Connection] | None:
        """Register ``conn``; returns the connections to evict for it, or None if it must be refused."""
        self.accepted += 1
        self._purge()
        victims: list[Connection] = []
        same = self._by_addr.get(addr, OrderedDict())
        if len(same) >= self.max_per_client:
            victim = min(same, key=lambda c: self._rank[c], default=None)  # the oldest of the lowest rank
            if victim is None or self._rank[victim] == OPERATOR:
                self.refused += 1
                return None
            victims.append(victim)
            self.release(victim)
        if len(self._addr) >= self.max_total:
            victim = next((next(iter(conns)) for conns in self._by_rank[:OPERATOR] if conns), None)
            if victim is None:
                self.refused += 1
                return None
            victims.append(victim)
            self.release(victim)
        self._addr[conn] = addr
        self._rank[conn] = 0
        self._by_addr.setdefault(addr, OrderedDict())[conn] = None
        self._by_rank[0][conn] = None
        self._untrusted[addr] = self._untrusted.get(addr, 0) + 1
        self.evicted += len(victims)
        return victims

    def assign(self, conn: Connection, role: Role | None) -> list[Connection]:
        """``conn`` sent a request with a ``role`` token (None: none or unknown); returns the connections to evict
        so that the role keeps to its share (its oldest)."""
        rank = RANK[role]
        old = self._rank.get(conn)
        if old is None:
            return []
        if rank <= old:
            self._by_rank[old].move_to_end(conn)  # the role's order is least recently used first
            return []
        del self._by_rank[old][conn]
        self._by_rank[rank][conn] = None
        self._rank[conn] = rank
        if old == 0:
            self._uncount(self._addr[conn])
        if rank == OPERATOR:
            self._remember_operator(self._addr[conn])
        same_role = self._by_rank[rank]
        victims = []
        while rank in self.shares and len(same_role) > self.shares[rank]:
            victim = next((c for c in same_role if c is not conn and not c.busy()), conn)
            victims.append(victim)
            self.release(victim)
            if victim is conn:
                break
        self.evicted += len(victims)
        return victims

    def hand_over(self, conn: Connection) -> None:
        """``conn`` became a WebSocket: its slot is freed when a later admission finds it closed."""
        if conn in self._addr:
            self._handed_over.add(conn)

    def release(self, conn: Connection) -> None:
        addr = self._addr.pop(conn, None)
        if addr is None:
            return
        rank = self._rank.pop(conn)
        self._by_rank[rank].pop(conn, None)
        if rank == 0:
            self._uncount(addr)
        self._handed_over.discard(conn)
        same = self._by_addr[addr]
        same.pop(conn, None)
        if not same:
            del self._by_addr[addr]

    def _uncount(self, addr: str) -> None:
        left = self._untrusted[addr] - 1
        if left:
            self._untrusted[addr] = left
        else:
            del self._untrusted[addr]

    def _remember_operator(self, addr: str) -> None:
        self._operator_addrs[addr] = None
        self._operator_addrs.move_to_end(addr)
        if len(self._operator_addrs) > OPERATOR_ADDRESSES:
            self._operator_addrs.popitem(last=False)

    def _purge(self) -> None:
        """Forget WebSockets that closed since (their protocol no longer tells us)."""
        for conn in [c for c in self._handed_over if c.closed()]:
            self.release(conn)

    def stats(self) -> dict[str, Any]:
        return {
            "open": len(self._addr),
            "untrusted": len(self._by_rank[0]),
            "by_role": {role.value: len(self._by_rank[RANK[role]]) for role in RANKS[1:]},
            "clients": len(self._by_addr),
            "accepted": self.accepted,
            "refused": self.refused,
            "evicted": self.evicted,
            "answered_early": self.answered_early,
        }


def role_shares(max_total: int, shares: Mapping[str, float]) -> dict[Role, int]:
    """Each role's share of ``max_total`` slots as a number of connections (at least one)."""
    return {Role(name): max(1, int(max_total * share)) for name, share in shares.items()}


def may_be_estop(data: bytes) -> bool:
    """Whether ``data``, the first bytes of a request, are (or may still become) an e-stop's request line."""
    head = data[:40].lstrip(b"\r\n")
    for line in ESTOP_LINES:
        if len(head) <= len(line):
            if line.startswith(head):
                return True
        elif head.startswith(line) and head[len(line):len(line) + 1] in (b" ", b"?"):
            return True
    return False


def deferrable(rank: int | None, served: int, in_message: bool, data: bytes) -> bool:
    """Whether bytes a connection sent may wait in the read lane: only the start of a request, on a kept-alive
    connection (``served`` requests before) that has not shown an operator's token, and never what may be an
    e-stop. A new connection's first request is read at once (asyncio accepts ``accept_batch`` a turn), so an
    operator whose connection was closed is never queued behind a burst; nor is a body already under way, whose
    deadline and limit the guard keeps."""
    if served == 0 or in_message or rank is None or rank == OPERATOR:
        return False
    return not may_be_estop(data)


def guarded_protocol(
    table: ConnectionTable, header_timeout: float, body_timeout: float, role_of: Callable[[str], Role | None],
    read_lane: ReadLane | None = None, head: HeadCheck | None = None,
) -> type[HttpToolsProtocol]:
    """uvicorn's httptools protocol with the table's admission, read deadlines (header and body) and, given a
    ``read_lane``, the parsing of kept-alive connections below operator deferred to its per-turn budget. Given the
    request guard's ``head`` checks, a request they refuse (a Host not allowed, no token, a declared body over the
    limit) is answered and closed from its head, before uvicorn builds its scope and starts a task for the app: the
    guard would give the same answer, at the cost of a trip through the whole ASGI stack."""

    class GuardedHttpProtocol(HttpToolsProtocol):
        _deadline: asyncio.TimerHandle | None = None
        _upgraded = False
        _refused = False  # answered 503 and closing: the rest of what the client sent is ignored
        _pending: bytes | None = None  # bytes waiting in the read lane
        _arrived = 0.0  # when they came (loop time): the header deadline runs from then
        _lane_paused = False  # reading paused while they wait (the kernel holds what follows)
        _armed_on_arrival = False
        _in_message = False
        _served = 0  # requests whose headers were read on this connection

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
            self._pending = None
            if read_lane is not None:
                read_lane.forget(self)
            table.release(self)
            super().connection_lost(exc)
            _free_without_gc(transport)

        def closed(self) -> bool:
            return self.transport is None or self.transport.is_closing()

        def busy(self) -> bool:
            return self.cycle is not None and not self.cycle.response_complete

        def evict(self) -> None:
            self._disarm()
            if self.transport is not None:
                self.transport.abort()

        def data_received(self, data: bytes) -> None:
            if self._pending is not None:  # (not while paused; kept in order should a transport deliver more)
                self._pending += data
                return
            if read_lane is None or self._refused or not deferrable(
                table.rank(self), self._served, self._in_message, data
            ):
                super().data_received(data)
                return
            self._pending, self._arrived = data, self.loop.time()
            self._unset_keepalive_if_required()  # the client did send in time
            if self.transport.is_reading():
                self.transport.pause_reading()
                self._lane_paused = True
            read_lane.defer(self)

        def read_deferred(self) -> None:
            """The read lane's turn came: parse the bytes that waited, then read on."""
            data, self._pending = self._pending, None
            if data is None or self.parser is None or self.closed():
                return
            self._arm(header_timeout, self._arrived)  # past already if it waited that long: then 408 next turn
            self._armed_on_arrival = True
            super().data_received(data)
            self._armed_on_arrival = False
            if self._lane_paused:
                self._lane_paused = False
                if not self.flow.read_paused:  # uvicorn pauses too (a pipelined request, a large body)
                    self.transport.resume_reading()

        def on_message_begin(self) -> None:
            super().on_message_begin()
            self._in_message = True
            if self._armed_on_arrival:
                self._armed_on_arrival = False
            elif not self._refused:
                self._arm(header_timeout)

        def on_headers_complete(self) -> None:
            self._served += 1
            if self._refused:
                return
            token = _bearer(self.headers)
            role = role_of(token) if token else None
            victims = table.assign(self, role)
            for victim in victims:
                if victim is not self:
                    victim.evict()
            if self in victims:  # its role's share is full of connections being answered: this one goes
                self._answer_and_close(SHARE_FULL)
                return
            if head is not None and self._refused_from_head(head, role):
                table.answered_early += 1
                return
            super().on_headers_complete()
            if self.parser is not None and self._expects_body():
                self._arm(body_timeout)
            else:
                self._disarm()

        def _refused_from_head(self, check: HeadCheck, role: Role | None) -> bool:
            """Answer the guard's refusal of this request's head, if it has one, and close; whether it did. Not for
            an upgrade (the guard checks a WebSocket's handshake) nor while an earlier request's answer is under way
            (pipelined: its answer comes first)."""
            if self.parser.should_upgrade() or (self.cycle is not None and not self.cycle.response_complete):
                return False
            path = httptools.parse_url(self.url).path.decode("ascii")
            if "%" in path:
                path = urllib.parse.unquote(path)
            refused = check.refusal(path, dict(self.headers), role)
            if refused is None:
                return False
            self._answer_and_close(encode_response(refused, check.csp(path), self.server_state.default_headers))
            return True

        def _answer_and_close(self, data: bytes) -> None:
            """Write a whole answer and close: the rest of what the client sent is ignored."""
            self._refused = True
            self._disarm()
            self.transport.write(data)
            self.transport.close()

        def on_body(self, body: bytes) -> None:
            if not self._refused:
                super().on_body(body)

        def on_message_complete(self) -> None:
            self._in_message = False
            self._disarm()
            if not self._refused:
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

        def _arm(self, seconds: float, since: float | None = None) -> None:
            self._disarm()
            self._deadline = self.loop.call_at((self.loop.time() if since is None else since) + seconds,
                                               self._timed_out)

        def _disarm(self) -> None:
            if self._deadline is not None:
                self._deadline.cancel()
                self._deadline = None

        def _timed_out(self) -> None:
            self._deadline = None
            if self.transport is None or self.transport.is_closing() or self._upgraded:
                return
            cycle = self.cycle  # the request's, or (a new one half-sent) the last one's, answered
            if cycle is None or not cycle.response_started or (cycle.response_complete and self._in_message):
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
