"""What the mapping service knows of a recording without the MCAP library: whether a writer finished it, and the
error of a recording that cannot be written or read (the library loads with the first recording or build)."""

from __future__ import annotations

import os

from ..errors import MobikaError

MAGIC = b"\x89MCAP0\r\n"


class RecordingError(MobikaError):
    """A recording cannot be written or read."""


def is_finished(path: str | os.PathLike[str]) -> bool:
    """Cheap: the file ends with the MCAP magic (a writer that finished it wrote the footer and the magic)."""
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        if size < 2 * len(MAGIC):
            return False
        fh.seek(size - len(MAGIC))
        return fh.read(len(MAGIC)) == MAGIC
