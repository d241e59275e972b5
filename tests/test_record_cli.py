"""``mobika-server record OUT.mcap``: the real daemon records its whole run and finishes the file on SIGTERM."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx
from conftest import TOKEN_ENV, free_port, write_sim_config

from mobika_server.slam.recording import read_recording

READY_TIMEOUT = 60.0  # [s] start-up on a loaded machine
RUN = 3.0  # [s] of recording


def test_record_a_run(tmp_path: Path) -> None:
    cfg = write_sim_config(tmp_path)
    out = tmp_path / "run.mcap"
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    auth = {"Authorization": "Bearer " + TOKEN_ENV["MOBIKA_TOKEN_OPERATOR"]}
    with (tmp_path / "daemon.log").open("w") as log:
        proc = subprocess.Popen(
            [sys.executable, "-m", "mobika_server", "--config", str(cfg), "--host", "127.0.0.1", "--port", str(port),
             "--log-level", "warning", "record", str(out)],
            env={**os.environ, **TOKEN_ENV}, stdout=log, stderr=subprocess.STDOUT,
        )
        try:
            deadline = time.monotonic() + READY_TIMEOUT
            while True:
                assert proc.poll() is None, (tmp_path / "daemon.log").read_text()
                try:
                    st = httpx.get(base + "/api/v1/mapping", headers=auth, timeout=1.0)
                    if st.status_code == 200:
                        break
                except httpx.HTTPError:
                    pass
                assert time.monotonic() < deadline, "the daemon did not start"
                time.sleep(0.1)
            assert st.json()["state"] == "recording" and st.json()["recording"]["path"] == str(out)
            t_end = time.monotonic() + RUN
            while time.monotonic() < t_end:
                httpx.post(base + "/api/v1/teleop", headers=auth, json={"linear": 0.2, "angular": 0.3}, timeout=2.0)
                time.sleep(0.2)
        finally:
            proc.send_signal(signal.SIGTERM)
            code = proc.wait(timeout=20)
    assert code == 0, (tmp_path / "daemon.log").read_text()
    rec = read_recording(out)
    assert len(rec.scans) >= 10 and rec.virtual_scans >= 3
    moved = abs(rec.odometry[-1, 2] - rec.odometry[0, 2]) + abs(rec.odometry[-1, 0] - rec.odometry[0, 0])
    assert moved > 0.05, rec.odometry[[0, -1]]
