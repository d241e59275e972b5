"""A daemon start loads no library that only a later request needs (each costs start-to-serving time)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from conftest import TOKEN_ENV, write_sim_config

# loaded with their first use: QR codes (pairing, guest links), the MQTT client (a configured bridge's first
# connection), the approach's graph search, the map builder's optimiser and trees, the webhook sender's client
LATER = ("segno", "aiomqtt", "scipy.sparse", "scipy.optimize", "scipy.spatial", "httpx")

SCRIPT = """
import asyncio, json, sys
from pathlib import Path
import mobika_server.cli
from mobika_server.api.server import create_app
from mobika_server.config import load_config

app = create_app(load_config(Path(sys.argv[1])))

async def main():
    async with app.router.lifespan_context(app):
        assert app.state.robot is not None
        return sorted(m for m in json.loads(sys.argv[2]) if m in sys.modules)

print(json.dumps(asyncio.run(main())))
"""


def test_a_daemon_start_loads_none_of_what_later_requests_need(tmp_path: Path) -> None:
    cfg = write_sim_config(tmp_path)
    env = {"PATH": "/usr/bin:/bin", "PYTHONPATH": str(Path(__file__).resolve().parent.parent), **TOKEN_ENV}
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(cfg), json.dumps(LATER)], capture_output=True, text=True, env=env,
        timeout=120, check=False,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []
