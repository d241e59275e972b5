"""Daemon figures: start-to-serving, idle CPU, event-loop lag p99 with 10 WebSocket clients taking 10 Hz scans, RSS.

Each figure is printed beside a peer measured in the same run:
- start-to-serving vs. a bare uvicorn+FastAPI app with one route (the floor any FastAPI daemon pays), in wall time
  and in the CPU time the process used until it served (what other load on the machine does not inflate as much);
  both started as installed (bytecode cached: PYTHONDONTWRITEBYTECODE is dropped and one start warms the cache);
- idle CPU (share of one core over ``--seconds / 2`` with no client, the simulated robot standing) vs. the bare app
  idling as long (user + system time from /proc, so other load on the machine does not count);
- loop lag with 10 scan clients vs. the same daemon with no clients;
- resident memory at serving and after the clients vs. the bare app.

``--starts N`` starts each N times (after the warm-up) and prints the medians of start-to-serving, CPU and RSS at
serving (a single start on a loaded machine is mostly the machine's noise). ``--against DIR`` starts DIR's daemon
(another checkout, e.g. the code before a change) too, its starts taking turns with this checkout's and the bare
app's, so the three start figures meet the same load.

Usage: .venv/bin/python bench/serve_bench.py [--clients 10] [--seconds 20] [--starts 1] [--against DIR]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
import websockets

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from conftest import TOKEN_ENV, write_sim_config  # noqa: E402

OPERATOR = {"Authorization": "Bearer " + TOKEN_ENV["MOBIKA_TOKEN_OPERATOR"]}
BARE_APP = """
import sys, uvicorn
from fastapi import FastAPI
app = FastAPI()
@app.get("/api/v1/status")
def status():
    return {"ok": True}
uvicorn.run(app, host="127.0.0.1", port=int(sys.argv[1]), log_level="warning")
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


START_TIMEOUT = 60.0  # [s] a server not serving by then is a failed run


ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"} | TOKEN_ENV


def start(cmd: list[str], port: int, cwd: Path | None = None) -> tuple[subprocess.Popen, float]:
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=ENV, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + START_TIMEOUT
    while True:
        if time.monotonic() > deadline:
            proc.kill()
            proc.wait(timeout=10)
            raise SystemExit(f"{cmd} did not serve within {START_TIMEOUT} s")
        if proc.poll() is not None:
            raise SystemExit(f"{cmd} exited with {proc.returncode}")
        try:
            if httpx.get(f"http://127.0.0.1:{port}/api/v1/status", headers=OPERATOR, timeout=1).status_code == 200:
                return proc, time.perf_counter() - t0
        except httpx.HTTPError:
            time.sleep(0.02)


Run = tuple[list[str], int, Path | None]  # a server's command, its port, the directory it starts in


def started(runs: dict[str, Run], starts: int) -> tuple[dict[str, subprocess.Popen], dict[str, tuple[float, ...]]]:
    """``starts`` starts of each run, taking turns: the last start of each, still running, and the medians of its
    wall time, CPU time and RSS at serving."""
    figures: dict[str, list[tuple[float, float, float]]] = {name: [] for name in runs}
    procs: dict[str, subprocess.Popen] = {}
    for i in range(starts):
        for name, (cmd, port, cwd) in runs.items():
            proc, wall = start(cmd, port, cwd)
            figures[name].append((wall, cpu_seconds(proc.pid), rss_mib(proc.pid)))
            if i < starts - 1:
                stop(proc)
            procs[name] = proc
    return procs, {name: tuple(statistics.median(f) for f in zip(*fs)) for name, fs in figures.items()}


def stop(proc: subprocess.Popen) -> None:
    proc.terminate()
    proc.wait(timeout=10)


def daemon(root: Path, tmp: Path) -> Run:
    """``root``'s daemon (this checkout or another) with the tests' simulation config, its data under ``tmp``,
    warmed up once (it writes the bytecode cache an installed package has)."""
    tmp.mkdir()
    port = free_port()
    cmd = [sys.executable, "-m", "mobika_server", "--config", str(write_sim_config(tmp)), "--port", str(port),
           "--log-level", "warning"]
    stop(start(cmd, port, root)[0])
    return cmd, port, root


