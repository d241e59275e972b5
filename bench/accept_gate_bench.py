"""The connection flood's cost to the event loop, with and without the accept gate, in the loop thread's CPU time.

One process serves a trivial ASGI app through the daemon's own connection protocol and table (256 slots, 32 per
address, the default shares; the gate may hold 704 refused connections, what ``ulimit -n 1024`` leaves the daemon);
another process (nice 19) runs ``abuse_bench``'s connection flood: 1,100 idle and half-sent connections from 50
loopback addresses, each reopened as soon as the server closes it. Rounds alternate the gate on and off (off: every
connection gets a transport and a protocol, and a full table closes its oldest connection without a role for it, as
before the gate). Prints per round the loop thread's CPU time per second (and the part in the kernel), the
connections it took from the kernel per second, how many of them got a transport, how many were reset at once (the
hold full), evictions per second and the CPU time per connection. CPU time is robust to the machine's load; the
attacker's rate is not (it shares the cores).

Usage: .venv/bin/python bench/accept_gate_bench.py [--seconds 8] [--rounds 2] [--connections 1100] [--gate both]
       [--hold 2]
"""

from __future__ import annotations

import argparse
import asyncio
import multiprocessing
import os
import resource
import socket
import sys
import time
from pathlib import Path

import uvicorn
import uvicorn.server

sys.path.insert(0, str(Path(__file__).resolve().parent))
from abuse_bench import SOURCES, _hold  # noqa: E402

from mobika_server.api.connections import ConnectionTable, guarded_protocol, role_shares  # noqa: E402
from mobika_server.api.gate import REFUSED_HOLD, AcceptGate, GatedSocket  # noqa: E402

SHARES = {"tablet": 0.25, "detector": 0.125, "app": 0.125, "sensor": 0.125}


class _Open:
    """The admission before the gate: every connection gets a transport."""

    def admissible(self, addr: str) -> bool:
        return True


def flood(port: int, connections: int, seconds: float) -> None:
    os.nice(19)
    resource.setrlimit(resource.RLIMIT_NOFILE, (connections + 1024, resource.getrlimit(resource.RLIMIT_NOFILE)[1]))

    async def main() -> None:
        stop_at = time.monotonic() + seconds
        await asyncio.gather(*(_hold(port, SOURCES[i % len(SOURCES)], i % 2 == 1, stop_at)
                               for i in range(connections)))

    asyncio.run(main())


async def _app(scope, receive, send):
    await send({"type": "http.response.start", "status": 204, "headers": []})
    await send({"type": "http.response.body", "body": b""})


async def one_round(gated: bool, seconds: float, connections: int, hold: float) -> dict[str, float]:
    table = ConnectionTable(256, 32, role_shares(256, SHARES))
    gate = AcceptGate(table if gated else _Open(), most_held=704, hold=hold)
    protocol = guarded_protocol(table, 10.0, 10.0, lambda token: None)
    config = uvicorn.Config(_app, http=protocol, log_config=None, lifespan="off")
    config.load()
    state = uvicorn.server.ServerState()
    listening = socket.socket()
    listening.bind(("127.0.0.1", 0))
    sock = GatedSocket.wrap(listening, gate)
    server = await asyncio.get_running_loop().create_server(
        lambda: protocol(config=config, server_state=state, app_state={}), sock=sock, backlog=16)
    sock.listen(2048)
    port = sock.getsockname()[1]
    attacker = multiprocessing.Process(target=flood, args=(port, connections, seconds + 3.0))
    attacker.start()
    await asyncio.sleep(2.0)
    admitted0 = table.accepted
    reset0 = gate.reset_at_once
    taken0, evicted0, use0 = table.accepted + gate.refused, table.evicted, resource.getrusage(resource.RUSAGE_THREAD)
    await asyncio.sleep(seconds)
    use = resource.getrusage(resource.RUSAGE_THREAD)
    user, system = use.ru_utime - use0.ru_utime, use.ru_stime - use0.ru_stime
    cpu = user + system
    taken, evicted = table.accepted + gate.refused - taken0, table.evicted - evicted0
    server.close()
    gate.close()
    for proto in list(state.connections):
        proto.transport.abort()
    await server.wait_closed()
    await asyncio.to_thread(attacker.join, 10)
    if attacker.is_alive():
        attacker.kill()
    return {"cpu_ms_per_s": cpu * 1000.0 / seconds, "system_share": system / max(cpu, 1e-9),
            "taken_per_s": taken / seconds,
            "evicted_per_s": evicted / seconds, "admitted_per_s": (table.accepted - admitted0) / seconds,
            "reset_at_once_per_s": (gate.reset_at_once - reset0) / seconds, "us_per_conn": cpu * 1e6 / max(1, taken)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=8.0)
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--connections", type=int, default=1100)
    p.add_argument("--hold", type=float, default=REFUSED_HOLD, help="[s] a refused connection is held this long")
    p.add_argument("--gate", choices=("both", "on", "off"), default="both", help="the rounds' settings (to profile)")
    args = p.parse_args()
    resource.setrlimit(resource.RLIMIT_NOFILE, (1024, resource.getrlimit(resource.RLIMIT_NOFILE)[1]))
    load = os.getloadavg()
    print(f"load average {load[0]:.1f}; {args.seconds:g} s a round; the loop thread's CPU time")
    print(f"{'gate':<6}{'loop CPU ms/s':>15}{'in kernel':>11}{'conns/s':>10}{'admitted/s':>12}{'reset now/s':>13}"
          f"{'evicted/s':>11}{'µs/conn':>10}")
    for _ in range(args.rounds):
        for gated in {"both": (False, True), "on": (True,), "off": (False,)}[args.gate]:
            r = asyncio.run(one_round(gated, args.seconds, args.connections, args.hold))
            print(f"{'on' if gated else 'off':<6}{r['cpu_ms_per_s']:>15.1f}{r['system_share']:>10.0%}"
                  f"{r['taken_per_s']:>10.0f}{r['admitted_per_s']:>12.0f}{r['reset_at_once_per_s']:>13.0f}"
                  f"{r['evicted_per_s']:>11.0f}{r['us_per_conn']:>10.1f}", flush=True)


if __name__ == "__main__":
    main()
