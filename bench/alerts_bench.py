"""Alerts: webhook delivery latency through the whole alerts path, and escalation step timing in virtual time.

1. Webhook latency: the real robot (simulation, real time) raises --alerts alerts one after another; each is
   stored, its first ladder step recorded, signed and POSTed from the webhook worker thread to an HTTP server on
   loopback that verifies the signature with the standardwebhooks library. Latency = raise_alert() called → the
   receiver has verified the request [ms], p50/p95/max. Peer in the same run: a bare httpx.Client.post of the same
   body to the same server (no store, no signing, no thread hop): the ratio says what the alert path adds.
2. Escalation timing: --open open alerts on a ladder of 0 / 30 / 120 s repeating every 60 s for 20.5 virtual minutes
   (tests/apiharness.py run_app, lockstep virtual time): every step's sent time minus its due time (must be 0),
   steps sent, and the wall time it took (the simulator's physics and sensors dominate it).

Usage: .venv/bin/python bench/alerts_bench.py [--alerts 50] [--open 50]
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import logging
import statistics
import sys
import tempfile
import threading
import time
from datetime import datetime
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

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
            def do_POST(self) -> None:
                body = self.rfile.read(int(self.headers.get("content-length", "0")))
                if self.headers.get("webhook-id"):
                    verifier.verify(body, {k.lower(): v for k, v in self.headers.items()})
                box.arrived.append(time.perf_counter())
                box.event.set()
                self.send_response(204)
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

    async def main() -> list[float]:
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
    with httpx.Client(timeout=5.0) as client:
        for _ in range(n):
            before = len(rx.arrived)
            t0 = time.perf_counter()
            client.post(rx.url, content=body, headers={"content-type": "application/json"})
            bare.append(rx.arrived[before] - t0)
    rx.server.shutdown()
    ms = [1000 * v for v in ours]
    peer = [1000 * v for v in bare]
    print(f"webhook delivery, raise_alert -> verified at the receiver, {n} alerts [ms]: "
          f"p50 {statistics.median(ms):.2f}  p95 {pct(ms, 0.95):.2f}  max {max(ms):.2f}")
    print(f"peer: bare httpx.Client.post of the same body [ms]:              "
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


def main() -> None:
    logging.basicConfig(level=logging.ERROR)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--alerts", type=int, default=50)
    ap.add_argument("--open", type=int, default=50)
    args = ap.parse_args()
    webhook_latency(args.alerts)
    escalation_timing(args.open)


if __name__ == "__main__":
    main()
