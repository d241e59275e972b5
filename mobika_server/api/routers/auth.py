"""Who am I, staff login and logout, and one-shot tickets for browser WebSocket URLs."""

import asyncio
import math
import time
from typing import Any

from fastapi import APIRouter, HTTPException, Request
from pydantic import Field

from ..deps import RobotDep, RoleDep, bearer_token
from ..schemas import Strict
from ..v1 import V1

router = APIRouter(prefix=V1 + "/auth", tags=["auth"])
LOGIN_PATH = "/api/v1/auth/login"  # public: it takes no token


class LoginBody(Strict):
    username: str = Field(..., min_length=1, max_length=64, description="the staff account's user name")
    password: str = Field(..., min_length=1, max_length=256, description="its password")


@router.get("/whoami", summary="The role of the presented token, and the staff member's name for a staff login")
async def whoami(request: Request, robot: RobotDep, role: RoleDep) -> dict[str, Any]:
    app = robot.tokens.app_of(bearer_token(request))
    if app is not None:  # an app token: which app, and what it may do
        return {"role": role.value, "session": False, "app": app.id, "name": app.name, "scopes": sorted(app.scopes)}
    session = robot.tokens.staff_of(bearer_token(request))
    if session is None:
        return {"role": role.value, "session": False}
    return {"role": role.value, "session": True, "username": session.username, "name": session.name}


@router.post(
    "/login", summary="Sign in as a staff account: a bearer token naming the person (no token needed)",
    responses={429: {"description": "five failed logins of this user name within a minute: try again later"}},
)
async def login(body: LoginBody, robot: RobotDep) -> dict[str, Any]:
    wait = robot.staff.throttle.wait(body.username, time.monotonic())
    if wait > 0:
        raise HTTPException(429, f"too many failed logins for this user: try again in {math.ceil(wait)} s",
                            headers={"Retry-After": str(math.ceil(wait))})
    async with robot.staff.one_at_a_time:  # scrypt takes ~16 MiB and tens of ms: a flood uses one core
        user = await asyncio.to_thread(robot.staff.check, body.username, body.password)  # scrypt: off the loop
    if user is None:
        robot.staff.throttle.failed(body.username, time.monotonic())
        raise HTTPException(401, "wrong user name or password")
    robot.staff.throttle.succeeded(body.username)
    token = robot.tokens.sessions.open(user)
    return {"token": token, "role": user.role.value, "username": user.username, "name": user.name,
            "expires_in": robot.tokens.sessions.ttl}


@router.post("/logout", summary="End this staff login (its token stops working)")
async def logout(request: Request, robot: RobotDep, _: RoleDep) -> dict[str, Any]:
    return {"closed": robot.tokens.sessions.close(bearer_token(request))}


@router.post("/ws-ticket", summary="A short-lived, one-shot ticket: /api/v1/ws?ticket=...")
async def ws_ticket(request: Request, robot: RobotDep, role: RoleDep) -> dict[str, Any]:
    token = bearer_token(request)
    app = robot.tokens.app_of(token)
    ticket = robot.tokens.issue_ticket(role, device=robot.tokens.device_of(token), app=None if app is None else app.id)
    return {"ticket": ticket, "expires_in": robot.tokens.ticket_ttl, "role": role.value}
