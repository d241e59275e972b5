"""The garbage collector, off while the daemon starts, is on again once it serves and after any other command."""

from __future__ import annotations

import gc
import subprocess
import sys
from pathlib import Path

from conftest import write_sim_config
from daemon import report_once_serving

from mobika_server.cli import main


def test_a_daemon_started_with_python_m_collects_garbage_once_it_serves(tmp_path: Path) -> None:
    lines = report_once_serving(write_sim_config(tmp_path), 'print("serving, collector on:", gc.isenabled())')
    assert "serving, collector on: True" in lines, lines


def test_a_command_other_than_serving_runs_with_the_collector_on(tmp_path: Path) -> None:
    cfg = write_sim_config(tmp_path)
    gc.disable()  # as ``python -m mobika_server`` leaves it
    try:
        assert main(["check-config", str(cfg)]) == 0
        assert gc.isenabled()
    finally:
        gc.enable()


def test_the_installed_command_starts_as_python_m_does_with_the_collector_off_through_the_imports() -> None:
    import tomllib

    scripts = tomllib.loads((Path(__file__).resolve().parent.parent / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["mobika-server"] == "mobika_server.launch:main"  # what the systemd unit's ExecStart runs
    probe = ("import gc, sys; import mobika_server.launch as l; import mobika_server.cli as c; "
             "c.main = lambda argv=None: print('collector during the command:', gc.isenabled()) or 0; "
             "sys.exit(l.main())")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60, check=False,
                         env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(Path(__file__).resolve().parent.parent)})
    assert out.returncode == 0, out.stderr[-2000:]
    assert "collector during the command: False" in out.stdout
