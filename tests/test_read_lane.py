"""The read lane: kept-alive connections below operator are parsed a few per loop turn; an e-stop never waits."""

from __future__ import annotations

import asyncio
import socket

import pytest
import uvicorn
import uvicorn.server
from conftest import TOKENS

from mobika_server.api.connections import ConnectionTable, deferrable, guarded_protocol, may_be_estop
from mobika_server.api.lane import ReadLane
from mobika_server.auth import Role

ROLE_OF = {token: Role(role) for role, token in TOKENS.items() if role in ("operator", "tablet", "detector")}.get
RANK_TABLET, RANK_OPERATOR = 5, 6


def _request(role: str | None, method: str = "GET", path: str = "/api/v1/status") -> bytes:
    auth = b"" if role is None else b"Authorization: Bearer " + TOKENS[role].encode() + b"\r\n"
    body = b"{}" if method == "POST" else b""
    length = b"Content-Length: %d\r\n" % len(body) if body else b""
    return b"%s %s HTTP/1.1\r\nHost: localhost\r\n%s%s\r\n%s" % (method.encode(), path.encode(), auth, length, body)


@pytest.mark.parametrize("data, expected", [
    (b"POST /api/v1/stop HTTP/1.1\r\n", True),
    (b"POST /api/v1/stop?x=1 HTTP/1.1\r\n", True),
    (b"\r\nPOST /api/v1/stop HTTP/1.1\r\n", True),
    (b"POST /api/v1/st", True),  # the rest is still to come: it may be the e-stop
    (b"P", True),
    (b"POST /api/v1/stop/release HTTP/1.1\r\n", False),
    (b"POST /api/v1/stopx HTTP/1.1\r\n", False),
    (b"GET /api/v1/stop HTTP/1.1\r\n", False),
    (b"GET /api/v1/status HTTP/1.1\r\n", False),
])
def test_what_may_be_an_e_stop_is_recognised_from_its_first_bytes(data, expected):
    assert may_be_estop(data) is expected


def test_only_a_new_request_on_a_kept_alive_connection_below_operator_is_deferred():
    status = _request("tablet")
    assert deferrable(RANK_TABLET, 1, False, status)
    assert deferrable(0, 3, False, status)  # kept alive without a token (pages, pairing): deferred too
    assert not deferrable(RANK_TABLET, 0, False, status)  # a new connection's first request: read at once
    assert not deferrable(0, 0, False, status)
    assert not deferrable(RANK_OPERATOR, 5, False, status)
    assert not deferrable(RANK_TABLET, 1, True, b"rest of a body")  # a request under way: its deadlines run
    assert not deferrable(None, 1, False, status)  # no longer in the table
    assert not deferrable(RANK_TABLET, 1, False, _request("tablet", "POST", "/api/v1/stop"))


class _Waiting:
    def __init__(self, name: str, log: list[str]) -> None:
        self.name, self.log = name, log

    def read_deferred(self) -> None:
        self.log.append(self.name)


def test_the_lane_parses_the_oldest_few_per_turn_and_each_connection_once():
    scheduled, log = [], []
    lane = ReadLane(3, schedule=scheduled.append)
    conns = [_Waiting(f"c{i}", log) for i in range(8)]
    for conn in conns:
        lane.defer(conn)
    lane.defer(conns[0])  # deferred again while it waits: still once, in its first place
    lane.forget(conns[2])  # closed meanwhile
    assert len(scheduled) == 1 and len(lane) == 7 and lane.most_waiting == 8
    turns = 0
    while scheduled:
        scheduled.pop(0)()
        turns += 1
        assert len(log) <= 3 * turns
    assert log == ["c0", "c1", "c3", "c4", "c5", "c6", "c7"] and turns == 3
    assert lane.deferred == 8 and len(lane) == 0
    with pytest.raises(ValueError):
        ReadLane(0)


class _Transport(asyncio.Transport):
    """What the protocol needs of a socket transport; what it writes is kept."""

    def __init__(self, port: int) -> None:
        super().__init__()
        self.port, self.written, self.closing, self.reading = port, bytearray(), False, True

    def get_extra_info(self, name, default=None):
        return {"sockname": ("127.0.0.1", 8000), "peername": ("127.0.0.2", self.port)}.get(name, default)

    def write(self, data) -> None:
        self.written += data

    def close(self) -> None:
        self.closing = True

    def abort(self) -> None:
        self.closing = True

    def is_closing(self) -> bool:
        return self.closing

    def is_reading(self) -> bool:
        return self.reading and not self.closing

    def pause_reading(self) -> None:
        self.reading = False

    def resume_reading(self) -> None:
        self.reading = True


