"""A daemon start loads no library that only a later request needs (each costs start-to-serving time)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from conftest import write_sim_config
from daemon import report_once_serving

from mobika_server import grid_transforms
from mobika_server.deferred import UNUSED_AT_START

# loaded with their first use: QR codes (pairing, guest links), the MQTT client (a configured bridge's first
# connection), the approach's graph search, the map builder's optimiser and trees, the webhook sender's client, the
# MCAP library (the first recording, or the check of an interrupted one);
# pydantic.v1, which FastAPI imported to refuse v1 models in routes (api/fastapi_v1_check.py), never; what
# scipy's imports pull in that runs only when used (mobika_server/deferred.py); and scipy.ndimage and the scipy package,
# whose distance transforms, labels and filters the compiled grid transforms give (without them it computes them)
NDIMAGE = ("scipy", "scipy.ndimage")
LATER = ("segno", "aiomqtt", "scipy.sparse", "scipy.optimize", "scipy.spatial", "httpx", "mcap", "pydantic.v1",
         *(m for m in UNUSED_AT_START if m not in NDIMAGE), *(NDIMAGE if grid_transforms.compiled is not None else ()))

REPORT = """
from mobika_server.deferred import loaded
print("loaded:", json.dumps(sorted(m for m in json.loads(data[0]) if loaded(m))))
"""


def test_a_daemon_start_loads_none_of_what_later_requests_need(tmp_path: Path) -> None:
    lines = report_once_serving(write_sim_config(tmp_path), REPORT, json.dumps(LATER))
    assert "loaded: []" in lines, lines


def test_the_command_line_alone_loads_no_web_framework() -> None:
    """A command that does not serve (check-config, map, eval) pays no FastAPI import (the v1 check is applied where
    the routers import it)."""
    probe = "import sys, mobika_server.cli; print(sorted(m for m in ('fastapi', 'uvicorn') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60, check=False,
                         env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(Path(__file__).resolve().parent.parent)})
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["[]"]
