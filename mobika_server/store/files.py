"""The robot's files on disk: a private data folder (0700), private files (0600), rotated database backups."""

from __future__ import annotations

import contextlib
import os
import sqlite3
from pathlib import Path

BACKUPS = 3  # database copies kept: NAME.1 (newest) … NAME.3


def private_dir(path: Path) -> None:
    """Create ``path`` (and parents) readable only by the robot's user; tighten it if it exists and is ours."""
    path.mkdir(mode=0o700, parents=True, exist_ok=True)
    if path.stat().st_uid == os.getuid():
        path.chmod(0o700)


def private_file(path: Path) -> None:
    """Create ``path`` empty with mode 0600 if it is missing, else tighten its mode to 0600 if it is ours."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        if path.stat().st_uid == os.getuid():
            path.chmod(0o600)
        return
    os.close(fd)


def write_private(path: Path, text: str) -> None:
    """Replace ``path`` with ``text`` atomically, mode 0600 from the first byte."""
    tmp = path.with_name(path.name + ".tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def backup_path(db: Path, n: int) -> Path:
    return db.with_name(f"{db.name}.{n}")


def rotate_backup(conn: sqlite3.Connection, db: Path, keep: int = BACKUPS) -> Path:
    """Copy the open database to ``NAME.1`` with SQLite's online backup, shifting older copies up to ``keep``."""
    with contextlib.suppress(FileNotFoundError):
        backup_path(db, keep).unlink()
    for n in range(keep - 1, 0, -1):
        with contextlib.suppress(FileNotFoundError):
            backup_path(db, n).rename(backup_path(db, n + 1))
    target = backup_path(db, 1)
    private_file(target)
    dest = sqlite3.connect(target)
    try:
        conn.backup(dest)
    finally:
        dest.close()
    return target
