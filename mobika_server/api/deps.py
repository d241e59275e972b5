"""Dependencies of the routers: the robot owned by the app's lifespan, and scope checks on bearer tokens."""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import TYPE_CHECKING, Annotated, Any, TypeVar

from fastapi import Depends, HTTPException, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from ..auth import Role
from ..scopes import MOTION, Principal, Scope, role_principal
from .operations import operation_name
from .rpc.inprocess import PRINCIPAL_KEY

if TYPE_CHECKING:  # components import these dependencies while the runtime imports the component registry
    from ..runtime import Robot

C = TypeVar("C", bound=Callable[..., Any])


def evaluated(call: C) -> C:
    """``call`` with the signature FastAPI reads, its parameters' annotations evaluated once, kept as its
    ``__signature__``: FastAPI evaluates a dependency's string annotations at every route using it, and get_robot's
    twice (its return type is a TYPE_CHECKING import) — 1,060 signatures for 122 routes. The return annotation, which
    FastAPI reads only of an endpoint, is left as written."""
    sig = inspect.signature(call)
    names = getattr(inspect.unwrap(call), "__globals__", {})
    params = [
        p.replace(annotation=eval(p.annotation, names)) if isinstance(p.annotation, str) else p
        for p in sig.parameters.values()
    ]
    call.__signature__ = sig.replace(parameters=params)  # type: ignore[attr-defined]
    return call


_bearer = evaluated(HTTPBearer(auto_error=False, description="a role token: Authorization: Bearer <token>"))


@evaluated
async def get_robot(request: Request) -> Robot:
    robot = getattr(request.app.state, "robot", None)
    if robot is None:
        raise HTTPException(503, "the robot is not running")
    return robot


RobotDep = Annotated[Any, Depends(get_robot)]


def principal_for(robot: Any, token: str) -> Principal | None:
    """Who holds ``token``: a role, device or staff token as its role's scopes, an app token as its app's scopes."""
    role = robot.tokens.role_of(token) if token else None
    if role is None:
        return None
    app = robot.tokens.app_of(token)
    return role_principal(role) if app is None else Principal(Role.APP, app.scopes, app.id, app.name)


@evaluated
async def get_principal(
    request: Request, robot: RobotDep, creds: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]
) -> Principal:
    injected = request.scope.get(PRINCIPAL_KEY)  # a JSON-RPC call of an authenticated stream, in-process
    if isinstance(injected, Principal):
        request.state.principal = injected
        return injected
    if creds is None or not creds.credentials:
        raise HTTPException(401, "missing bearer token", headers={"WWW-Authenticate": "Bearer"})
    principal = principal_for(robot, creds.credentials)
    if principal is None:
        raise HTTPException(401, "unknown token", headers={"WWW-Authenticate": "Bearer"})
    request.state.principal = principal
    return principal


PrincipalDep = Annotated[Principal, Depends(get_principal)]


@evaluated
async def get_role(principal: PrincipalDep) -> Role:
    return principal.role


RoleDep = Annotated[Role, Depends(get_role)]


def bearer_token(request: Request) -> str:
    """The bearer token of a request that passed ``get_role`` ("" without one)."""
    header = request.headers.get("authorization", "")
    return header[7:].strip() if header.lower().startswith("bearer ") else ""


def staff_name(request: Request) -> str | None:
    """The signed-in staff member's name ("Schwester Maria") of a request that passed ``get_role``, else None."""
    robot = getattr(request.app.state, "robot", None)
    session = None if robot is None else robot.tokens.staff_of(bearer_token(request))
    return None if session is None else session.name


def actor(request: Request, role: Role, named: str | None = None) -> str:
    """Who does this: the staff member's name for a staff login, else the name the body gives, else the role."""
    return staff_name(request) or named or role.value


def allow(*scopes: Scope):
    """A dependency admitting a token holding any of ``scopes`` (403 otherwise); it gives the caller's role.

    A motion scope used by an app needs the control lease too (409 while staff, the emergency flow or a guest's call
    holds it); used by staff or the tablet, it takes the lease from an app. An app's every use is audited.
    """

    wanted = frozenset(scopes)
    names = ", ".join(sorted(wanted))

    @evaluated
    async def check(request: Request, robot: RobotDep, principal: PrincipalDep) -> Role:
        granted = wanted & principal.scopes
        apps = robot.components.get("apps") if principal.app is not None else None
        if not granted:
            if apps is not None:
                apps.audit(principal, operation_name(request), "refused")
            raise HTTPException(403, f"{principal.who()} may not do this (needs scope: {names})")
        if granted <= MOTION:
            if apps is not None:
                apps.claim_motion(principal, operation_name(request))
            elif principal.app is None:
                robot.lease.drop_rank("app")
        if apps is not None:
            apps.audit(principal, operation_name(request), "allowed")
        return principal.role

    check.scopes = wanted  # type: ignore[attr-defined]  # what operations.declared_scopes finds on a route
    return Depends(check)


def component(name: str):
    """A dependency giving the running component ``name`` (503 while the robot is not running)."""

    @evaluated
    async def get(robot: RobotDep):
        comp = robot.components.get(name)
        if comp is None:
            raise HTTPException(503, f"the {name} service is not running")
        return comp

    return Depends(get)
