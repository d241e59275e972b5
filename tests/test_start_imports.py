"""A daemon start loads no library that only a later request needs (each costs start-to-serving time)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from conftest import TOKEN_ENV, free_port, write_sim_config

from mobika_server.deferred import UNUSED_AT_START

# loaded with their first use: QR codes (pairing, guest links), the MQTT client (a configured bridge's first
# connection), the approach's graph search, the map builder's optimiser and trees, the webhook sender's client;
# pydantic.v1, which FastAPI imported to refuse v1 models in routes (api/fastapi_v1_check.py), never; and what
# scipy.ndimage's import pulls in that runs only when used (mobika_server/deferred.py)
LATER = ("segno", "aiomqtt", "scipy.sparse", "scipy.optimize", "scipy.spatial", "httpx", "pydantic.v1",
         *UNUSED_AT_START)

# the daemon as ``python -m mobika_server`` runs it; a thread lists what is loaded once /api/v1/status answers
SCRIPT = """
import json, os, signal, sys, threading, time, urllib.request
port, later = sys.argv[2], json.loads(sys.argv[4])

def ask():
    auth = {"Authorization": "Bearer " + sys.argv[3]}
    req = urllib.request.Request(f"http://127.0.0.1:{port}/api/v1/status", headers=auth)
    while True:
        try:
            urllib.request.urlopen(req, timeout=5)
            break
        except OSError:
            time.sleep(0.05)
    from mobika_server.deferred import loaded
    print("loaded:", json.dumps(sorted(m for m in later if loaded(m))), flush=True)
    os.kill(os.getpid(), signal.SIGINT)

threading.Thread(target=ask, daemon=True).start()
sys.argv = ["mobika-server", "--config", sys.argv[1], "--port", port, "--log-level", "warning"]
import runpy
runpy.run_module("mobika_server", run_name="__main__")
"""


def test_a_daemon_start_loads_none_of_what_later_requests_need(tmp_path: Path) -> None:
    cfg = write_sim_config(tmp_path)
    env = {"PATH": "/usr/bin:/bin", "PYTHONPATH": str(Path(__file__).resolve().parent.parent), **TOKEN_ENV}
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(cfg), str(free_port()), TOKEN_ENV["MOBIKA_TOKEN_OPERATOR"],
         json.dumps(LATER)], capture_output=True, text=True, env=env, timeout=120, check=False,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert "loaded: []" in out.stdout.splitlines(), out.stdout
