"""The daemon under a LAN attack: can a valid token still stop the robot, and does the control loop keep time?

Starts the daemon (simulation, ``max_body_bytes`` 1 MiB so that a large calendar reaches the import) with
``ulimit -n 1024``: once left alone, then attacked by another process with the attacks chosen (``--attacks``, all by
default; ``--separately`` runs each on its own as well):

* ``connections``: 1,100 idle and half-sent connections from 50 loopback addresses (reopening each one the server
  closes) and 24 MB unauthenticated bodies on three connections at a time;
* ``public``: 50 MB bodies to the public ``POST /pairing/redeem``, three at a time, from 127.0.0.2;
* ``chunked``: six chunked bodies to ``/pairing/redeem`` that never end (reopened when cut), from 127.0.0.2;
* ``slots``: detector and tablet tokens from 8 addresses (127.0.0.2-9) x 32 kept-alive connections, each asking for
  ``/status`` every 4 s and reopened when closed;
* ``ics``: a 499-event ``.ics`` (new UIDs each time) imported with the operator token every 2 s, from 127.0.0.2.

Meanwhile a legitimate client on 127.0.0.1 sends ``POST /stop`` and ``POST /stop/release`` with the operator token
every 100 ms and, every second, ``/stop`` on a new connection (a client that keeps none alive), and reads
``/diagnostics``.

Prints for each run: /stop latency p50/p99/max, failed /stop requests, event-loop lag p99/max (the daemon's own
monitor over the measured seconds), drive-watchdog stalls, RSS before/after and peak, log bytes written, and the
attacked/alone ratio, and the daemon's main thread (the event loop) in CPU time: over the measured seconds, and
beyond the run alone per 1,000 attacking connections it accepted meanwhile (CPU time is robust to the machine's load;
wall-clock latencies are not). Targets while attacked: /stop p99 under 50 ms and max under 250 ms (kept-alive and new
connection), no failure, no watchdog stall, RSS bounded (grows under 100 MiB). Connections go only to loopback
addresses; counts and time are bounded. The attacker runs at nice 19: on a real network it is another machine, here
it would otherwise take the daemon's CPU, which measures the machine and not the daemon. For the same reason
``--daemon-nice -10`` (root) runs the daemon ahead of other work on a shared machine: the loop lag is then the
daemon's, not the scheduler's queue.

``--without-lane`` runs the attacks once more with the slow lane open (every request enters the app when it is
read, as before the lane), ``--without-read-lane`` with the read lane open (``read_lane_per_turn`` 100,000: every
kept-alive connection's request is parsed in the turn after its bytes arrive, however many): the peers in the same run.

Usage: .venv/bin/python bench/abuse_bench.py [--seconds 10] [--connections 1100] [--daemon-nice 0]
       [--attacks connections,public,chunked,slots,ics] [--separately] [--without-lane] [--without-read-lane]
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
PUBLIC_BODY = 50 * 1024 * 1024
SOURCES = [f"127.0.0.{i}" for i in range(1, 51)]
ATTACKER = "127.0.0.2"  # the new attacks' address: not the operator's
SLOT_SOURCES = [f"127.0.0.{i}" for i in range(2, 10)]
ATTACKS = ("connections", "public", "chunked", "slots", "ics")
REDEEM = b"POST /api/v1/pairing/redeem HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\n"
SERVER = "max_body_bytes = 1048576"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def rss_mib(pid: int, field: str = "VmRSS") -> float:
    """[MiB] the process's resident set now (VmRSS) or at its peak (VmHWM)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def daemon_preexec(nice: int) -> Callable[[], None]:
    def preexec() -> None:
        resource.setrlimit(resource.RLIMIT_NOFILE, (1024, 1024))
        if nice:
            os.nice(nice)

    return preexec


