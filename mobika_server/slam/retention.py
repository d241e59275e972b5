"""Retention of MCAP recordings: older than the configured days, or beyond the configured total size, they go."""

from __future__ import annotations

import logging
from pathlib import Path

log = logging.getLogger(__name__)


def prune_recordings(
    directory: Path, now: float, max_age: float | None, max_bytes: int | None, keep: set[Path]
) -> list[Path]:
    """Delete the recordings (``*.mcap``) in ``directory`` last written more than ``max_age`` [s] before ``now``
    [UNIX s], then the oldest until they take ``max_bytes`` at most; never one of ``keep`` (being written). None
    switches a rule off. Returns the files deleted, oldest first."""
    if not directory.is_dir():
        return []
    found = []
    for path in directory.glob("*.mcap"):
        try:
            st = path.stat()
        except OSError:
            continue
        if path.resolve() not in keep:
            found.append((st.st_mtime, st.st_size, path))
    found.sort()
    total = sum(size for _, size, _ in found) + sum(p.stat().st_size for p in keep if p.is_file())
    gone = []
    for mtime, size, path in found:
        old = max_age is not None and now - mtime > max_age
        over = max_bytes is not None and total > max_bytes
        if not (old or over):
            continue
        try:
            path.unlink()
        except OSError as err:
            log.warning("recording %s could not be deleted: %s", path, err.strerror or err)
            continue
        total -= size
        gone.append(path)
    return gone
