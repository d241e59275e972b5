"""Starts the real daemon as a subprocess (real uvicorn, real sockets) for stream and signal tests."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import httpx
from conftest import TOKEN_ENV, free_port


class Daemon:
    """``mobika-server --config CFG`` on a free port; ``stop()`` sends SIGTERM and returns the exit status."""

    def __init__(self, config: Path, extra_env: dict[str, str] | None = None, port: int | None = None) -> None:
        self.port = port or free_port()  # a port given: the daemon again where a browser page knows it
        self.log_path = config.parent / "daemon.log"
        self._log = self.log_path.open("w+", encoding="utf-8")
        self.base = f"http://127.0.0.1:{self.port}"
        env = {**os.environ, **TOKEN_ENV, **(extra_env or {})}
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "mobika_server", "--config", str(config), "--host", "127.0.0.1",
             "--port", str(self.port), "--log-level", "info"],
            env=env,
            stdout=self._log,
            stderr=subprocess.STDOUT,
        )
        self.started_in = self._wait_ready()

    def _wait_ready(self, timeout: float = 30.0) -> float:
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            if self.proc.poll() is not None:
                raise RuntimeError(f"daemon exited with {self.proc.returncode}:\n{self.output()}")
            try:
                r = httpx.get(self.base + "/api/v1/status", headers={"Authorization": "Bearer " + TOKEN_ENV["MOBIKA_TOKEN_OPERATOR"]}, timeout=1.0)
                if r.status_code == 200:
                    return time.monotonic() - t0
            except httpx.HTTPError:
                pass
            time.sleep(0.05)
        self.proc.kill()
        raise RuntimeError("daemon did not start serving in time")

    def stop(self, timeout: float = 10.0) -> tuple[int, float, str]:
        """SIGTERM; returns (exit status, seconds to exit, output)."""
        t0 = time.monotonic()
        self.proc.terminate()
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=10)
        elapsed = time.monotonic() - t0
        self._log.close()
        return self.proc.returncode, elapsed, self.output()

    def kill(self) -> None:
        """SIGKILL, as the OOM killer or a power cut ends the process: nothing of the shutdown runs."""
        self.proc.kill()
        self.proc.wait(timeout=10)
        self._log.close()

    def output(self) -> str:
        return self.log_path.read_text(encoding="utf-8")


# the daemon as ``python -m mobika_server`` runs it; once /api/v1/status answers, a thread runs the report (Python
# lines printing what a test checks, given the list ``data``) in the daemon's process and stops it with SIGINT
SERVING_SCRIPT = """
import gc, json, os, signal, sys, threading, time, urllib.request
port, report, data = sys.argv[2], sys.argv[3], sys.argv[4:]

def ask():
    auth = {"Authorization": "Bearer " + os.environ["MOBIKA_TOKEN_OPERATOR"]}
    req = urllib.request.Request(f"http://127.0.0.1:{port}/api/v1/status", headers=auth)
    while True:
        try:
            urllib.request.urlopen(req, timeout=5)
            break
        except OSError:
            time.sleep(0.05)
    try:
        exec(report, globals())
    finally:
        sys.stdout.flush()
        os.kill(os.getpid(), signal.SIGINT)

threading.Thread(target=ask, daemon=True).start()
sys.argv = ["mobika-server", "--config", sys.argv[1], "--port", port, "--log-level", "warning"]
import runpy
runpy.run_module("mobika_server", run_name="__main__")
"""


def report_once_serving(config: Path, report: str, *data: str) -> list[str]:
    """The lines the daemon (``config``, a free port) printed, ``report`` run in it once it served; it exits 0."""
    env = {"PATH": "/usr/bin:/bin", "PYTHONPATH": str(Path(__file__).resolve().parent.parent), **TOKEN_ENV}
    out = subprocess.run(
        [sys.executable, "-c", SERVING_SCRIPT, str(config), str(free_port()), report, *data],
        capture_output=True, text=True, env=env, timeout=120, check=False,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout.splitlines()
