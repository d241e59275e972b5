"""Which app a request about ``/apps/{app_id}/…`` may manage: its own, or any for staff."""

from __future__ import annotations

from typing import Any

from fastapi import HTTPException, Request


def owned_app(request: Request, apps: Any, app_id: str, manages: str) -> Any:
    """The live app ``app_id`` if the caller may manage its ``manages`` (itself, or staff); 403/404 otherwise."""
    principal = request.state.principal
    if principal.app is not None and principal.app != app_id:
        raise HTTPException(403, f"{principal.who()} {manages} (its id is {principal.app})")
    app = apps.file.by_id(app_id)
    if app is None:
        raise HTTPException(404, f"no app {app_id!r}")
    return app
