"""Issue 22: the daemon killed (-9) mid-recording; ``map build`` uses what was flushed; the restart reports it."""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import httpx
from conftest import TOKEN_ENV, auth, free_port, write_sim_config

from mobika_server.slam.mcap_scan import scan_file

READY_TIMEOUT = 60.0  # [s] start-up on a loaded machine
FLUSHED_TIMEOUT = 60.0  # [s] for the first flushes to reach the file
# the recording flushed every 0.5 s, not 2 s: its 30 scans reach the disk sooner; what is kept at a kill is the same
FLUSH = "[mapping]\nflush_interval = 0.5\n"


def _start(cfg: Path, port: int, log: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "mobika_server", "--config", str(cfg), "--host", "127.0.0.1", "--port", str(port),
         "--log-level", "warning"],
        env={**os.environ, **TOKEN_ENV}, stdout=log.open("a"), stderr=subprocess.STDOUT,
    )


def _ready(proc: subprocess.Popen, base: str, log: Path) -> None:
    deadline = time.monotonic() + READY_TIMEOUT
    while True:
        assert proc.poll() is None, log.read_text()
        try:
            if httpx.get(base + "/api/v1/mapping", headers=auth("operator"), timeout=1.0).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        assert time.monotonic() < deadline, "the daemon did not start"
        time.sleep(0.1)


def _flushed(path: Path) -> dict:
    return scan_file(path).counts if path.exists() and path.stat().st_size > 8 else {}


def test_a_recording_killed_with_the_daemon_is_built_and_reported_at_the_restart(tmp_path: Path) -> None:
    cfg = write_sim_config(tmp_path, extra=FLUSH)
    log = tmp_path / "daemon.log"
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    op = auth("operator")
    rec = tmp_path / "data" / "recordings" / "hall.mcap"
    proc = _start(cfg, port, log)
    try:
        _ready(proc, base, log)
        assert httpx.post(base + "/api/v1/mapping/start", headers=op, json={"name": "hall"}).status_code == 200
        deadline = time.monotonic() + FLUSHED_TIMEOUT
        while (seen := _flushed(rec)).get("/scan", 0) < 30:
            assert time.monotonic() < deadline, f"nothing flushed to {rec}: {seen}"
            httpx.post(base + "/api/v1/teleop", headers=op, json={"linear": 0.2, "angular": 0.3}, timeout=2.0)
            time.sleep(0.2)
    finally:
        proc.kill()  # kill -9: no finish, no summary
        proc.wait(timeout=20)
    assert stat.S_IMODE(rec.stat().st_mode) == 0o600 and stat.S_IMODE(rec.parent.stat().st_mode) == 0o700

    built = subprocess.run(
        [sys.executable, "-m", "mobika_server", "map", "build", str(rec), str(tmp_path / "hall.yaml"), "--json"],
        capture_output=True, text=True, timeout=300,
    )
    assert built.returncode == 0, built.stderr
    used = json.loads(built.stdout.splitlines()[-1])["recording"]
    assert used["complete"] is False and used["counts"]["/scan"] >= seen["/scan"], used
    assert "recovered an interrupted recording" in built.stdout

    proc = _start(cfg, port, log)
    try:
        _ready(proc, base, log)
        deadline = time.monotonic() + READY_TIMEOUT
        while (st := httpx.get(base + "/api/v1/mapping", headers=op).json())["interrupted"][0]["state"] == "checking":
            assert time.monotonic() < deadline
            time.sleep(0.2)
        found = st["interrupted"]
        assert len(found) == 1 and found[0]["name"] == "hall" and found[0]["path"] == str(rec), found
        assert found[0]["state"] == "interrupted" and found[0]["messages"] == used["messages"], found
        again = httpx.post(base + "/api/v1/mapping/start", headers=op, json={"name": "hall"})
        assert again.status_code == 409 and "hall" in again.json()["error"]["message"], again.text
        assert scan_file(rec).messages == used["messages"]  # untouched
        over = httpx.post(base + "/api/v1/mapping/start", headers=op, json={"name": "hall", "overwrite": True})
        assert over.status_code == 200 and over.json()["interrupted"] == [], over.text
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=20)
    reported = [line for line in log.read_text().splitlines() if "hall.mcap: interrupted recording" in line]
    assert len(reported) == 1 and f"{used['messages']} messages" in reported[0], reported  # once, not per restart
