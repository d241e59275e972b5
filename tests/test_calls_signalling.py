"""Signalling on the real daemon's WebSocket: relayed only between a call's two parties, the peers' states make it
connected, a guest's drive commands move the robot (slower) until the 0.5 s deadman, the call's end releases them."""

from __future__ import annotations

import asyncio
import json
import math
import time
from typing import Any

import httpx
import pytest
import websockets
from conftest import auth, write_sim_config
from daemon import Daemon

LINK = {"resident_id": "anna", "name": "Maria", "valid_for": 900.0, "call_length": 600.0, "single_use": False,
        "permissions": {"drive": True, "locations": []}}


@pytest.fixture(scope="module")
def daemon(tmp_path_factory: pytest.TempPathFactory):
    d = Daemon(write_sim_config(tmp_path_factory.mktemp("calls"), extra="[calls]\nguest_max_linear = 0.2\n"))
    yield d
    d.stop()


class Peer:
    """One WebSocket client that keeps every call message it gets."""

    def __init__(self, ws: Any) -> None:
        self.ws, self.got, self.other = ws, [], []

    async def send(self, **msg: Any) -> None:
        await self.ws.send(json.dumps({"op": "call", **msg}))

    async def expect(self, event: str, timeout: float = 5.0, **match: Any) -> dict[str, Any]:
        deadline = time.monotonic() + timeout
        while True:
            for m in self.got:
                if m.get("event") == event and all(m.get(k) == v for k, v in match.items()):
                    self.got.remove(m)
                    return m
            msg = json.loads(await asyncio.wait_for(self.ws.recv(), deadline - time.monotonic()))
            if msg.get("type") in ("call", "calls"):
                self.got.append(msg if msg["type"] == "call" else {**msg["data"], "topic": True})
            else:
                self.other.append(msg)


    async def state(self, wanted: str) -> str:
        """Wait for the call's state event ``wanted`` (earlier ones are passed over)."""
        while (got := (await self.expect("state"))["call"]["state"]) != wanted:
            pass
        return got


def _truth(base: str) -> dict[str, float]:
    """The simulated robot's true pose [m] (the EKF's estimate may lag behind under load)."""
    return httpx.get(base + "/api/v1/sim/truth", headers=auth("operator"), timeout=5.0).json()["robot"]


def _rest(base: str, method: str, path: str, headers: dict[str, str], body: Any = None) -> httpx.Response:
    return httpx.request(method, base + path, json=body, headers=headers, timeout=5.0)


