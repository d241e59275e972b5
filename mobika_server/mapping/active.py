"""Which map is active across restarts: a built map made active is recorded in the data dir (active_map.json)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from ..errors import MapError
from ..store.db import utc_now
from ..store.files import write_private

ACTIVE_FILE = "active_map.json"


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
