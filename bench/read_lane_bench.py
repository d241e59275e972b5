"""The read lane in one process: how much event-loop work runs ahead of an operator's e-stop in a burst.

A server on one event loop with the daemon's own connection protocol (``guarded_protocol``), request guard and slow
lane in front of a FastAPI app with a ``GET /api/v1/status`` (a status-sized document) and a ``POST /api/v1/stop``.
``--connections`` kept-alive tablet connections and one operator connection are opened and used once; then, in one
turn of the loop (the sends are made from a loop callback, so the next select() finds them all), every tablet
connection sends ``GET /status`` and the operator ``POST /stop``. Figures per burst: the event loop's CPU time
(``time.thread_time``, which the machine's other load does not inflate) and wall time from the burst until the
stop's answer is written, with the read lane (``--per-turn``) and without it (the peer, same process, alternating).

Usage: .venv/bin/python bench/read_lane_bench.py [--connections 96,256] [--bursts 40] [--per-turn 4]
"""

from __future__ import annotations

import argparse
import asyncio
import os
import socket
import statistics
import sys
import time
from pathlib import Path

import uvicorn
import uvicorn.server
from fastapi import FastAPI

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from mobika_server.api.connections import ConnectionTable, guarded_protocol  # noqa: E402
from mobika_server.api.guard import RequestGuard  # noqa: E402
from mobika_server.api.hosts import HostCheck  # noqa: E402
from mobika_server.api.lane import ReadLane, SlowLane  # noqa: E402
from mobika_server.auth import Role  # noqa: E402
from mobika_server.config import ServerConfig  # noqa: E402

TOKENS = {"tab": Role.TABLET, "op": Role.OPERATOR}
STATUS = {f"field_{i}": {"value": i * 0.5, "unit": "m", "ok": True} for i in range(30)}


def request(token: str, method: str, path: str) -> bytes:
    body = b"{}" if method == "POST" else b""
    extra = b"Content-Type: application/json\r\nContent-Length: 2\r\n" if body else b""
    return b"%s %s HTTP/1.1\r\nHost: localhost\r\nAuthorization: Bearer %s\r\n%s\r\n%s" % (
        method.encode(), path.encode(), token.encode(), extra, body)


def make_app(answered: list[tuple[float, float]]) -> RequestGuard:
    api = FastAPI()

    @api.get("/api/v1/status")
    async def status() -> dict:
        return STATUS

    @api.post("/api/v1/stop")
    async def stop() -> dict:
        answered.append((time.thread_time(), time.perf_counter()))
        return {"estop": True}

    return RequestGuard(api, role_of=TOKENS.get, limits=ServerConfig, hosts=HostCheck(["*"]), lane=SlowLane(2))


def drain(sock: socket.socket) -> int:
    """Read what has arrived on ``sock``; the number of responses in it."""
    got = b""
    while True:
        try:
            chunk = sock.recv(65536)
        except BlockingIOError:
            return got.count(b"HTTP/1.1 ")
        if not chunk:
            return got.count(b"HTTP/1.1 ")
        got += chunk


async def bursts(n: int, count: int, lane: ReadLane | None) -> list[tuple[float, float]]:
    answered: list[tuple[float, float]] = []
    guard = make_app(answered)
    protocol = guarded_protocol(ConnectionTable(n + 16, n + 16), 30.0, 30.0, TOKENS.get, lane)
    config = uvicorn.Config(guard, log_config=None, lifespan="off", access_log=False)
    config.load()
    state = uvicorn.server.ServerState()
    loop = asyncio.get_running_loop()
    server = await loop.create_server(lambda: protocol(config=config, server_state=state, app_state={}),
                                      "127.0.0.1", 0, backlog=n + 64)
    port = server.sockets[0].getsockname()[1]
    clients = [socket.create_connection(("127.0.0.1", port)) for _ in range(n + 1)]
    for c in clients:
        c.setblocking(False)
    tablets, operator = clients[:n], clients[n]
    status, stop = request("tab", "GET", "/api/v1/status"), request("op", "POST", "/api/v1/stop")
    figures = []

    async def settle(expected: int) -> None:
        seen = 0
        for _ in range(2000):
            await asyncio.sleep(0.001)
            seen += sum(drain(c) for c in clients)
            if seen >= expected:
                return
        raise RuntimeError(f"only {seen} of {expected} answers")

    for c in tablets:
        c.send(status)
    operator.send(stop)
    await settle(n + 1)  # each connection kept alive, its role known
    for _ in range(count):
        started: list[tuple[float, float]] = []

        def burst() -> None:
            for c in tablets:
                c.send(status)
            operator.send(stop)
            started.append((time.thread_time(), time.perf_counter()))

        answered.clear()
        loop.call_soon(burst)
        while not answered:  # nothing else of ours runs on the loop until the stop is answered
            await asyncio.sleep(0)
        await settle(n + 1)
        (cpu0, wall0), (cpu1, wall1) = started[0], answered[0]
        figures.append(((cpu1 - cpu0) * 1000.0, (wall1 - wall0) * 1000.0))
    for c in clients:
        c.close()
    server.close()
    await server.wait_closed()
    return figures


def summary(values: list[float]) -> str:
    ordered = sorted(values)
    return f"median {statistics.median(ordered):6.2f}  p90 {ordered[int(0.9 * (len(ordered) - 1))]:6.2f}"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--connections", default="96,256", help="tablet connections in the burst, comma-separated")
    p.add_argument("--bursts", type=int, default=40)
    p.add_argument("--per-turn", type=int, default=ServerConfig().read_lane_per_turn)
    args = p.parse_args()
    load = os.getloadavg()
    print(f"load average {load[0]:.1f}/{load[1]:.1f}/{load[2]:.1f}; {args.bursts} bursts each, alternating; "
          f"slow lane 2 a turn; figures [ms] from the burst to the e-stop's answer")
    for n in (int(x) for x in args.connections.split(",")):
        runs: dict[str, list[tuple[float, float]]] = {"read lane": [], "no read lane": []}
        for _ in range(4):  # alternate, so both see the same machine
            runs["read lane"] += asyncio.run(bursts(n, args.bursts // 4, ReadLane(args.per_turn)))
            runs["no read lane"] += asyncio.run(bursts(n, args.bursts // 4, None))
        for name, figures in runs.items():
            cpu, wall = [f[0] for f in figures], [f[1] for f in figures]
            print(f"{n:4d} tablets, {name:<13} loop CPU {summary(cpu)}   wall {summary(wall)}")


if __name__ == "__main__":
    main()