def test_signalling_is_relayed_between_the_two_parties_only_and_a_guest_drives_slower_until_the_deadman(daemon):
    base = daemon.base
    url = base.replace("http", "ws") + "/api/v1/ws"
    op = auth("operator")
    assert _rest(base, "PUT", "/api/v1/locations/home", op, {"x": 1.0, "y": 5.3, "theta": 0.0}).status_code == 200
    assert _rest(base, "POST", "/api/v1/residents", op, {"id": "anna", "name": "Anna", "room": "home"}).is_success
    guest = _rest(base, "POST", "/api/v1/guests", op, LINK).json()
    other = _rest(base, "POST", "/api/v1/guests", op, {**LINK, "name": "Stranger"}).json()
    g_auth = {"Authorization": f"Bearer {guest['token']}"}

    async def main() -> dict[str, Any]:
        out: dict[str, Any] = {}
        async with websockets.connect(url, additional_headers=auth("tablet")) as kws, \
                websockets.connect(url, additional_headers=g_auth) as gws, \
                websockets.connect(url, additional_headers={"Authorization": f"Bearer {other['token']}"}) as sws:
            kiosk, guest_page, stranger = Peer(kws), Peer(gws), Peer(sws)
            await kws.send(json.dumps({"op": "subscribe", "topic": "calls"}))
            await gws.send(json.dumps({"op": "subscribe", "topic": "state"}))
            await guest_page.send(kind="listen")
            out["listening"] = (await guest_page.expect("listening"))["link"]["name"]
            out["guest_topics"] = [m["type"] for m in guest_page.other]
            call = (await asyncio.to_thread(_rest, base, "POST", "/api/v1/calls", g_auth, {})).json()
            cid = call["id"]
            out["ringing"] = (await kiosk.expect("state", topic=True))["call"]["state"]
            out["stranger_accepts"] = (await asyncio.to_thread(
                _rest, base, "POST", f"/api/v1/calls/{cid}/accept", {"Authorization": f"Bearer {other['token']}"}
            )).status_code
            out["guest_accepts"] = (await asyncio.to_thread(
                _rest, base, "POST", f"/api/v1/calls/{cid}/accept", g_auth)).status_code
            await asyncio.to_thread(_rest, base, "POST", f"/api/v1/calls/{cid}/accept", auth("tablet"))
            await guest_page.send(kind="join", call=cid)
            joined = await guest_page.expect("joined")
            out["guest_side"] = joined["party"], joined["polite"], joined["ice_servers"]
            await kiosk.send(kind="join", call=cid)
            kiosk_joined = (await kiosk.expect("joined"))["party"]
            out["kiosk_side"] = kiosk_joined, (await guest_page.expect("peer_joined"))["call"]
            await stranger.send(kind="join", call=cid)
            out["stranger_join"] = (await stranger.expect("error"))["message"]
            await stranger.send(kind="offer", call=cid, description={"type": "offer", "sdp": "v=0 forged"})
            out["stranger_offer"] = (await stranger.expect("error"))["message"]
            offer = {"type": "offer", "sdp": "v=0 guest"}
            await guest_page.send(kind="offer", call=cid, description=offer)
            got = await kiosk.expect("offer")
            out["relayed_offer"] = got["from"], got["description"]
            await kiosk.send(kind="answer", call=cid, description={"type": "answer", "sdp": "v=0 kiosk"})
            out["relayed_answer"] = (await guest_page.expect("answer"))["description"]["sdp"]
            host = {"candidate": "candidate:1 1 udp 1 127.0.0.1 5000 typ host"}
            await kiosk.send(kind="ice", call=cid, candidate=host)
            out["relayed_ice"] = (await guest_page.expect("ice"))["candidate"]["candidate"][:11]
            await guest_page.send(kind="drive", call=cid, linear=0.1, angular=0.0)
            out["drive_too_early"] = (await guest_page.expect("error"))["message"]
            await guest_page.send(kind="peer", call=cid, state="connected")
            await kiosk.send(kind="peer", call=cid, state="connected")
            out["connected"] = await guest_page.state("connected")
            x0 = await asyncio.to_thread(_truth, base)
            sent, moved, t0 = 0, 0.0, time.monotonic()
            while moved < 0.15 and time.monotonic() - t0 < 20.0:  # held like a button, at 5 Hz; asked 0.5 m/s
                await guest_page.send(kind="drive", call=cid, linear=0.5, angular=0.0, seq=sent, via="ws")
                ack = await guest_page.expect("drive")
                out["clamped"] = max(out.get("clamped", 0.0), ack["linear"])
                sent += 1
                await asyncio.sleep(0.2)
                now = await asyncio.to_thread(_truth, base)
                moved = math.hypot(now["x"] - x0["x"], now["y"] - x0["y"])
            out["moved"] = moved
            out["mode"] = (await asyncio.to_thread(_rest, base, "GET", "/api/v1/status", op)).json()["mode"]
            await asyncio.sleep(1.0)  # the page stops sending: the deadman stops the robot
            stopped = (await asyncio.to_thread(_rest, base, "GET", "/api/v1/status", op)).json()
            out["command_after_deadman"] = stopped["command"]["linear"]
            await asyncio.sleep(1.0)
            rest = await asyncio.to_thread(_truth, base)
            await asyncio.sleep(1.0)
            still = await asyncio.to_thread(_truth, base)
            out["still"] = math.hypot(still["x"] - rest["x"], still["y"] - rest["y"])
            diag = (await asyncio.to_thread(_rest, base, "GET", "/api/v1/diagnostics", op)).json()
            out["lease_in_call"] = diag["components"]["calls"]["lease"]["holder"]
            await guest_page.send(kind="bye", call=cid, reason="see you tomorrow")
            out["bye"] = (await kiosk.expect("bye"))["reason"]
            diag = (await asyncio.to_thread(_rest, base, "GET", "/api/v1/diagnostics", op)).json()
            out["lease_after"] = diag["components"]["calls"]["lease"]
            await guest_page.send(kind="drive", call=cid, linear=0.1, angular=0.0)
            out["drive_after_end"] = (await guest_page.expect("error"))["message"]
        log = (await asyncio.to_thread(_rest, base, "GET", f"/api/v1/calls/{cid}", op)).json()
        out["log"] = [(e["state"], e["by"]) for e in log["transitions"]]
        return out

    out = asyncio.run(main())
    assert out["listening"] == "Maria"
    assert out["guest_topics"] == ["hello", "error"]  # a guest subscribes to nothing
    assert out["ringing"] == "ringing"
    assert out["stranger_accepts"] == 403 and out["guest_accepts"] == 403  # the robot's side answers a guest
    assert out["guest_side"] == ("remote", False, [])
    assert out["kiosk_side"][0] == "robot"
    assert out["stranger_join"].startswith("not a party") and out["stranger_offer"].startswith("not a party")
    assert out["relayed_offer"] == ("remote", {"type": "offer", "sdp": "v=0 guest"})
    assert out["relayed_answer"] == "v=0 kiosk" and out["relayed_ice"] == "candidate:1"
    assert "drive once it is connected" in out["drive_too_early"]
    assert out["connected"] == "connected"
    assert out["clamped"] == 0.2 and out["moved"] >= 0.15, out["mode"]  # a guest gets 0.2 m/s of the 0.5 asked
    assert out["command_after_deadman"] == 0.0 and out["still"] < 0.01
    assert out["lease_in_call"] == "guest" and out["lease_after"] is None
    assert out["bye"] == "see you tomorrow" and out["drive_after_end"].endswith("has ended: it is over")
    assert out["log"] == [("ringing", f"guest:{guest['id']}"), ("accepted", "tablet"), ("connected", "robot"),
                          ("ended", "remote")]


