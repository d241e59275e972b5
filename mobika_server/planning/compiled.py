"""The compiled grid searches (``_gridsearch.c``, built by ``pip install`` when a C compiler is present), or None."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

try:
    from mobika_server.planning import _gridsearch as gridsearch
except ImportError:  # no compiler at install: the planners use their numpy/scipy searches
    gridsearch = None


@contextmanager
def fallback() -> Iterator[None]:
    """Within it the planners run their numpy/scipy searches, as without the extension (the benches compare)."""
    global gridsearch
    saved, gridsearch = gridsearch, None
    try:
        yield
    finally:
        gridsearch = saved


def name() -> str:
    """Which grid searches run: 'compiled' or 'numpy'."""
    return "numpy" if gridsearch is None else "compiled"
