"""The mood check-in against the real daemon (``python -m mobika_server`` in simulation, started here): the app
sets its kiosk page and registers its methods; a stream opened as the kiosk's bridge opens it (a tablet's ticket as
the app) records moods; bad input is -32602 naming the field; an app without tablet:home may not record; staff read
the results over JSON-RPC and on the app's own page (with the staff key only)."""

from __future__ import annotations

import asyncio
import json
import os
import secrets
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
import websockets

from mood_checkin.app import SCOPES, MoodApp

WORLDS = Path(os.environ.get("MOBIKA_WORLDS", Path(__file__).resolve().parents[3] / "config" / "worlds"))
TOKENS = {role: secrets.token_urlsafe(24) for role in ("operator", "tablet")}
STAFF_KEY = "staff-" + secrets.token_urlsafe(8)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module", params=["de", "en"])
def robot(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    tmp = tmp_path_factory.mktemp(f"mood-{request.param}")
    app_port, port = _free_port(), _free_port()
    cfg = tmp / "sim.toml"
    cfg.write_text(f"""
[server]
data_dir = "{tmp / 'data'}"
[auth]
generate = false
[sim]
world = "{WORLDS / 'care_home.toml'}"
[map]
file = "{WORLDS / 'care_home.yaml'}"
[tablet]
require_kiosk = false
language = "{request.param}"
redeem_per_client = 50
[apps]
page_origins = ["http://127.0.0.1:{app_port}"]
""", encoding="utf-8")
    env = {**os.environ, **{f"MOBIKA_TOKEN_{r.upper()}": t for r, t in TOKENS.items()}}
    with (tmp / "daemon.log").open("w") as log:
        proc = subprocess.Popen([sys.executable, "-m", "mobika_server", "--config", str(cfg), "--host", "127.0.0.1",
                                 "--port", str(port)], env=env, stdout=log, stderr=subprocess.STDOUT)
        base = f"http://127.0.0.1:{port}"
        try:
            deadline = time.monotonic() + 90.0  # a loaded machine may take long to start the daemon
            while True:
                assert proc.poll() is None, (tmp / "daemon.log").read_text()
                try:
                    if httpx.get(f"{base}/api/v1/status", headers=_bearer(TOKENS["operator"])).status_code == 200:
                        break
                except httpx.HTTPError:
                    pass
                assert time.monotonic() < deadline, "the daemon did not start"
                time.sleep(0.2)
            yield {"base": base, "app_port": app_port, "tmp": tmp, "lang": request.param}
        finally:
            proc.terminate()
            proc.wait(timeout=20)


def _bearer(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def _register(base: str, name: str, scopes: list[str]) -> dict[str, Any]:
    r = httpx.post(f"{base}/api/v1/apps", json={"name": name, "scopes": scopes}, headers=_bearer(TOKENS["operator"]))
    assert r.status_code == 201, r.text
    return r.json()


async def _rpc(ws: Any, method: str, params: Any, rid: int) -> dict[str, Any]:
    await ws.send(json.dumps({"jsonrpc": "2.0", "method": method, "params": params, "id": rid}))
    while True:
        msg = json.loads(await asyncio.wait_for(ws.recv(), 15.0))
        if isinstance(msg, dict) and msg.get("id") == rid:
            return msg


def _ws(base: str, ticket: str) -> str:
    return base.replace("http", "ws", 1) + f"/api/v1/ws?ticket={ticket}"


def test_moods_asked_on_the_tablet_are_recorded_and_shown_to_staff(robot: dict[str, Any]) -> None:
    base = robot["base"]
    registered = _register(base, "Mood check-in", SCOPES)
    app_id = registered["app"]["id"]
    mood = MoodApp(base, registered["token"], ("127.0.0.1", robot["app_port"]),
                   f"http://127.0.0.1:{robot['app_port']}", robot["tmp"] / "moods.sqlite3", STAFF_KEY)

    async def scenario() -> dict[str, Any]:
        out: dict[str, Any] = {}
        running = asyncio.create_task(mood.run())
        await asyncio.wait_for(mood.link.ready.wait(), 30.0)
        home = await asyncio.to_thread(httpx.get, f"{base}/api/v1/tablet/home", headers=_bearer(TOKENS["tablet"]))
        out["tiles"] = home.json()["apps"]
        # what the kiosk's bridge does: a ticket as the app (the tablet asks), a stream with the app's scopes
        r = await asyncio.to_thread(httpx.post, f"{base}/api/v1/tablet/apps/{app_id}/ticket",
                                    headers=_bearer(TOKENS["tablet"]))
        async with websockets.connect(_ws(base, r.json()["ticket"])) as bridge:
            out["ok"] = [await _rpc(bridge, "mood.record", {"resident_id": "anna", "mood": m}, i)
                         for i, m in enumerate((2, 4), start=1)]
            out["bad"] = await _rpc(bridge, "mood.record", {"mood": 9}, 3)
            out["home"] = await _rpc(bridge, "tablet.home", None, 4)
        other = _register(base, "Game", ["robot:read"])
        r = await asyncio.to_thread(httpx.post, f"{base}/api/v1/auth/ws-ticket", headers=_bearer(other["token"]))
        async with websockets.connect(_ws(base, r.json()["ticket"])) as game:
            out["refused"] = await _rpc(game, "mood.record", {"mood": 5}, 1)
        async with websockets.connect(base.replace("http", "ws", 1) + "/api/v1/ws",
                                      additional_headers=_bearer(TOKENS["operator"])) as staff:
            out["results"] = await _rpc(staff, "mood.results", {"days": 7}, 1)
        page = f"http://127.0.0.1:{robot['app_port']}"
        out["json"] = await asyncio.to_thread(httpx.get, f"{page}/results.json", headers=_bearer(STAFF_KEY))
        out["html"] = await asyncio.to_thread(httpx.get, f"{page}/results", params={"key": STAFF_KEY})
        out["no_key"] = await asyncio.to_thread(httpx.get, f"{page}/results.json")
        out["page"] = await asyncio.to_thread(httpx.get, f"{page}/mood/")
        running.cancel()
        await asyncio.gather(running, return_exceptions=True)
        return out

    out = asyncio.run(scenario())
    assert [t["title"] for t in out["tiles"]] == [{"de": "Wie geht es Ihnen?", "en": "How are you today?"}]
    assert out["tiles"][0]["url"] == f"http://127.0.0.1:{robot['app_port']}/mood/"
    assert [m["result"]["mood"] for m in out["ok"]] == [2, 4] and out["ok"][0]["result"]["label"] == "bad"
    # the robot relays the app's own error inside its -32050 "an app's method failed"
    assert out["bad"]["error"]["code"] == -32050 and "params.mood" in out["bad"]["error"]["message"]
    assert out["bad"]["error"]["data"]["app_error"]["code"] == -32602
    assert "result" in out["home"]  # the page asks who is at the robot: the app holds tablet:home
    assert out["refused"]["error"]["code"] == -32003 and "tablet:home" in out["refused"]["error"]["message"]
    [row] = out["results"]["result"]
    assert row["resident_id"] == "anna" and row["answers"] == 2 and row["mean"] == 3.0 and row["last"] == 4
    assert out["json"].status_code == 200 and out["json"].json() == out["results"]["result"]
    assert out["html"].status_code == 200 and "<td>anna</td>" in out["html"].text
    assert out["no_key"].status_code == 401
    assert out["page"].status_code == 200 and "mood.record" in out["page"].text
