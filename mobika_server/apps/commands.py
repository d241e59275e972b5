"""`mobika-server app add|list|revoke`: apps in the app file; a running daemon sees a change at its next request."""

from __future__ import annotations

import argparse

from ..config import Config
from ..errors import InvalidRequest
from ..scopes import APP_SCOPES
from ..store.db import utc_now
from .registry import AppFile


def add_parser(sub: argparse._SubParsersAction) -> None:
    ap = sub.add_parser("app", help="third-party apps: scoped tokens (README: 'Apps and scopes')")
    asub = ap.add_subparsers(dest="app_cmd", required=True)
    aa = asub.add_parser("add", help="register an app; prints its token once")
    aa.add_argument("name", help="the app's name (\"Mood check-in\")")
    aa.add_argument("--scope", action="append", required=True, dest="scopes", metavar="SCOPE",
                    help=f"a scope to grant (repeat for more): {', '.join(sorted(APP_SCOPES))}")
    asub.add_parser("list", help="registered apps: id, name, scopes, created, revoked")
    ar = asub.add_parser("revoke", help="revoke an app's token")
    ar.add_argument("id", help="the app's id (see list)")


def run(args: argparse.Namespace, cfg: Config) -> int:
    apps = AppFile(cfg.data_dir() / cfg.apps.file, cfg.apps.max_apps)
    if args.app_cmd == "list":
        for app in sorted(apps.apps().values(), key=lambda a: a.created):
            state = f"revoked {app.revoked}" if app.revoked else "active"
            print(f"{app.id}\t{app.name}\t{','.join(sorted(app.scopes))}\t{app.created}\t{state}")
        return 0
    if args.app_cmd == "revoke":
        app = apps.revoke(args.id, utc_now())
        if app is None:
            raise InvalidRequest("id", f"no app {args.id!r}")
        print(f"revoked {app.id} ({app.name}); a running daemon refuses its token from its next request")
        return 0
    app, token = apps.add(args.name, args.scopes, utc_now())
    print(f"registered {app.id} ({app.name}): {', '.join(sorted(app.scopes))}")
    print(f"token (shown once, keep it secret): {token}")
    return 0
