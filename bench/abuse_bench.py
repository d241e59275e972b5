"""The daemon under a LAN attack: can a valid token still stop the robot, and does the control loop keep time?

Starts the daemon (simulation) with ``ulimit -n 1024`` twice in one run: once left alone, once attacked by another
process that holds 1,100 idle and half-sent connections from 50 loopback addresses (reopening each one the server
closes) and sends 24 MB unauthenticated bodies on three connections at a time. Meanwhile a legitimate client
sends ``POST /stop`` and ``POST /stop/release`` with the operator token every 100 ms and reads ``/diagnostics``.

Prints for both runs: /stop latency p50/p99/max, failed /stop requests, event-loop lag p99/max (the daemon's own
monitor over the measured seconds), peak RSS, log bytes written, and the attacked/alone ratio. Targets: /stop p99
under 100 ms and loop lag p99 under 20 ms while attacked. Connections go only to 127.0.0.1; counts and time are
bounded. The attacker runs at nice 19: on a real network it is another machine, here it would otherwise take the
daemon's CPU, which measures the machine and not the daemon. For the same reason ``--daemon-nice -10`` (root) runs
the daemon ahead of other work on a shared machine: the loop lag is then the daemon's, not the scheduler's queue.

Usage: .venv/bin/python bench/abuse_bench.py [--seconds 10] [--connections 1100] [--daemon-nice 0]
"""

from __future__ import annotations

import argparse
import asyncio
import multiprocessing
import os
import resource
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import httpx
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from conftest import TOKEN_ENV, write_sim_config  # noqa: E402

OPERATOR = {"Authorization": "Bearer " + TOKEN_ENV["MOBIKA_TOKEN_OPERATOR"]}
BIG_BODY = 24 * 1024 * 1024
SOURCES = [f"127.0.0.{i}" for i in range(1, 51)]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def peak_rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def daemon_preexec(nice: int) -> Callable[[], None]:
    def preexec() -> None:
        resource.setrlimit(resource.RLIMIT_NOFILE, (1024, 1024))
        if nice:
            os.nice(nice)

    return preexec


def start_daemon(workdir: Path, port: int, nice: int = 0) -> tuple[subprocess.Popen, Path]:
    log = workdir / "daemon.log"
    proc = subprocess.Popen(
        [sys.executable, "-m", "mobika_server", "--config", str(write_sim_config(workdir)), "--host", "127.0.0.1",
         "--port", str(port), "--log-level", "info"],
        env={**os.environ, **TOKEN_ENV}, stdout=log.open("wb"), stderr=subprocess.STDOUT, preexec_fn=daemon_preexec(nice),
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"daemon exited: {log.read_text()[-2000:]}")
        try:
            if httpx.get(f"http://127.0.0.1:{port}/api/v1/status", headers=OPERATOR, timeout=1).status_code == 200:
                return proc, log
        except httpx.HTTPError:
            pass
        time.sleep(0.1)
    proc.kill()
    raise RuntimeError("daemon did not start in 60 s")


async def _hold(port: int, source: str, half: bool, stop_at: float) -> None:
    """Keep one connection open (idle, or a request cut off in its headers); reopen it when the server closes it."""
    while time.monotonic() < stop_at:
        try:
            reader, writer = await asyncio.wait_for(
                asyncio.open_connection("127.0.0.1", port, local_addr=(source, 0)), 2.0
            )
        except (OSError, TimeoutError):
            await asyncio.sleep(0.05)
            continue
        try:
            if half:
                writer.write(b"POST /api/v1/teleop HTTP/1.1\r\nHost: robot\r\nContent-Ty")
            await asyncio.wait_for(reader.read(), max(0.01, stop_at - time.monotonic()))
        except (OSError, TimeoutError):
            pass
        finally:
            writer.close()


