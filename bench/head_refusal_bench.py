"""The event loop's CPU time per refused request: answered by the connection protocol from its head, or by the guard.

One process serves a FastAPI app behind the request guard through the daemon's guarded protocol, once with the
guard's head checks in the protocol (``head``, as the daemon runs) and once without (every request goes through
uvicorn's request cycle and the ASGI stack to the guard, as before), alternating rounds so both see the same load.
A client in another process sends, each on a new connection and waiting for the answer and the close, the
refusals of issue 22's floods: ``401`` (no token, as the connection flood's 24 MB bodies), ``413`` (a 50 MB body
declared to the public ``/pairing/redeem``, its first 64 KiB sent). Prints, per kind and variant, the loop
thread's CPU time per request (``time.thread_time``: robust to a shared machine's load, unlike wall time),
median over the rounds, and the answers' status lines (which must be the same).

Usage: .venv/bin/python bench/head_refusal_bench.py [--requests 400] [--rounds 4]
"""

from __future__ import annotations

import argparse
import asyncio
import multiprocessing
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
from mobika_server.api.head import HeadCheck  # noqa: E402
from mobika_server.api.hosts import HostCheck  # noqa: E402
from mobika_server.config import ServerConfig  # noqa: E402

PUBLIC = "/api/v1/pairing/redeem"
KINDS = {
    "401 no token": b"POST /api/v1/persons HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\n"
                    b"Content-Length: 25165824\r\n\r\n" + b"A" * 65536,
    "413 public body": b"POST " + PUBLIC.encode() + b" HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json"
                       b"\r\nContent-Length: 52428800\r\n\r\n{\"code\": \"" + b"1" * 65536,
}


def client(port: int, request: bytes, n: int, first: multiprocessing.Queue) -> None:
    for i in range(n):
        with socket.create_connection(("127.0.0.1", port), timeout=10.0) as s:
            try:
                s.sendall(request)
                data = b""
                while chunk := s.recv(65536):
                    data += chunk
            except ConnectionResetError:
                pass
            if i == 0:
                first.put(data.split(b"\r\n")[0])


def make_app(head: HeadCheck) -> FastAPI:
    api = FastAPI()

    @api.post("/api/v1/persons")
    async def persons() -> dict:
        return {}

    @api.post(PUBLIC)
    async def redeem() -> dict:
        return {}

    api.add_middleware(RequestGuard, role_of=lambda token: None, head=head)
    return api


async def serve_round(early: bool, request: bytes, n: int) -> tuple[float, bytes]:
    """[µs] the loop thread's CPU time per request, and the first answer's status line."""
    head = HeadCheck(limits=ServerConfig, hosts=HostCheck(["localhost"]), public=[PUBLIC])
    table = ConnectionTable(256, 256)
    protocol = guarded_protocol(table, 5.0, 5.0, lambda token: None, head=head if early else None)
    config = uvicorn.Config(make_app(head), http=protocol, log_config=None, lifespan="off")
    config.load()
    state = uvicorn.server.ServerState()
    server = await asyncio.get_running_loop().create_server(
        lambda: protocol(config=config, server_state=state, app_state={}), "127.0.0.1", 0, backlog=16)
    first: multiprocessing.Queue = multiprocessing.Queue()
    proc = multiprocessing.Process(target=client, args=(server.sockets[0].getsockname()[1], request, n, first))
    t0 = time.thread_time()
    proc.start()
    while proc.is_alive():
        await asyncio.sleep(0.05)
    cpu = time.thread_time() - t0
    server.close()
    await server.wait_closed()
    return cpu / max(1, table.accepted) * 1e6, first.get(timeout=5)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--requests", type=int, default=400)
    p.add_argument("--rounds", type=int, default=4)
    args = p.parse_args()
    for kind, request in KINDS.items():
        figures: dict[bool, list[float]] = {True: [], False: []}
        answers: dict[bool, bytes] = {}
        for _ in range(args.rounds):
            for early in (False, True):
                us, answers[early] = asyncio.run(serve_round(early, request, args.requests))
                figures[early].append(us)
        for early in (False, True):
            runs = ", ".join(f"{x:.0f}" for x in figures[early])
            print(f"{kind:<16} {'protocol' if early else 'guard   '}: {statistics.median(figures[early]):6.0f} µs "
                  f"loop CPU per request (rounds {runs}); answer {answers[early].decode()}")


if __name__ == "__main__":
    main()
