"""Alerts: webhook delivery latency through the whole alerts path, and escalation step timing in virtual time.

1. Webhook latency: the real robot (simulation, real time) raises --alerts alerts one after another; each is
   stored, its first ladder step recorded, signed and POSTed from the webhook worker thread to an HTTP server on
   loopback that verifies the signature with the standardwebhooks library. Latency = raise_alert() called → the
   receiver has verified the request [ms], p50/p95/max. Peer in the same run: a bare http.client POST of the same
   body to the same server (no store, no signing, no thread hop): the ratio says what the alert path adds.
2. Escalation timing: --open open alerts on a ladder of 0 / 30 / 120 s repeating every 60 s for 20.5 virtual minutes
   (tests/apiharness.py run_app, lockstep virtual time): every step's sent time minus its due time (must be 0),
   steps sent, and the wall time it took (the simulator's physics and sensors dominate it).

3. Escalation lateness with a webhook target, real time: --many alerts raised one after another (evenly over
   --over s) on a ladder of dashboard at 0 s and the webhook at 10 s; a receiver in a process of its own (so it
   takes no time from the robot's) notes when each step arrives. Lateness = arrival - (created + 10 s) [ms],
   p50/p99/max, for ours ([alerts.targets.hook] concurrency = 8, store writes batched), the same with concurrency
   = 1 (one request after another), and direct implementations in the same run: bare http.client POSTs from 8
   threads at the same due times (no store, no signing: what the network and the receiver alone cost), and the
   same with httpx (the sender's client before). The receiver is a small asyncio server (a ThreadingHTTPServer
   could not take 1,000 requests a second on these cores: it was the limit, not what it measured).

Usage: .venv/bin/python bench/alerts_bench.py [--alerts 50] [--open 50] [--many 1000] [--over 0]
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import http.client
import json
import logging
import statistics
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from datetime import datetime
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import urlsplit

import httpx
from standardwebhooks.webhooks import Webhook

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from alerts_receivers import light_config
from apiharness import run_app
from conftest import TOKEN_ENV

from mobika_server.config import load_config
from mobika_server.runtime import Robot

SECRET = "whsec_" + base64.b64encode(bytes(range(32))).decode()


class Receiver:
    """Loopback HTTP server verifying each request; records perf_counter() when a verified request arrived."""

    def __init__(self) -> None:
        self.arrived: list[float] = []
        self.event = threading.Event()
        verifier, box = Webhook(SECRET), self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"  # keeps the connection, as webhook receivers do

            def do_POST(self) -> None:
                body = self.rfile.read(int(self.headers.get("content-length", "0")))
                if self.headers.get("webhook-id"):
                    verifier.verify(body, {k.lower(): v for k, v in self.headers.items()})
                box.arrived.append(time.perf_counter())
                box.event.set()
                self.send_response(204)
                self.send_header("content-length", "0")
                self.end_headers()

            def log_message(self, *args: object) -> None:
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/hook"
        threading.Thread(target=self.server.serve_forever, daemon=True).start()


def pct(values: list[float], q: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, int(q * len(s)))]


def webhook_latency(n: int) -> None:
    rx = Receiver()
    tmp = Path(tempfile.mkdtemp(prefix="alerts-bench-"))
    extra = (
        '[alerts]\nladder = [{after = 0, targets = ["hook"]}]\n'
        f'[alerts.targets.hook]\ntype = "webhook"\nurl = "{rx.url}"\nsecret = "{SECRET}"\n'
    )
    cfg = load_config(light_config(tmp, extra))

    async def main() -> tuple[list[float], float]:
        robot = Robot(cfg, environ=TOKEN_ENV)
        await robot.start()
        alerts, out = robot.components["alerts"], []
        try:
            for i in range(n):
                rx.event.clear()
                before = len(rx.arrived)
                t0 = time.perf_counter()
                await alerts.raise_alert("help", "warning", f"bench {i}")
                while len(rx.arrived) == before:
                    await asyncio.sleep(0.0005)
                out.append(rx.arrived[before] - t0)
        finally:
            await robot.stop()
        return out

    ours = asyncio.run(main())
    body = b'{"type":"alert.escalated","timestamp":"2026-12-16T06:00:00.000Z","data":{"alert":{"id":1}}}'
    bare = []
    post = bare_poster(rx.url)
    for _ in range(n):
        before = len(rx.arrived)
        t0 = time.perf_counter()
        post(body)
        bare.append(rx.arrived[before] - t0)
    rx.server.shutdown()
    ms = [1000 * v for v in ours]
    peer = [1000 * v for v in bare]
    print(f"webhook delivery, raise_alert -> verified at the receiver, {n} alerts [ms]: "
          f"p50 {statistics.median(ms):.2f}  p95 {pct(ms, 0.95):.2f}  max {max(ms):.2f}")
    print(f"peer: a bare http.client POST of the same body [ms]:             "
          f"p50 {statistics.median(peer):.2f}  p95 {pct(peer, 0.95):.2f}  max {max(peer):.2f}")
    print(f"ratio alert path / bare POST (p50): {statistics.median(ms) / statistics.median(peer):.1f}")


def escalation_timing(n: int) -> None:
    tmp = Path(tempfile.mkdtemp(prefix="alerts-bench-"))
    extra = (
        "[alerts]\nrepeat_interval = 60.0\n"
        'ladder = [{after = 0, targets = ["dashboard"]}, {after = 30, targets = ["dashboard"]}, '
        '{after = 120, targets = ["dashboard"]}]\n'
    )
    cfg = load_config(light_config(tmp, extra))

    async def scenario(h):
        alerts = h.robot.components["alerts"]
        ids = [(await alerts.raise_alert("fall", "critical", f"fall {i}"))["id"] for i in range(n)]
        t0 = time.perf_counter()
        await h.sleep(1230.0)
        wall = time.perf_counter() - t0
        steps = [s for i in ids for s in (await alerts.get(i))["steps"]]
        return steps, wall

    steps, wall = run_app(cfg, scenario, epoch=1_797_400_800.0)
    t = [datetime.fromisoformat(s["sent_at"]).timestamp() - datetime.fromisoformat(s["due_at"]).timestamp() for s in steps]
    print(f"escalation, {n} open alerts, ladder 0/30/120 s + every 60 s, 20.5 virtual minutes: {len(steps)} steps "
          f"({len(steps) // n} per alert, expected {3 + (1230 - 120) // 60}), sent - due: max {max(map(abs, t)):.3f} s, "
          f"wall time {wall:.1f} s")


RECEIVER = """
import asyncio, json, sys, time
async def serve(reader, writer):
    while True:
        try:
            head = await reader.readuntil(b"\\r\\n\\r\\n")
        except (asyncio.IncompleteReadError, ConnectionError):
            return
        length = 0
        for line in head.split(b"\\r\\n"):
            name, _, value = line.partition(b":")
            if name.strip().lower() == b"content-length":
                length = int(value)
        body = json.loads(await reader.readexactly(length))
        t = time.time()
        step = (body.get("data") or {}).get("step") or {}
        sys.stdout.write(f"{body['data']['alert']['id']} {step.get('n', -1)} {t!r}\\n")
        sys.stdout.flush()
        writer.write(b"HTTP/1.1 204 No Content\\r\\ncontent-length: 0\\r\\n\\r\\n")
        await writer.drain()
