"""Refusals at accept on real sockets: a full table's surplus is held then reset, never given a transport."""

from __future__ import annotations

import asyncio
import socket

import httpx
import pytest
import uvicorn
import uvicorn.server
from conftest import auth, write_sim_config
from daemon import Daemon

from mobika_server.api.connections import ConnectionTable, guarded_protocol
from mobika_server.api.gate import AcceptGate, GatedSocket
from mobika_server.auth import Role

SERVER = """max_connections = 24
max_connections_per_client = 8
header_timeout = 60.0
keep_alive_timeout = 5.0"""


class _Conn:
    def __init__(self) -> None:
        self.gone = False

    def closed(self) -> bool:
        return self.gone

    def busy(self) -> bool:
        return False

    def evict(self) -> None:
        self.gone = True


def test_a_full_table_refuses_addresses_at_their_share_and_admits_new_and_operator_addresses():
    table = ConnectionTable(max_total=12, max_per_client=8)
    flood = {addr: [_Conn() for _ in range(4)] for addr in "ABC"}
    for addr, conns in flood.items():
        for conn in conns:
            assert table.admissible(addr)
            assert table.admit(conn, addr) == []
    assert not any(table.admissible(addr) for addr in "ABC")  # full: each holds the average, 4 of 12 over 3
    assert table.admissible("N")  # a new browser holds none: it gets the oldest slot without a role
    newcomer = _Conn()
    assert table.admit(newcomer, "N") == [flood["A"][0]]
    assert not table.admissible("A")  # 3 of 12 over 4 addresses: not below half the average (1.5)
    assert table.admissible("N")  # 1 is below half the average: a browser's second connection
    table.assign(flood["B"][1], Role.OPERATOR)
    assert table.admissible("B")  # an address that showed an operator's token keeps the old rule
    table.assign(flood["C"][1], Role.TABLET)  # shown a token: no longer counted as without a role
    assert table.stats()["untrusted"] == 10 and not table.admissible("C")
    table.release(flood["B"][1])
    assert table.admit(_Conn(), "B") == [] and len(table) == 12
    assert table.admissible("B")  # remembered after that connection closed


async def _serve_gated(table: ConnectionTable, gate: AcceptGate) -> tuple[asyncio.Server, int]:
    protocol = guarded_protocol(table, 5.0, 5.0, lambda token: None)
    config = uvicorn.Config(_app, http=protocol, log_config=None, lifespan="off")
    config.load()
    state = uvicorn.server.ServerState()
    listening = socket.socket()
    listening.bind(("127.0.0.1", 0))
    sock = GatedSocket.wrap(listening, gate)
    server = await asyncio.get_running_loop().create_server(
        lambda: protocol(config=config, server_state=state, app_state={}), sock=sock, backlog=16
    )
    return server, sock.getsockname()[1]


def _connect(port: int, source: str) -> socket.socket:
    return socket.create_connection(("127.0.0.1", port), timeout=5.0, source_address=(source, 0))


def _connect_outcome(port: int, source: str, within: float) -> str:
    """What happened to a new connection within the time: its reset may come before ``connect`` has returned."""
    try:
        s = _connect(port, source)
    except ConnectionResetError:
        return "reset"
    try:
        return _outcome(s, within)
    finally:
        s.close()


def _outcome(s: socket.socket, within: float) -> str:
    """What happened to ``s`` within the time: 'open', 'reset', 'closed' (FIN) or the answer's status line."""
    s.settimeout(within)
    try:
        data = s.recv(4096)
    except TimeoutError:
        return "open"
    except ConnectionResetError:
        return "reset"
    return data.split(b"\r\n")[0].decode() if data else "closed"