def cpu_seconds(pid: int) -> float:
    """[s] user + system CPU time the process has used (/proc/<pid>/stat, fields 14 and 15)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def idle_share(pid: int, seconds: float) -> float:
    """Share of one core the process takes over ``seconds`` of wall time."""
    c0, t0 = cpu_seconds(pid), time.monotonic()
    time.sleep(seconds)
    return (cpu_seconds(pid) - c0) / (time.monotonic() - t0)


def lag(port: int) -> dict:
    return httpx.get(f"http://127.0.0.1:{port}/api/v1/diagnostics", headers=OPERATOR).json()["loop_lag"]


async def scan_clients(port: int, n: int, seconds: float) -> list[int]:
    async def client() -> int:
        t = httpx.post(f"http://127.0.0.1:{port}/api/v1/auth/ws-ticket", headers=OPERATOR).json()["ticket"]
        count = 0
        async with websockets.connect(f"ws://127.0.0.1:{port}/api/v1/ws?ticket={t}", max_size=None) as ws:
            await ws.send(json.dumps({"op": "subscribe", "topic": "scan", "rate": 10}))
            loop = asyncio.get_running_loop()
            end = loop.time() + seconds
            while loop.time() < end:
                msg = json.loads(await asyncio.wait_for(ws.recv(), 2.0))
                count += msg["type"] == "scan"
        return count

    return list(await asyncio.gather(*(client() for _ in range(n))))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, default=10)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--starts", type=int, default=1, help="measured starts of each (medians printed)")
    ap.add_argument("--against", type=Path, metavar="DIR", help="also start DIR's daemon, taking turns with this one")
    args = ap.parse_args()
    if args.starts < 1:
        ap.error(f"--starts must be at least 1, not {args.starts}")

    with tempfile.TemporaryDirectory() as tmp:
        port = free_port()
        runs = {"bare": ([sys.executable, "-c", BARE_APP, str(port)], port, None)}
        runs["this"] = daemon(ROOT, Path(tmp) / "this")
        if args.against is not None:
            runs["against"] = daemon(args.against.resolve(), Path(tmp) / "against")
        procs, figures = started(runs, args.starts)
        bare_start, bare_cpu, bare_rss = figures["bare"]
        start_s, start_cpu, start_rss = figures["this"]
        if args.against is not None:
            stop(procs["against"])
        bare_idle = idle_share(procs["bare"].pid, args.seconds / 2)
        stop(procs["bare"])
        proc, port = procs["this"], runs["this"][1]
        try:
            time.sleep(2.0)  # the start-up's last work (first costmap, first scans) is not idling
            idle_cpu = idle_share(proc.pid, args.seconds / 2)
            idle = lag(port)
            counts = asyncio.run(scan_clients(port, args.clients, args.seconds))
            loaded = lag(port)
            rss = rss_mib(proc.pid)
        finally:
            stop(proc)

    rate = sum(counts) / len(counts) / args.seconds
    print(f"{'figure':46} {'mobika-server':>14} {'peer':>10} {'ratio':>7}")
    print(f"{'start to serving [s] (peer: bare FastAPI app)':46} {start_s:14.3f} {bare_start:10.3f} {start_s / bare_start:7.2f}")
    print(f"{'CPU until serving [s] (peer: bare FastAPI app)':46} {start_cpu:14.3f} {bare_cpu:10.3f} "
          f"{start_cpu / max(bare_cpu, 1e-3):7.2f}")
    print(f"{'idle CPU [% of a core] (peer: bare FastAPI app)':46} {100 * idle_cpu:14.1f} {100 * bare_idle:10.1f} "
          f"{idle_cpu / max(bare_idle, 1e-4):7.1f}")
    print(
        f"{'loop lag p99 [ms], %d scan clients (peer: idle)' % args.clients:46} "
        f"{loaded['p99_ms']:14.2f} {idle['p99_ms']:10.2f} {loaded['p99_ms'] / max(idle['p99_ms'], 1e-3):7.2f}"
    )
    print(f"{'loop lag max [ms] with clients':46} {loaded['max_ms']:14.2f} {idle['max_ms']:10.2f}")
    print(f"{'scan messages per client [Hz] (asked 10)':46} {rate:14.2f}")
    print(f"{'RSS at serving [MiB] (peer: bare FastAPI app)':46} {start_rss:14.1f} {bare_rss:10.1f} "
          f"{start_rss / bare_rss:7.2f}")
    print(f"{'RSS after the clients [MiB] (peer: bare app)':46} {rss:14.1f} {bare_rss:10.1f} {rss / bare_rss:7.2f}")
    if args.against is not None:
        print(f"\n{'starts taking turns, medians of %d' % args.starts:46} {'this':>14} {'against':>10} "
              f"{'ratio':>7}   (against: {args.against})")
        for i, (label, digits) in enumerate((("start to serving [s]", 3), ("CPU until serving [s]", 3),
                                             ("RSS at serving [MiB]", 1))):
            this, other = figures["this"][i], figures["against"][i]
            print(f"{label:46} {this:14.{digits}f} {other:10.{digits}f} {this / other:7.2f}")


if __name__ == "__main__":
    main()
