"""`mood-checkin --robot URL --token TOKEN --public-url URL`: run the app (its page on the tablet, its methods on the
robot's stream, the staff page at /results)."""

from __future__ import annotations

import argparse
import asyncio
import logging
import os
from pathlib import Path

from .app import MoodApp


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="mood-checkin", description=__doc__)
    ap.add_argument("--robot", required=True, help="the robot's base URL (http://robot.local:8080)")
    ap.add_argument("--token", default=os.environ.get("MOOD_APP_TOKEN"),
                    help="the app's token from 'mobika-server app add' (default: $MOOD_APP_TOKEN)")
    ap.add_argument("--listen", default="0.0.0.0:8100", help="host:port this app's pages are served on")
    ap.add_argument("--public-url", required=True,
                    help="where the tablet reaches this app (http://192.0.2.7:8100), one of [apps] page_origins")
    ap.add_argument("--db", type=Path, default=Path("moods.sqlite3"), help="the app's own SQLite file")
    ap.add_argument("--staff-key", default=os.environ.get("MOOD_STAFF_KEY"),
                    help="the key staff give to see /results (default: $MOOD_STAFF_KEY)")
    args = ap.parse_args(argv)
    if not args.token or not args.staff_key:
        ap.error("--token and --staff-key (or $MOOD_APP_TOKEN and $MOOD_STAFF_KEY) are required")
    host, _, port = args.listen.rpartition(":")
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    app = MoodApp(args.robot, args.token, (host, int(port)), args.public_url, args.db, args.staff_key)
    try:
        asyncio.run(app.run())
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
