"""The real daemon: WebSocket streams with tickets, and SIGTERM with clients attached exits 0 within 2 s."""

import asyncio
import json
import time
from pathlib import Path

import httpx
import pytest
import websockets
from conftest import auth, write_sim_config
from daemon import Daemon

RECV_TIMEOUT = 5.0  # [s] every WebSocket receive is bounded


@pytest.fixture
def daemon(tmp_path: Path):
    d = Daemon(write_sim_config(tmp_path))
    yield d
    if d.proc.poll() is None:
        d.stop()


def _ticket(d: Daemon, role: str = "operator") -> str:
    r = httpx.post(d.base + "/api/v1/auth/ws-ticket", headers=auth(role))
    assert r.status_code == 200
    return r.json()["ticket"]


def test_stream_full_state_first_then_scans_at_10_hz(daemon: Daemon) -> None:
    async def main() -> tuple:
        url = f"ws://127.0.0.1:{daemon.port}/api/v1/ws?ticket={_ticket(daemon)}"
        async with websockets.connect(url, compression="deflate") as ws:  # offered, as browsers do
            extensions = ws.response.headers.get("Sec-WebSocket-Extensions")
            hello = json.loads(await asyncio.wait_for(ws.recv(), RECV_TIMEOUT))
            first = json.loads(await asyncio.wait_for(ws.recv(), RECV_TIMEOUT))
            await ws.send(json.dumps({"op": "subscribe", "topic": "scan", "rate": 10}))
            scans, states, errors = [], [], []
            loop = asyncio.get_running_loop()
            t_end = loop.time() + 2.0
            while loop.time() < t_end:
                msg = json.loads(await asyncio.wait_for(ws.recv(), 1.0))
                {"scan": scans, "state": states, "error": errors}.get(msg["type"], []).append(msg)
            await ws.send(json.dumps({"op": "subscribe", "topic": "nonsense"}))
            while True:
                msg = json.loads(await asyncio.wait_for(ws.recv(), RECV_TIMEOUT))
                if msg["type"] == "error":
                    errors.append(msg)
                    break
        return hello, first, scans, states, errors, extensions

    hello, first, scans, states, errors, extensions = asyncio.run(main())
    assert extensions is None  # [server] ws_compression = false: no per-client compression on the event loop
    assert hello["type"] == "hello" and hello["role"] == "operator"
    assert first["type"] == "state" and first["full"] is True and {"pose", "axis", "battery"} <= set(first["data"])
    assert all(s["full"] is False for s in states)
    assert len(scans) >= 17, len(scans)
    stamps = [s["data"]["stamp"] for s in scans]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
    assert len(scans[0]["data"]["ranges"]) == 360 and len(scans[0]["data"]["points"]) > 100
    assert "unknown topic" in errors[-1]["message"]


def test_stream_rejects_reused_tickets_and_wrong_roles(daemon: Daemon) -> None:
    async def close_code(url: str, headers: dict | None = None) -> int:
        async with websockets.connect(url, additional_headers=headers) as ws:
            try:
                while True:
                    await asyncio.wait_for(ws.recv(), RECV_TIMEOUT)
            except websockets.ConnectionClosed as closed:
                return closed.rcvd.code

    async def main() -> tuple:
        ticket = _ticket(daemon)
        url = f"ws://127.0.0.1:{daemon.port}/api/v1/ws?ticket={ticket}"
        async with websockets.connect(url) as ws:
            assert json.loads(await asyncio.wait_for(ws.recv(), RECV_TIMEOUT))["type"] == "hello"
        reused = await close_code(url)
        nothing = await close_code(f"ws://127.0.0.1:{daemon.port}/api/v1/ws")
        async with websockets.connect(f"ws://127.0.0.1:{daemon.port}/api/v1/ws", additional_headers=auth("detector")) as ws:
            hello = json.loads(await asyncio.wait_for(ws.recv(), RECV_TIMEOUT))
            await ws.send(json.dumps({"op": "subscribe", "topic": "scan"}))
            refused = json.loads(await asyncio.wait_for(ws.recv(), RECV_TIMEOUT))
            now = time.time()
            await ws.send(json.dumps({"op": "persons", "batch": {"stamp": now, "frame": "map", "persons": [
                {"id": "p1", "x": 3.0, "y": 5.3, "theta": 0.0, "posture": "standing"}]}}))
            ack = json.loads(await asyncio.wait_for(ws.recv(), RECV_TIMEOUT))
            await ws.send(json.dumps({"op": "persons", "batch": {"stamp": now, "frame": "map", "persons": [
                {"id": "p1", "x": 3.0, "y": 5.3, "posture": "flying"}]}}))
            bad = json.loads(await asyncio.wait_for(ws.recv(), RECV_TIMEOUT))
        return reused, nothing, hello, refused, ack, bad

    reused, nothing, hello, refused, ack, bad = asyncio.run(main())
    assert (reused, nothing) == (4401, 4401)
    assert hello["role"] == "detector" and hello["topics"] == {}
    assert refused["type"] == "error" and "may only send" in refused["message"]
    assert ack == {"type": "ack", "accepted": 1}
    assert bad["type"] == "error" and "posture" in bad["message"]


def test_sigterm_with_clients_stops_the_drive_first_and_exits_0_within_2_s(daemon: Daemon) -> None:
    async def main() -> tuple:
        url = f"ws://127.0.0.1:{daemon.port}/api/v1/ws?ticket={_ticket(daemon)}"
        async with websockets.connect(url) as ws:
            await ws.send(json.dumps({"op": "subscribe", "topic": "scan", "rate": 10}))
            for _ in range(5):
                await asyncio.wait_for(ws.recv(), RECV_TIMEOUT)
            httpx.post(daemon.base + "/api/v1/teleop", json={"linear": 0.2, "angular": 0.0}, headers=auth("operator"))
            return daemon.stop()

    rc, seconds, out = asyncio.run(main())
    assert rc == 0, out
    assert seconds < 2.0, (seconds, out)
    assert "drive commanded to zero" in out
    assert out.index("drive commanded to zero") < out.index("robot stopped")