def test_refused_connections_get_no_transport_and_are_held_then_reset_while_a_new_address_is_served():
    async def scenario() -> dict[str, object]:
        table = ConnectionTable(max_total=6, max_per_client=6)
        gate = AcceptGate(table, most_held=2, hold=3.0)
        server, port = await _serve_gated(table, gate)
        flood = [await asyncio.to_thread(_connect, port, f"127.0.7.{1 + i % 3}") for i in range(6)]
        while table.accepted < 6:
            await asyncio.sleep(0.01)
        surplus = [await asyncio.to_thread(_connect, port, "127.0.7.1") for _ in range(2)]
        while gate.refused < 2:
            await asyncio.sleep(0.01)
        third = await asyncio.to_thread(_connect_outcome, port, "127.0.7.1", 0.2)  # over most_held: reset at once
        held_now = len(gate)
        nurse = await asyncio.to_thread(_connect, port, "127.0.8.1")
        nurse.sendall(b"GET / HTTP/1.1\r\nHost: x\r\n\r\n")
        answered = await asyncio.to_thread(_outcome, nurse, 5.0)
        early = await asyncio.to_thread(_outcome, surplus[0], 0.05)
        late = [await asyncio.to_thread(_outcome, s, 10.0) for s in surplus[:2]]
        evicted = await asyncio.to_thread(_outcome, flood[0], 1.0)
        figures = {"accepted": table.accepted, "held_now": held_now, "third": third, "answered": answered,
                   "early": early, "late": late, "evicted": evicted, "stats": gate.stats(), "held_after": len(gate)}
        for s in [*flood, *surplus, nurse]:
            s.close()
        gate.close()
        server.close()
        await server.wait_closed()
        return figures

    figures = asyncio.run(scenario())
    assert figures["accepted"] == 7  # the flood's six and the nurse: no protocol was built for the surplus
    assert figures["held_now"] == 2 and figures["third"] == "reset"
    assert figures["answered"] == "HTTP/1.1 204 No Content"
    assert figures["early"] == "open" and figures["late"] == ["reset", "reset"]  # held: nothing until the reset
    assert figures["evicted"] in ("closed", "reset")  # the oldest without a role made room for the nurse
    assert figures["stats"] == {"refused_at_accept": 3, "held": 0, "reset_at_once": 1}
    assert figures["held_after"] == 0


@pytest.fixture(scope="module")
def daemon(tmp_path_factory):
    d = Daemon(write_sim_config(tmp_path_factory.mktemp("gate"), server_extra=SERVER))
    yield d
    d.stop()


def test_a_flood_from_many_addresses_is_refused_at_accept_and_the_estop_is_answered(daemon):
    held = [_connect(daemon.port, f"127.0.9.{1 + i % 6}") for i in range(24)]  # fills all 24 slots, 4 each
    # one kept-alive operator connection for every look at the figures: a new one per look would close another
    # of the flood's for its slot each time, and an address left with few connections may open more
    watch = httpx.Client(base_url=daemon.base, headers=auth("operator"), timeout=5.0)
    try:
        assert _connections(watch, lambda c: c["untrusted"] >= 23)  # the watch's own connection took one
        surplus = [_connect(daemon.port, f"127.0.9.{1 + i % 6}") for i in range(24)]
        held += surplus
        for i in range(3):  # an operator on a new connection each time, from an address of its own
            r = httpx.post(f"{daemon.base}/api/v1/stop", json={"reason": f"gate {i}"}, headers=auth("operator"),
                           timeout=5.0)
            assert r.status_code == 200, r.text
        with httpx.Client(transport=httpx.HTTPTransport(local_address="127.0.10.1"), timeout=5.0) as fresh:
            r = fresh.post(f"{daemon.base}/api/v1/stop", json={"reason": "new address"}, headers=auth("operator"))
        assert r.status_code == 200, r.text
        conns = _connections(watch, lambda c: c["refused_at_accept"] >= 20)
        assert conns["refused_at_accept"] >= 20, conns  # the surplus never got a transport
        assert conns["open"] <= 24 and conns["accepted"] < 24 + 24, conns
    finally:
        for s in held:
            s.close()
        watch.post("/api/v1/stop/release")
        watch.close()


def _connections(watch: httpx.Client, done, tries: int = 200) -> dict:
    """The daemon's connection figures once ``done`` says so (or after ``tries`` looks)."""
    for _ in range(tries):
        conns = watch.get("/api/v1/diagnostics").json()["connections"]
        if done(conns):
            break
    return conns


async def _app(scope, receive, send):
    assert scope["type"] == "http"
    await send({"type": "http.response.start", "status": 204, "headers": []})
    await send({"type": "http.response.body", "body": b""})