def test_a_guest_page_back_on_a_new_socket_learns_how_its_call_stands(daemon):
    """The page's socket was away while the kiosk answered: its listen is answered with the call going on; away
    while the call ended: a listen naming the call gets its end, one naming none gets only the calls going on."""
    base = daemon.base
    url = base.replace("http", "ws") + "/api/v1/ws"
    op = auth("operator")
    assert _rest(base, "PUT", "/api/v1/locations/home", op, {"x": 1.0, "y": 5.3, "theta": 0.0}).status_code == 200
    assert _rest(base, "POST", "/api/v1/residents", op, {"id": "anna", "name": "Anna", "room": "home"}).status_code \
        in (201, 409)
    guest = _rest(base, "POST", "/api/v1/guests", op, {**LINK, "name": "Away"}).json()
    g_auth = {"Authorization": f"Bearer {guest['token']}"}
    other = _rest(base, "POST", "/api/v1/guests", op, {**LINK, "name": "Other"}).json()

    async def listen(call: str | None = None, token: str = guest["token"]) -> list[tuple[str, str]]:
        """A new socket of a guest's page: what its listen is answered with, up to the pong of a ping after it."""
        async with websockets.connect(url, additional_headers={"Authorization": f"Bearer {token}"}) as ws:
            await ws.send(json.dumps({"op": "call", "kind": "listen", **({"call": call} if call else {})}))
            await ws.send(json.dumps({"op": "ping"}))
            got = []
            while (msg := json.loads(await asyncio.wait_for(ws.recv(), 5.0))).get("type") != "pong":
                if msg.get("type") == "call":
                    got.append((msg["event"], msg["call"]["state"] if msg["event"] == "state" else ""))
            return got

    async def main() -> dict[str, Any]:
        out: dict[str, Any] = {"before": await listen()}
        cid = (await asyncio.to_thread(_rest, base, "POST", "/api/v1/calls", g_auth, {})).json()["id"]
        out["ringing"] = await listen()
        assert (await asyncio.to_thread(_rest, base, "POST", f"/api/v1/calls/{cid}/accept", auth("tablet"))).is_success
        out["accepted"] = await listen()
        assert (await asyncio.to_thread(_rest, base, "POST", f"/api/v1/calls/{cid}/hangup", op)).is_success
        out["ended_asked"] = await listen(cid)
        out["other_link_asked"] = await listen(cid, other["token"])
        out["ended_not_asked"] = await listen()
        out["unknown_asked"] = await listen("0123456789ab")
        return out

    out = asyncio.run(main())
    assert out["before"] == [("listening", "")]
    assert out["ringing"] == [("listening", ""), ("state", "ringing")]
    assert out["accepted"] == [("listening", ""), ("state", "accepted")]
    assert out["ended_asked"] == [("listening", ""), ("state", "ended")]
    assert out["ended_not_asked"] == out["unknown_asked"] == out["other_link_asked"] == [("listening", "")]