async def main():
    server = await asyncio.start_server(serve, "127.0.0.1", 0, backlog=256)
    print(server.sockets[0].getsockname()[1], flush=True)
    await server.serve_forever()
asyncio.run(main())
"""


class ProcessReceiver:
    """The webhook receiver in a child process: (alert id, step n, arrival UNIX time) per request."""

    def __init__(self) -> None:
        import subprocess

        self.proc = subprocess.Popen([sys.executable, "-c", RECEIVER], stdout=subprocess.PIPE, text=True)
        self.url = f"http://127.0.0.1:{int(self.proc.stdout.readline())}/hook"
        self.arrived: list[tuple[int, int, float]] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            aid, n, t = line.split()
            self.arrived.append((int(aid), int(n), float(t)))

    def close(self) -> None:
        self.proc.terminate()
        self.proc.wait(5)


def lateness_robot(n: int, concurrency: int, over: float = 0.0, after: float = 10.0) -> tuple[list[float], float]:
    """Lateness of each alert's webhook step [s], and the time it took to raise them all [s] (evenly over ``over``
    [s], or as fast as the robot takes them with 0)."""
    rx = ProcessReceiver()
    tmp = Path(tempfile.mkdtemp(prefix="alerts-bench-"))
    extra = (
        f'[alerts]\nrepeat_max = 0\nladder = [{{after = 0, targets = ["dashboard"]}}, {{after = {after}, '
        f'targets = ["hook"]}}]\n[alerts.targets.hook]\ntype = "webhook"\nurl = "{rx.url}"\nsecret = "{SECRET}"\n'
        f"concurrency = {concurrency}\n"
    )
    cfg = load_config(light_config(tmp, extra))

    async def main() -> tuple[list[float], float]:
        robot = Robot(cfg, environ=TOKEN_ENV)
        await robot.start()
        alerts = robot.components["alerts"]
        offset = time.time() - robot.epoch_now()
        due = {}
        try:
            t0 = time.time()
            for i in range(n):
                await asyncio.sleep(max(0.0, t0 + over * i / n - time.time()))
                a = await alerts.raise_alert("help", "warning", f"bench {i}")
                due[a["id"]] = a["created"] + offset + after
            t_end = time.time() + after + 60.0
            while sum(1 for _, k, _ in rx.arrived if k == 1) < n and time.time() < t_end:
                await asyncio.sleep(0.05)
        finally:
            await robot.stop()
        spread = max(due.values()) - min(due.values())
        return [t - due[aid] for aid, k, t in rx.arrived if k == 1 and aid in due], spread

    try:
        return asyncio.run(main())
    finally:
        rx.close()


def bare_poster(url: str) -> Callable[[bytes], None]:
    """POST a JSON body to ``url`` on one kept-alive http.client connection (the library the sender uses), nothing
    else: no store, no signing, no retry."""
    parts = urlsplit(url)
    conn = http.client.HTTPConnection(parts.hostname, parts.port, timeout=15.0)

    def post(body: bytes) -> None:
        conn.request("POST", parts.path, body=body, headers={"content-type": "application/json"})
        conn.getresponse().read()
    return post


def httpx_poster(url: str) -> Callable[[bytes], None]:
    """The same with an httpx.Client (what the sender used before)."""
    client = httpx.Client(timeout=15.0)
    return lambda body: client.post(url, content=body, headers={"content-type": "application/json"}).read()


def lateness_bare(n: int, spread: float, threads: int = 8, poster: Callable[[str], Callable] = bare_poster) -> list[float]:
    """The direct peer: n POSTs due ``spread`` s apart in all, sent at their due times from a pool of threads."""
    from concurrent.futures import ThreadPoolExecutor

    rx = ProcessReceiver()
    local = threading.local()

    def post(i: int) -> None:
        send = getattr(local, "post", None) or poster(rx.url)
        local.post = send
        send(json.dumps({"type": "alert.escalated", "data": {"alert": {"id": i}, "step": {"n": 1}}}).encode())

    def ready(_: int) -> None:
        local.post = poster(rx.url)  # each thread's client made before the timed window (an httpx.Client: 40-70 ms)
        barrier.wait()

    barrier = threading.Barrier(threads)
    with ThreadPoolExecutor(threads) as pool:
        list(pool.map(ready, range(threads)))
        t0 = time.time() + 1.0
        due = {i: t0 + spread * i / n for i in range(n)}
        for i in range(n):
            time.sleep(max(0.0, due[i] - time.time()))
            pool.submit(post, i)
    t_end = time.time() + 30
    while len(rx.arrived) < n and time.time() < t_end:
        time.sleep(0.05)
    rx.close()
    return [t - due[aid] for aid, _, t in rx.arrived]


def escalation_lateness(n: int, over: float) -> None:
    ms = 1000.0

    def line(name: str, late: list[float]) -> str:
        if not late:
            return f"{name}: nothing arrived"
        return (f"{name}: {len(late)}/{n} arrived, late p50 {statistics.median(late) * ms:.1f} ms, "
                f"p99 {pct(late, 0.99) * ms:.1f} ms, max {max(late) * ms:.1f} ms")

    ours, spread = lateness_robot(n, 8, over)
    print(f"{n} alerts raised in {spread:.2f} s, each escalating to the webhook 10 s after it was raised")
    print(line("ours (concurrency 8, batched writes)", ours))
    print(line("the same, concurrency 1 (one request after another)", lateness_robot(n, 1, over)[0]))
    print(line("peer: bare POSTs at the same due times from 8 threads, no store", lateness_bare(n, spread)))
    print(line("the same peer with httpx (the sender's client before)", lateness_bare(n, spread, poster=httpx_poster)))


def main() -> None:
    logging.basicConfig(level=logging.ERROR)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--alerts", type=int, default=50)
    ap.add_argument("--open", type=int, default=50)
    ap.add_argument("--many", type=int, default=1000, help="alerts escalating to a webhook at about the same time")
    ap.add_argument("--over", type=float, default=0.0,
                    help="[s] over which the --many alerts are raised (0: as fast as the robot takes them)")
    ap.add_argument("--only", choices=("latency", "timing", "lateness"), help="run one part")
    args = ap.parse_args()
    if args.only in (None, "latency"):
        webhook_latency(args.alerts)
    if args.only in (None, "timing"):
        escalation_timing(args.open)
    if args.only in (None, "lateness"):
        escalation_lateness(args.many, args.over)


if __name__ == "__main__":
    main()