class _Harness:
    """Guarded protocols on fake transports: ``handled`` lists (path, role, headers parsed so far) as the app is
    called; ``turns`` counts turns of the event loop."""

    def __init__(self, per_turn: int, header_timeout: float = 10.0) -> None:
        self.lane = ReadLane(per_turn)
        self.table = ConnectionTable(512, 512)
        self.parsed: list[str] = []
        self.handled: list[tuple[str, str, int, int]] = []
        self.turns = 0
        harness = self
        base = guarded_protocol(self.table, header_timeout, 10.0, ROLE_OF, self.lane)

        class Counting(base):  # type: ignore[misc, valid-type]
            def on_headers_complete(self) -> None:
                harness.parsed.append(_role(self.headers))
                super().on_headers_complete()

        async def app(scope, receive, send) -> None:
            harness.handled.append((scope["path"], _role(scope["headers"]), len(harness.parsed), harness.turns))
            await send({"type": "http.response.start", "status": 200, "headers": [(b"content-length", b"2")]})
            await send({"type": "http.response.body", "body": b"{}"})

        self.config = uvicorn.Config(app, log_config=None, lifespan="off")
        self.config.load()
        self.state = uvicorn.server.ServerState()
        self.protocol = Counting

    def connect(self, port: int):
        proto = self.protocol(config=self.config, server_state=self.state, app_state={})
        proto.connection_made(_Transport(port))
        return proto

    async def ticking(self, stop: asyncio.Event) -> None:
        while not stop.is_set():
            self.turns += 1
            await asyncio.sleep(0)

    async def settle(self) -> None:
        for _ in range(200):
            await asyncio.sleep(0)


def _role(headers) -> str:
    token = dict(headers).get(b"authorization", b"Bearer -").split(b" ")[1].decode()
    role = ROLE_OF(token)
    return "none" if role is None else role.value


def test_a_burst_of_kept_alive_tablet_requests_cannot_delay_an_operators_stop_beyond_the_lane_budget():
    """All bytes arrive in one turn (one select): 64 tablet requests on kept-alive connections, then the operator's
    POST /stop. Before the stop is answered at most one turn's budget of tablet requests is parsed, not all 64."""

    async def main() -> tuple[_Harness, list, list]:
        h, stop = _Harness(per_turn=2), asyncio.Event()
        ticker = asyncio.create_task(h.ticking(stop))
        tablets = [h.connect(1000 + i) for i in range(64)]
        operator = h.connect(999)
        for conn in tablets:
            conn.data_received(_request("tablet"))
        operator.data_received(_request("operator"))
        await h.settle()  # every connection is kept alive now, with its role known
        h.parsed.clear()
        h.handled.clear()
        before = h.turns
        for conn in tablets:  # one turn of the loop: what a select() that found all 65 sockets readable runs
            conn.data_received(_request("tablet"))
        operator.data_received(_request("operator", "POST", "/api/v1/stop"))
        await h.settle()
        stop.set()
        await ticker
        return h, [(path, role, parsed, turn - before) for path, role, parsed, turn in h.handled], tablets

    h, handled, tablets = asyncio.run(main())
    stops = [entry for entry in handled if entry[0] == "/api/v1/stop"]
    assert len(stops) == 1
    _, _, parsed_before, turns = stops[0]
    assert parsed_before <= 1 + 2  # the stop itself and at most one turn's two tablet requests
    assert turns <= 2
    assert len(handled) == 65 and h.parsed.count("tablet") == 64  # every tablet request is answered after it
    assert all(conn.transport.written.count(b"HTTP/1.1 200") == 2 for conn in tablets)
    assert all(conn.transport.is_reading() for conn in tablets)  # reading again once parsed
    assert h.lane.deferred == 64 and len(h.lane) == 0


