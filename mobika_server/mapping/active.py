"""Which map is active across restarts: a built map made active is recorded in the data dir (active_map.json)."""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import MapError
from ..store.db import utc_now
from ..store.files import write_private
from .grid import OccupancyGrid
from .map_io import load_map

ACTIVE_FILE = "active_map.json"
log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class ActiveMap:
    """The map made active (absolute path), the ``[map] file`` configured when it was, and when."""

    map: Path
    configured: Path
    activated_at: str


def save_active(data_dir: Path, map_path: Path, configured: Path) -> None:
    """Record ``map_path`` as the active map (atomically); raises MapError if the file cannot be written."""
    rec = {"map": str(Path(map_path).resolve()), "configured": str(Path(configured).resolve()), "activated_at": utc_now()}
    try:
        write_private(data_dir / ACTIVE_FILE, json.dumps(rec, indent=1) + "\n")
    except OSError as err:
        raise MapError(f"cannot record the active map in {data_dir / ACTIVE_FILE}: {err.strerror or err}") from err


def load_active(data_dir: Path) -> ActiveMap | None:
    """The recorded active map, None if none was recorded; MapError naming the file if the record is unreadable."""
    path = data_dir / ACTIVE_FILE
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError) as err:
        raise MapError(f"{path}: cannot read the active-map record ({err})") from err
    try:
        rec = json.loads(text)
        fields = {k: rec[k] for k in ("map", "configured", "activated_at")}
    except (json.JSONDecodeError, TypeError, KeyError) as err:
        raise MapError(f"{path}: not an active-map record ({type(err).__name__}: {err})") from err
    if not all(isinstance(v, str) and v for v in fields.values()):
        raise MapError(f"{path}: map, configured and activated_at must be non-empty strings")
    return ActiveMap(Path(fields["map"]), Path(fields["configured"]), fields["activated_at"])


def clear_active(data_dir: Path) -> None:
    """Forget the recorded active map (the configured one is used from the next start)."""
    (data_dir / ACTIVE_FILE).unlink(missing_ok=True)


@dataclass(frozen=True, slots=True)
class StartMap:
    """The map a start comes up on: its grid and file, the activation it came from (or None), and why a recorded
    activation was not used (or None)."""

    grid: OccupancyGrid
    path: Path
    activated: dict[str, Any] | None
    fallback: dict[str, Any] | None


def start_map(configured: Path, data_dir: Path) -> StartMap:
    """The map of this start (blocking): the one last activated if it loads and ``[map] file`` is still
    ``configured`` as then, else the configured map; a recorded map that does not load is logged and returned as
    ``fallback``, never fatal (the configured map's own MapError is)."""
    try:
        rec = load_active(data_dir)
    except MapError as err:
        rec, problem, activated = None, str(err), None
    else:
        problem, activated = None, None if rec is None else str(rec.map)
    if rec is not None and rec.configured != configured.resolve():
        log.info("[map] file is %s, not %s as when %s was activated: using the configured map",
                 configured, rec.configured, rec.map)
        clear_active(data_dir)
    elif rec is not None:
        try:
            grid = load_map(rec.map)
        except MapError as err:
            problem = str(err)
        else:
            log.info("the activated map %s (since %s) is the active one", rec.map, rec.activated_at)
            return StartMap(grid, rec.map, {"map": str(rec.map), "at": rec.activated_at}, None)
    fallback = None
    if problem is not None:
        log.error("the activated map cannot be used (%s): falling back to the configured map %s", problem, configured)
        fallback = {"activated": activated, "error": problem}
    return StartMap(load_map(configured), configured, None, fallback)