async def _flood_body(port: int, stop_at: float) -> None:
    """POST 24 MB without a token, as fast as the server takes it, over and over."""
    chunk = b"A" * 65536
    while time.monotonic() < stop_at:
        try:
            reader, writer = await asyncio.wait_for(asyncio.open_connection("127.0.0.1", port), 2.0)
            writer.write(b"POST /api/v1/persons HTTP/1.1\r\nHost: robot\r\nContent-Type: application/json\r\n"
                         b"Content-Length: %d\r\n\r\n" % BIG_BODY)
            for _ in range(BIG_BODY // len(chunk)):
                writer.write(chunk)
                await asyncio.wait_for(writer.drain(), 2.0)
                if time.monotonic() >= stop_at:
                    break
        except (OSError, TimeoutError):
            pass
        else:
            writer.close()
        await asyncio.sleep(0.01)


def attack(port: int, connections: int, seconds: float) -> None:
    os.nice(19)  # on a real LAN the attacker is another machine; here it shares the two cores, so it yields them
    resource.setrlimit(resource.RLIMIT_NOFILE, (connections + 256, resource.getrlimit(resource.RLIMIT_NOFILE)[1]))

    async def main() -> None:
        stop_at = time.monotonic() + seconds
        jobs = [_hold(port, SOURCES[i % len(SOURCES)], i % 2 == 1, stop_at) for i in range(connections)]
        jobs += [_flood_body(port, stop_at) for _ in range(3)]
        await asyncio.gather(*jobs)

    asyncio.run(main())


def measure(port: int, seconds: float) -> dict[str, float]:
    """The legitimate operator: e-stop and release every 100 ms over a kept-alive connection, and every second an
    e-stop on a new connection (a client whose keep-alive connection was closed: it must get through the queue)."""
    latencies, fresh, failures = [], [], 0
    with httpx.Client(base_url=f"http://127.0.0.1:{port}", headers=OPERATOR, timeout=5.0) as client:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            t0 = time.perf_counter()
            try:
                ok = client.post("/api/v1/stop", json={"reason": "bench"}).status_code == 200
            except httpx.HTTPError:
                ok = False
            latencies.append((time.perf_counter() - t0) * 1000.0)
            failures += not ok
            try:
                client.post("/api/v1/stop/release")
            except httpx.HTTPError:
                failures += 1
            if len(latencies) % 10 == 0:
                t1 = time.perf_counter()
                try:
                    ok = httpx.post(f"http://127.0.0.1:{port}/api/v1/stop", json={"reason": "bench"},
                                    headers=OPERATOR, timeout=5.0).status_code == 200
                except httpx.HTTPError:
                    ok = False
                fresh.append((time.perf_counter() - t1) * 1000.0)
                failures += not ok
            time.sleep(max(0.0, 0.1 - (time.perf_counter() - t0)))
        diag = client.get("/api/v1/diagnostics", params={"lag_window": seconds}).json()
    a = np.asarray(latencies)
    return {
        "stop_p50_ms": float(np.percentile(a, 50)),
        "stop_p99_ms": float(np.percentile(a, 99)),
        "stop_max_ms": float(a.max()),
        "stop_new_conn_p50_ms": float(np.percentile(fresh, 50)),
        "stop_new_conn_max_ms": float(max(fresh)),
        "stop_failed": failures,
        "stops": len(latencies),
        "lag_p99_ms": diag["loop_lag"]["p99_ms"],
        "lag_max_ms": diag["loop_lag"]["max_ms"],
        "watchdog_stalls": diag["watchdog"]["stalls"] if diag.get("watchdog") else 0,
        "evicted": diag["connections"]["evicted"],
        "refused": diag["connections"]["refused"],
    }


def run(attacked: bool, seconds: float, connections: int, nice: int = 0) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as tmp:
        port = free_port()
        proc, log = start_daemon(Path(tmp), port, nice)
        try:
            time.sleep(2.0)
            attacker = None
            if attacked:
                attacker = multiprocessing.Process(target=attack, args=(port, connections, seconds + 3.0))
                attacker.start()
                time.sleep(2.0)  # let the flood build up first
            figures = measure(port, seconds)
            figures["rss_peak_mib"] = peak_rss_mib(proc.pid)
            figures["log_bytes"] = log.stat().st_size
            if attacker is not None:
                attacker.join(timeout=30)
                if attacker.is_alive():
                    attacker.kill()
            return figures
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--connections", type=int, default=1100)
    p.add_argument("--daemon-nice", type=int, default=0, help="niceness increment of the daemon (negative: root)")
    args = p.parse_args()
    load = os.getloadavg()[0]
    alone = run(False, args.seconds, args.connections, args.daemon_nice)
    attacked = run(True, args.seconds, args.connections, args.daemon_nice)
    print(f"daemon with ulimit -n 1024, nice {args.daemon_nice:+d}; attack: {args.connections} idle/half-sent "
          f"connections from {len(SOURCES)} addresses + 3 x 24 MB unauthenticated bodies; {args.seconds:g} s measured; "
          f"machine load average {load:.1f} -> {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs\n")
    print(f"{'figure':<24}{'alone':>12}{'attacked':>12}{'ratio':>9}  target")
    targets = {"stop_p99_ms": 100.0, "stop_new_conn_max_ms": 500.0, "lag_p99_ms": 20.0}
    for key in ("stop_p50_ms", "stop_p99_ms", "stop_max_ms", "stop_new_conn_p50_ms", "stop_new_conn_max_ms",
                "stop_failed", "stops", "lag_p99_ms", "lag_max_ms", "watchdog_stalls", "evicted", "refused",
                "rss_peak_mib", "log_bytes"):
        a, b = alone[key], attacked[key]
        ratio = f"{b / a:8.2f}x" if a else "       -"
        target = ""
        if key in targets:
            target = f"< {targets[key]:g} {'ok' if b < targets[key] else 'MISSED'}"
        elif key == "stop_failed":
            target = f"0 {'ok' if b == 0 else 'MISSED'}"
        print(f"{key:<24}{a:>12.1f}{b:>12.1f}{ratio}  {target}")


if __name__ == "__main__":
    main()
