"""Control-loop lag with many WebSocket clients: operators taking scan + state, tablets taking state, a detector
posting at 50 Hz; permessage-deflate offered by every client as browsers do, with the daemon's ``[server]
ws_compression`` off (the default) and on (the peer, in the same run).

For each client count the daemon is started afresh in simulation, the clients are connected from several loopback
addresses (127.0.0.2 …, the per-address limit), then ``GET /api/v1/diagnostics?lag_window=S`` gives the loop lag
over the measured seconds; a profile of the loaded daemon is in the README ("Many clients").

Usage: .venv/bin/python bench/clients_bench.py [--clients 20,50,100] [--seconds 10]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
import websockets

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from conftest import TOKEN_ENV, free_port, write_sim_config  # noqa: E402

TOKENS = {role: TOKEN_ENV[f"MOBIKA_TOKEN_{role.upper()}"] for role in ("operator", "tablet", "detector")}
PER_ADDRESS = 16  # WebSocket clients from one loopback address (the daemon allows 32 connections)
START_TIMEOUT = 60.0  # [s]


def headers(role: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {TOKENS[role]}"}


def start(compression: bool, tmp: Path, n: int) -> tuple[subprocess.Popen, int]:
    """The daemon with the WebSocket quotas raised for ``n`` clients when n > 20 (the defaults: 12 operators and 8
    tablets, the 20-client case as shipped)."""
    server = f"ws_compression = {'true' if compression else 'false'}\nmax_connections = 1024"
    operators = sum(1 for i in range(n) if i % 5 < 3)
    quotas = f"[websocket.quotas]\noperator = {operators}\ntablet = {n - operators}\n" if n > 20 else ""
    cfg = write_sim_config(tmp, extra=quotas, server_extra=server)
    port = free_port()
    cmd = [sys.executable, "-m", "mobika_server", "--config", str(cfg), "--port", str(port), "--log-level", "warning"]
    proc = subprocess.Popen(cmd, env={**os.environ, **TOKEN_ENV}, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + START_TIMEOUT
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise SystemExit(f"the daemon exited with {proc.returncode}")
        try:
            if httpx.get(f"http://127.0.0.1:{port}/api/v1/status", headers=headers("operator"), timeout=1).is_success:
                return proc, port
        except httpx.HTTPError:
            time.sleep(0.05)
    proc.kill()
    raise SystemExit(f"the daemon did not serve within {START_TIMEOUT} s")


async def client(
    http: httpx.AsyncClient, port: int, role: str, topics: list[str], address: str, until: float, seen: list[int]
) -> None:
    ticket = (await http.post(f"http://127.0.0.1:{port}/api/v1/auth/ws-ticket", headers=headers(role))).json()
    uri = f"ws://127.0.0.1:{port}/api/v1/ws?ticket={ticket['ticket']}"
    async with websockets.connect(uri, max_size=None, compression="deflate", local_addr=(address, 0)) as ws:
        for topic in topics:
            await ws.send(json.dumps({"op": "subscribe", "topic": topic, "rate": 10}))
        loop = asyncio.get_running_loop()
        while loop.time() < until:
            try:
                await asyncio.wait_for(ws.recv(), max(0.05, until - loop.time()))
            except TimeoutError:
                break
            seen[0] += 1


async def detector(port: int, until: float, sent: list[int]) -> None:
    body = {"stamp": 0.0, "frame": "map", "persons": [
        {"id": "visitor", "x": 2.0, "y": 5.3, "theta": 0.0, "posture": "standing", "confidence": 0.9}]}
    async with httpx.AsyncClient(headers=headers("detector"), base_url=f"http://127.0.0.1:{port}") as http:
        loop = asyncio.get_running_loop()
        while loop.time() < until:
            body["stamp"] = time.time()
            await http.post("/api/v1/persons", json=body)
            sent[0] += 1
            await asyncio.sleep(0.02)


async def load(port: int, n: int, seconds: float) -> tuple[float, int, int]:
    """n clients (3 in 5 operators with scan + state, the rest tablets with state) and the detector for seconds."""
    loop = asyncio.get_running_loop()
    until = loop.time() + seconds + 2.0  # 2 s to connect before the measured window
    seen, sent = [0], [0]
    addresses = [f"127.0.0.{2 + i // PER_ADDRESS}" for i in range(n)]
    # one HTTP client per address: making one per WebSocket client (an SSL context each) would be the bench's cost
    https = {a: httpx.AsyncClient(transport=httpx.AsyncHTTPTransport(local_address=a), limits=httpx.Limits(max_connections=2))
             for a in set(addresses)}
    jobs = []
    for i, address in enumerate(addresses):
        role, topics = ("operator", ["scan", "state"]) if i % 5 < 3 else ("tablet", ["state"])
        jobs.append(client(https[address], port, role, topics, address, until, seen))
    tasks = [asyncio.create_task(j) for j in jobs] + [asyncio.create_task(detector(port, until, sent))]
    await asyncio.sleep(2.0)
    seen0, measured0 = seen[0], loop.time()
    await asyncio.gather(*tasks)
    for http in https.values():
        await http.aclose()
    return (seen[0] - seen0) / (loop.time() - measured0), sent[0], n


def run(compression: bool, n: int, seconds: float) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        proc, port = start(compression, Path(tmp), n)
        try:
            time.sleep(2.0)  # the start-up's last work is not the load's
            rate, posts, _ = asyncio.run(load(port, n, seconds))
            diag = httpx.get(f"http://127.0.0.1:{port}/api/v1/diagnostics", params={"lag_window": seconds},
                             headers=headers("operator")).json()
        finally:
            proc.terminate()
            proc.wait(timeout=10)
    return {"lag": diag["loop_lag"], "messages_per_s": rate, "detector_posts": posts}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", default="20,50,100", help="client counts, comma-separated")
    ap.add_argument("--seconds", type=float, default=10.0)
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f}; {args.seconds:.0f} s measured per run")
    print(f"{'clients':>7} {'compression':>11} {'lag p50 [ms]':>12} {'p99 [ms]':>9} {'max [ms]':>9} "
          f"{'msgs/s':>8} {'p99 ratio on/off':>16}")
    for n in (int(c) for c in args.clients.split(",")):
        off = run(False, n, args.seconds)
        on = run(True, n, args.seconds)
        for name, r in (("off", off), ("on", on)):
            lag = r["lag"]
            ratio = f"{on['lag']['p99_ms'] / max(off['lag']['p99_ms'], 1e-3):16.2f}" if name == "on" else ""
            print(f"{n:7d} {name:>11} {lag['p50_ms']:12.2f} {lag['p99_ms']:9.2f} {lag['max_ms']:9.2f} "
                  f"{r['messages_per_s']:8.0f} {ratio}")


if __name__ == "__main__":
    main()