def test_a_tablets_own_stop_and_a_new_operator_connection_are_read_at_once_in_a_burst():
    async def main() -> tuple[list[str], list[str]]:
        h = _Harness(per_turn=1)
        tablets = [h.connect(1000 + i) for i in range(20)]
        for conn in tablets:
            conn.data_received(_request("tablet"))
        await h.settle()
        h.parsed.clear()
        h.handled.clear()
        for conn in tablets[1:]:
            conn.data_received(_request("tablet"))
        tablets[0].data_received(_request("tablet", "POST", "/api/v1/stop"))  # the kiosk's stop button
        h.connect(999).data_received(_request("operator", "POST", "/api/v1/stop"))  # a new connection
        read_at_once = list(h.parsed)
        await h.settle()
        return read_at_once, [path for path, *_ in h.handled]

    read_at_once, handled = asyncio.run(main())
    assert read_at_once == ["tablet", "operator"]
    assert handled[:2] == ["/api/v1/stop", "/api/v1/stop"] and len(handled) == 21


def test_the_header_deadline_of_bytes_that_waited_in_the_lane_runs_from_their_arrival():
    """A request that arrived whole is answered however long it waited; one still half-sent when its header deadline
    (counted from the arrival of its first bytes) has passed is 408 as on any connection; the keep-alive timer does
    not close a connection while its bytes wait."""

    async def main():
        h = _Harness(per_turn=8, header_timeout=10.0)
        conns = [h.connect(1000 + i) for i in range(3)]
        for conn in conns:
            conn.data_received(_request("tablet"))
        await h.settle()
        arrived = asyncio.get_running_loop().time()
        conns[0].data_received(_request("tablet"))
        conns[1].data_received(_request("tablet", path="/api/v1/persons"))
        conns[2].data_received(b"GET /api/v1/status HTTP/1.1\r\nHost: loc")
        waiting = [conn in h.lane for conn in conns]
        keep_alive_timers = [conn.timeout_keep_alive_task for conn in conns]
        for conn in conns[1:]:
            conn._arrived -= 20.0  # as if they had waited 20 s in the lane: past their 10 s
        await asyncio.sleep(0)  # the lane's turn
        deadline = conns[0]._deadline  # (none: its headers are complete) ...
        half_deadline = conns[2]._deadline.when() - (arrived - 20.0)
        await h.settle()
        return h, conns, waiting, keep_alive_timers, deadline, half_deadline

    h, conns, waiting, keep_alive_timers, deadline, half_deadline = asyncio.run(main())
    assert waiting == [True, True, True] and keep_alive_timers == [None, None, None]
    assert deadline is None and half_deadline == pytest.approx(10.0, abs=0.5)
    assert conns[1].transport.written.count(b"HTTP/1.1 200") == 2 and not conns[1].transport.closing
    assert conns[0].transport.written.count(b"HTTP/1.1 200") == 2
    assert b"HTTP/1.1 408" in conns[2].transport.written and conns[2].transport.closing


def test_a_kept_alive_connection_paused_in_the_lane_reads_on_over_a_real_socket():
    """On asyncio's own socket transport: deferred, paused, parsed in the lane's turn, resumed; keep-alive holds."""

    def talk(port: int) -> list[bytes]:
        with socket.create_connection(("127.0.0.1", port), timeout=5.0) as s:
            answers = []
            for _ in range(3):
                s.sendall(_request("tablet"))
                answer = b""
                while not answer.endswith(b"\r\n\r\n{}"):
                    answer += s.recv(4096)
                answers.append(answer)
            return answers

    async def main() -> tuple[list[bytes], ReadLane]:
        lane = ReadLane(1)
        protocol = guarded_protocol(ConnectionTable(64, 64), 5.0, 5.0, ROLE_OF, lane)

        async def app(scope, receive, send) -> None:
            await send({"type": "http.response.start", "status": 200, "headers": [(b"content-length", b"2")]})
            await send({"type": "http.response.body", "body": b"{}"})

        config = uvicorn.Config(app, log_config=None, lifespan="off")
        config.load()
        state = uvicorn.server.ServerState()
        server = await asyncio.get_running_loop().create_server(
            lambda: protocol(config=config, server_state=state, app_state={}), "127.0.0.1", 0
        )
        answers = await asyncio.to_thread(talk, server.sockets[0].getsockname()[1])
        server.close()
        await server.wait_closed()
        return answers, lane

    answers, lane = asyncio.run(main())
    assert all(a.startswith(b"HTTP/1.1 200") for a in answers)
    assert lane.deferred == 2  # the second and third request on the kept-alive connection
