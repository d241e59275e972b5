"""Issue 8 at start-up: one line and exit 2 for a bad store or data folder; private files; backups; the banner."""

from __future__ import annotations

import os
import sqlite3
import stat
import subprocess
import sys

import pytest
from conftest import TOKEN_ENV, write_sim_config

from mobika_server.api.server import login_hint
from mobika_server.auth import load_tokens
from mobika_server.clock import run_virtual
from mobika_server.config import load_config
from mobika_server.errors import StoreError
from mobika_server.messages import Pose2D
from mobika_server.store.db import Store
from mobika_server.store.files import backup_path


def _run_daemon(config, env=None, timeout=60):
    return subprocess.run(
        [sys.executable, "-m", "mobika_server", "--config", str(config), "--port", "0"],
        env={**os.environ, **TOKEN_ENV, **(env or {})},
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_a_corrupt_database_is_one_line_naming_the_file_and_exit_2(tmp_path):
    config = write_sim_config(tmp_path)
    data = tmp_path / "data"
    data.mkdir()
    (data / "mobika.sqlite3").write_bytes(b"this is not a database, it was overwritten " * 200)
    proc = _run_daemon(config)
    assert proc.returncode == 2
    errors = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(errors) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert str(data / "mobika.sqlite3") in errors[0]
    assert "not a usable database" in errors[0] and "mobika.sqlite3.1" in errors[0]


def test_a_data_folder_that_cannot_be_created_is_one_line_and_exit_2(tmp_path):
    blocker = tmp_path / "data"
    blocker.write_text("a file where the data folder should be")
    proc = _run_daemon(write_sim_config(tmp_path))
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(errors) == 1 and str(blocker) in errors[0]


def test_data_files_are_private_and_no_credentials_file_when_all_tokens_come_from_the_environment(tmp_path):
    data = tmp_path / "data"
    load_tokens(data / "tokens.json", True, TOKEN_ENV)
    assert not (data / "credentials.txt").exists() and not (data / "tokens.json").exists()
    env = {k: v for k, v in TOKEN_ENV.items() if "APP" not in k}
    _, generated = load_tokens(data / "tokens.json", True, env)
    assert set(generated) == {"app"}
    for name in ("tokens.json", "credentials.txt"):
        assert stat.S_IMODE((data / name).stat().st_mode) == 0o600
    assert stat.S_IMODE(data.stat().st_mode) == 0o700

    async def main():
        store = Store(data / "mobika.sqlite3")
        await store.open()
        await store.save_pose(Pose2D(1.0, 2.0, 0.5))
        await store.close()

    run_virtual(main())
    for path in data.iterdir():
        if path.name.startswith("mobika.sqlite3"):
            assert stat.S_IMODE(path.stat().st_mode) == 0o600, path


def test_a_backup_is_kept_and_restores_the_named_locations_after_the_file_is_lost(tmp_path):
    db = tmp_path / "data" / "mobika.sqlite3"

    async def first():
        store = Store(db)
        await store.open()
        await store.put_location("kitchen", Pose2D(3.0, 4.0, 0.0))
        await store.close()

    async def second():
        store = Store(db)
        await store.open()  # the backup taken here holds the kitchen
        await store.close()

    run_virtual(first())
    backup_path(db, 1).unlink()
    run_virtual(second())
    db.write_bytes(b"\0" * 4096)
    with pytest.raises(StoreError, match="not a usable database"):
        Store.check(db)
    db.unlink()
    for suffix in ("-wal", "-shm"):
        db.with_name(db.name + suffix).unlink(missing_ok=True)
    backup_path(db, 1).rename(db)

    async def restored():
        store = Store(db)
        await store.open()
        try:
            return await store.locations()
        finally:
            await store.close()

    assert "kitchen" in run_virtual(restored())
    with sqlite3.connect(db) as conn:
        assert conn.execute("PRAGMA quick_check").fetchone()[0] == "ok"


def test_the_banner_never_prints_a_link_whose_token_the_environment_overrides(tmp_path):
    cfg = load_config(write_sim_config(tmp_path))
    stale = {"operator": "generated-earlier-token-xyz"}
    text = login_hint(cfg, "127.0.0.1", 8080, stale, TOKEN_ENV)
    assert "generated-earlier-token-xyz" not in text
    assert "MOBIKA_TOKEN_OPERATOR" in text
    text = login_hint(cfg, "127.0.0.1", 8080, stale, {})
    assert "#token=generated-earlier-token-xyz" in text