def start_daemon(workdir: Path, port: int, nice: int = 0, server: str = SERVER) -> tuple[subprocess.Popen, Path]:
    log = workdir / "daemon.log"
    proc = subprocess.Popen(
        [sys.executable, "-m", "mobika_server", "--config", str(write_sim_config(workdir, server_extra=server)),
         "--host", "127.0.0.1",
         "--port", str(port), "--log-level", "info"],
        env={**os.environ, **TOKEN_ENV}, stdout=log.open("wb"), stderr=subprocess.STDOUT,
        preexec_fn=daemon_preexec(nice),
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
                writer.write(b"POST /api/v1/teleop HTTP/1.1\r\nHost: localhost\r\nContent-Ty")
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
            writer.write(b"POST /api/v1/persons HTTP/1.1\r\nHost: localhost\r\nContent-Type: application/json\r\n"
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


async def _public_body(port: int, stop_at: float) -> None:
    """POST 50 MB to the public pairing path, as fast as the server takes it, over and over."""
    chunk = b"1" * 65536
    while time.monotonic() < stop_at:
        try:
            reader, writer = await asyncio.wait_for(
                asyncio.open_connection("127.0.0.1", port, local_addr=(ATTACKER, 0)), 2.0)
            writer.write(REDEEM + b"Content-Length: %d\r\n\r\n{\"code\": \"" % PUBLIC_BODY)
            for _ in range(PUBLIC_BODY // len(chunk)):
                writer.write(chunk)
                await asyncio.wait_for(writer.drain(), 2.0)
                if time.monotonic() >= stop_at:
                    break
        except (OSError, TimeoutError):
            pass
        else:
            writer.close()
        await asyncio.sleep(0.01)


async def _chunked_forever(port: int, stop_at: float) -> None:
    """A chunked body to the public pairing path that never ends; reopened when the server cuts it."""
    chunk = b"10000\r\n" + b"7" * 0x10000 + b"\r\n"
    while time.monotonic() < stop_at:
        try:
            reader, writer = await asyncio.wait_for(
                asyncio.open_connection("127.0.0.1", port, local_addr=(ATTACKER, 0)), 2.0)
            writer.write(REDEEM + b"Transfer-Encoding: chunked\r\n\r\n")
            while time.monotonic() < stop_at:
                writer.write(chunk)
                await asyncio.wait_for(writer.drain(), 2.0)
        except (OSError, TimeoutError):
            pass
        else:
            writer.close()
        await asyncio.sleep(0.01)


async def _slot(port: int, source: str, token: str, stop_at: float) -> None:
    """A kept-alive connection with a low-privilege token, asking for /status every 4 s (within the keep-alive
    timeout); reopened when closed."""
    request = f"GET /api/v1/status HTTP/1.1\r\nHost: localhost\r\nAuthorization: Bearer {token}\r\n\r\n".encode()
    while time.monotonic() < stop_at:
        try:
            reader, writer = await asyncio.wait_for(
                asyncio.open_connection("127.0.0.1", port, local_addr=(source, 0)), 2.0)
        except (OSError, TimeoutError):
            await asyncio.sleep(0.05)
            continue
        try:
            while time.monotonic() < stop_at:
                writer.write(request)
                head = await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), 5.0)
                length = next(int(line.split(b":")[1]) for line in head.split(b"\r\n")
                              if line.lower().startswith(b"content-length"))
                await asyncio.wait_for(reader.readexactly(length), 5.0)
                await asyncio.sleep(4.0)
        except (OSError, TimeoutError, asyncio.IncompleteReadError, StopIteration):
            pass
        finally:
            writer.close()
        await asyncio.sleep(0.05)


def calendar(round_: int, events: int = 499) -> bytes:
    lines = ["BEGIN:VCALENDAR", "VERSION:2.0", "PRODID:-//mobika abuse bench//EN"]
    for i in range(events):
        lines += ["BEGIN:VEVENT", f"UID:bench-{round_}-{i}@mobika", "DTSTAMP:20261201T080000Z",
                  f"DTSTART:20270105T{8 + i % 10:02d}{i % 60:02d}00Z", f"SUMMARY:Appointment {i}",
                  "RRULE:FREQ=DAILY", "END:VEVENT"]
    return ("\r\n".join([*lines, "END:VCALENDAR"]) + "\r\n").encode()


async def _ics(port: int, stop_at: float) -> None:
    """Import a 499-event calendar with the operator token every 2 s (new UIDs each time)."""
    transport = httpx.AsyncHTTPTransport(local_address=ATTACKER)
    async with httpx.AsyncClient(base_url=f"http://127.0.0.1:{port}", headers=OPERATOR, timeout=60.0,
                                 transport=transport) as client:
        round_ = 0
        while time.monotonic() < stop_at:
            t0 = time.monotonic()
            try:
                await client.post("/api/v1/reminders/import", params={"resident": "bench"}, content=calendar(round_),
                                  headers={"content-type": "text/calendar"})
            except httpx.HTTPError:
                pass
            round_ += 1
            await asyncio.sleep(max(0.0, 2.0 - (time.monotonic() - t0)))


def attack(port: int, connections: int, seconds: float, attacks: tuple[str, ...]) -> None:
    os.nice(19)  # on a real LAN the attacker is another machine; here it shares the two cores, so it yields them
    resource.setrlimit(resource.RLIMIT_NOFILE, (connections + 1024, resource.getrlimit(resource.RLIMIT_NOFILE)[1]))
    tokens = (TOKEN_ENV["MOBIKA_TOKEN_DETECTOR"], TOKEN_ENV["MOBIKA_TOKEN_TABLET"])

    async def main() -> None:
        stop_at = time.monotonic() + seconds
        jobs = []
        if "connections" in attacks:
            jobs += [_hold(port, SOURCES[i % len(SOURCES)], i % 2 == 1, stop_at) for i in range(connections)]
            jobs += [_flood_body(port, stop_at) for _ in range(3)]
        if "public" in attacks:
            jobs += [_public_body(port, stop_at) for _ in range(3)]
        if "chunked" in attacks:
            jobs += [_chunked_forever(port, stop_at) for _ in range(6)]
        if "slots" in attacks:
            jobs += [_slot(port, src, tokens[i % 2], stop_at) for src in SLOT_SOURCES for i in range(32)]
        if "ics" in attacks:
            jobs.append(_ics(port, stop_at))
        await asyncio.gather(*jobs)

    asyncio.run(main())


def cpu_s(pid: int, thread: bool = True) -> float:
    """[s] CPU time (user + system) the process's main thread (its event loop), or with ``thread`` False all its
    threads, has used so far."""
    stat = Path(f"/proc/{pid}/task/{pid}/stat" if thread else f"/proc/{pid}/stat")
    fields = stat.read_text().rpartition(")")[2].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def measure(port: int, seconds: float, pid: int) -> dict[str, float]:
    """The legitimate operator: e-stop and release every 100 ms over a kept-alive connection, and every second an
    e-stop on a new connection (a client whose keep-alive connection was closed: it must get through the queue).
    Meanwhile the daemon's main-thread CPU time and the connections it accepted are counted."""
    latencies, fresh, failures = [], [], 0
    with httpx.Client(base_url=f"http://127.0.0.1:{port}", headers=OPERATOR, timeout=5.0) as client:
        conns0 = client.get("/api/v1/diagnostics").json()["connections"]
    accepted0 = conns0["accepted"] + conns0.get("refused_at_accept", 0)
    cpu0, all0 = cpu_s(pid), cpu_s(pid, False)
    no_keep_alive = httpx.Limits(max_keepalive_connections=0)  # each request on a new connection
    with (httpx.Client(base_url=f"http://127.0.0.1:{port}", headers=OPERATOR, timeout=5.0) as client,
          httpx.Client(base_url=f"http://127.0.0.1:{port}", headers=OPERATOR, timeout=5.0, limits=no_keep_alive)
          as fresh_client):
        end = time.monotonic() + seconds
        last_fresh = time.monotonic()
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
            if time.monotonic() - last_fresh >= 1.0:
                last_fresh = time.monotonic()
                t1 = time.perf_counter()
                try:
                    ok = fresh_client.post("/api/v1/stop", json={"reason": "bench"}).status_code == 200
                except httpx.HTTPError:
                    ok = False
                fresh.append((time.perf_counter() - t1) * 1000.0)
                failures += not ok
            time.sleep(max(0.0, 0.1 - (time.perf_counter() - t0)))
        cpu, cpu_all = cpu_s(pid) - cpu0, cpu_s(pid, False) - all0
        diag = client.get("/api/v1/diagnostics", params={"lag_window": seconds}).json()
    a = np.asarray(latencies)
    return {
        "stop_p50_ms": float(np.percentile(a, 50)),
        "stop_p99_ms": float(np.percentile(a, 99)),
        "stop_max_ms": float(a.max()),
        "stop_new_conn_p50_ms": float(np.percentile(fresh, 50)),
        "stop_new_conn_max_ms": float(max(fresh)),
        "stop_failed": failures,
        "seconds": seconds,
        "stops": len(latencies),
        "lag_p99_ms": diag["loop_lag"]["p99_ms"],
        "lag_max_ms": diag["loop_lag"]["max_ms"],
        "watchdog_stalls": diag["watchdog"]["stalls"] if diag.get("watchdog") else 0,
        "evicted": diag["connections"]["evicted"],
        "read_deferred": (diag.get("read_lane") or {}).get("deferred", 0),
        "read_most_waiting": (diag.get("read_lane") or {}).get("most_waiting", 0),
        "refused": diag["connections"]["refused"],
        "refused_at_accept": diag["connections"].get("refused_at_accept", 0),
        "loop_cpu_ms": cpu * 1000.0,
        "daemon_cpu_ms": cpu_all * 1000.0,
        # the attacker's connections the daemon accepted (given a transport, or refused at accept by the gate)
        "accepted": max(0, diag["connections"]["accepted"] + diag["connections"].get("refused_at_accept", 0)
                        - accepted0 - len(fresh) - 1),
    }


def prepare(port: int) -> None:
    """The resident the calendar is imported for."""
    with httpx.Client(base_url=f"http://127.0.0.1:{port}", headers=OPERATOR, timeout=10.0) as client:
        client.put("/api/v1/locations/room_1", json={"x": 2.5, "y": 7.3, "theta": 0.0}).raise_for_status()
        client.post("/api/v1/residents", json={"id": "bench", "name": "Bench", "room": "room_1"}).raise_for_status()


def run(attacks: tuple[str, ...], seconds: float, connections: int, nice: int = 0, server: str = SERVER
        ) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as tmp:
        port = free_port()
        proc, log = start_daemon(Path(tmp), port, nice, server)
        try:
            prepare(port)
            time.sleep(2.0)
            rss_before = rss_mib(proc.pid)
            attacker = None
            if attacks:
                attacker = multiprocessing.Process(target=attack, args=(port, connections, seconds + 3.0, attacks))
                attacker.start()
                time.sleep(2.0)  # let the flood build up first
            figures = measure(port, seconds, proc.pid)
            figures["rss_before_mib"] = rss_before
            figures["rss_after_mib"] = rss_mib(proc.pid)
            figures["rss_peak_mib"] = rss_mib(proc.pid, "VmHWM")
            figures["log_bytes"] = log.stat().st_size
            for line in log.read_text(errors="replace").splitlines():
                if "stalled" in line:
                    print(f"daemon ({', '.join(attacks) or 'alone'}): {line.strip()}", file=sys.stderr)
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


TARGETS = {"stop_p99_ms": 50.0, "stop_max_ms": 250.0, "stop_new_conn_max_ms": 250.0}
ZERO = ("stop_failed", "watchdog_stalls")
FIGURES = ("stop_p50_ms", "stop_p99_ms", "stop_max_ms", "stop_new_conn_p50_ms", "stop_new_conn_max_ms", "stop_failed",
           "stops", "lag_p99_ms", "lag_max_ms", "watchdog_stalls", "evicted", "refused", "refused_at_accept",
           "read_deferred",
           "read_most_waiting", "rss_before_mib", "rss_after_mib", "rss_peak_mib", "log_bytes", "loop_cpu_ms",
           "daemon_cpu_ms", "accepted")


def report(alone: dict[str, float], attacked: dict[str, float]) -> None:
    print(f"{'figure':<24}{'alone':>12}{'attacked':>12}{'ratio':>9}  target")
    for key in FIGURES:
        a, b = alone[key], attacked[key]
        ratio = f"{b / a:8.2f}x" if a else "       -"
        target = ""
        if key in TARGETS:
            target = f"< {TARGETS[key]:g} {'ok' if b < TARGETS[key] else 'MISSED'}"
        elif key in ZERO:
            target = f"0 {'ok' if b == 0 else 'MISSED'}"
        elif key == "rss_after_mib":
            grew = b - attacked["rss_before_mib"]
            target = f"grows < 100 MiB {'ok' if grew < 100 else 'MISSED'} ({grew:+.0f})"
        print(f"{key:<24}{a:>12.1f}{b:>12.1f}{ratio}  {target}")
    if attacked["accepted"] > 0:
        extra = (attacked["loop_cpu_ms"] - alone["loop_cpu_ms"]) / attacked["accepted"] * 1000.0
        print(f"{'loop_cpu_ms_per_1k_conn':<24}{'':>12}{extra:>12.1f}           (main thread beyond alone)")
    print(f"{'loop_cpu_share':<24}{alone['loop_cpu_ms'] / alone['seconds'] / 10:>11.1f}%"
          f"{attacked['loop_cpu_ms'] / attacked['seconds'] / 10:>11.1f}%          (of the measured seconds)")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--connections", type=int, default=1100)
    p.add_argument("--daemon-nice", type=int, default=0, help="niceness increment of the daemon (negative: root)")
    p.add_argument("--attacks", default=",".join(ATTACKS), help=f"comma-separated, of {', '.join(ATTACKS)}")
    p.add_argument("--separately", action="store_true", help="also run each attack on its own")
    p.add_argument("--without-lane", action="store_true",
                   help="also run the attacks with the slow lane open ([server] slow_lane_per_turn = 100000): the peer")
    p.add_argument("--without-read-lane", action="store_true",
                   help="also run the attacks with the read lane open ([server] read_lane_per_turn = 100000): a peer")
    args = p.parse_args()
    attacks = tuple(a for a in args.attacks.split(",") if a)
    unknown = set(attacks) - set(ATTACKS)
    if unknown:
        p.error(f"unknown attacks: {', '.join(sorted(unknown))}")
    load = os.getloadavg()
    alone = run((), args.seconds, args.connections, args.daemon_nice)
    runs = [((a,), run((a,), args.seconds, args.connections, args.daemon_nice)) for a in attacks] if (
        args.separately and len(attacks) > 1) else []
    runs.append((attacks, run(attacks, args.seconds, args.connections, args.daemon_nice)))
    if args.without_lane:
        open_lane = SERVER + "\nslow_lane_per_turn = 100000"
        runs.append(((*attacks, "(slow lane open)"),
                     run(attacks, args.seconds, args.connections, args.daemon_nice, open_lane)))
    if args.without_read_lane:
        open_read_lane = SERVER + "\nread_lane_per_turn = 100000"
        for chosen in [(a,) for a in attacks] if args.separately and len(attacks) > 1 else []:
            runs.append(((*chosen, "(read lane open)"),
                         run(chosen, args.seconds, args.connections, args.daemon_nice, open_read_lane)))
        runs.append(((*attacks, "(read lane open)"),
                     run(attacks, args.seconds, args.connections, args.daemon_nice, open_read_lane)))
    print(f"daemon with ulimit -n 1024, nice {args.daemon_nice:+d}; {args.seconds:g} s measured per run; machine "
          f"load average {load[0]:.1f}/{load[1]:.1f}/{load[2]:.1f} -> {'/'.join(f'{x:.1f}' for x in os.getloadavg())} "
          f"(1/5/15 min) on {os.cpu_count()} CPUs")
    for chosen, figures in runs:
        print(f"\nattacked by: {', '.join(chosen)}")
        report(alone, figures)


if __name__ == "__main__":
    main()
