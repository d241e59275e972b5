"""/api/v1/apps: staff register third-party apps with scopes (the token is shown once), list and revoke them, and
read each app's audit log."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from fastapi import APIRouter, HTTPException, Path, Query
from pydantic import Field

from ..api.deps import allow, component
from ..api.schemas import Strict
from ..api.v1 import V1
from ..auth import Role
from ..scopes import APP_SCOPES, Scope
from .registry import APP_ID

router = APIRouter(prefix=V1 + "/apps", tags=["apps"])
AppsAdmin = Annotated[Role, allow(Scope.APPS_ADMIN)]
AppsDep = Annotated[Any, component("apps")]
AppId = Annotated[str, Path(pattern=APP_ID, description="the id POST /apps answered")]
AppScope = Literal[tuple(sorted(APP_SCOPES))]  # type: ignore[valid-type]  # the scopes an app may be granted


class AppBody(Strict):
    name: str = Field(..., min_length=1, max_length=80, description="the app's name, as the audit log and staff see it")
    scopes: list[AppScope] = Field(..., min_length=1, max_length=len(APP_SCOPES),
                                   description="what the app may do (README: 'Apps and scopes')")


@router.post("", status_code=201, summary="Register an app with its scopes; its token is in the answer, this once")
async def create_app(body: AppBody, apps: AppsDep, _: AppsAdmin) -> dict[str, Any]:
    return apps.register(body.name, list(body.scopes))


@router.get("", summary="Registered apps (revoked ones too), with their scopes and last use; never a token")
async def list_apps(apps: AppsDep, _: AppsAdmin) -> list[dict[str, Any]]:
    return apps.list()


@router.get("/{app_id}", summary="One app")
async def get_app(app_id: AppId, apps: AppsDep, _: AppsAdmin) -> dict[str, Any]:
    found = apps.get(app_id)
    if found is None:
        raise HTTPException(404, f"no app {app_id!r}")
    return found


@router.delete("/{app_id}", summary="Revoke an app: its token gets 401 from now on (it stays listed as revoked)")
async def revoke_app(app_id: AppId, apps: AppsDep, _: AppsAdmin) -> dict[str, Any]:
    found = apps.revoke(app_id)
    if found is None:
        raise HTTPException(404, f"no app {app_id!r}")
    return found


@router.get("/{app_id}/audit", summary="What the app did, newest first: each request, allowed or refused, and why")
async def audit(
    app_id: AppId, apps: AppsDep, _: AppsAdmin, limit: Annotated[int, Query(ge=1, le=10000)] = 100
) -> list[dict[str, Any]]:
    if apps.get(app_id) is None:
        raise HTTPException(404, f"no app {app_id!r}")
    return await apps.audit_log(app_id, limit)
