"""Every error leaves the API as {"error": {"code", "message"}} with a 4xx status naming what is wrong."""

from __future__ import annotations

import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException

from ..errors import DeviceError, InvalidRequest, MobikaError, StoreError
from ..store.db import utc_now
from ..runtime import AxisError


log = logging.getLogger(__name__)


def error_body(code: str, message: str, **extra: Any) -> dict[str, Any]:
    return {"error": {"code": code, "message": message, **extra}}


def _field(loc: tuple[Any, ...] | list[Any]) -> str:
    parts = [str(p) for p in loc if p not in ("body",)]
    return ".".join(parts) or "body"


def _describe(err: dict[str, Any]) -> str:
    field = _field(err.get("loc", ()))
    kind = err.get("type", "")
    if kind == "extra_forbidden":
        return f"{field}: unknown field"
    if kind == "json_invalid":
        return f"body: malformed JSON ({err.get('ctx', {}).get('error', 'invalid')})"
    if kind == "missing":
        return f"{field}: field required"
    return f"{field}: {err.get('msg', 'invalid value')}"


async def _validation(_: Request, exc: RequestValidationError) -> JSONResponse:
    errors = exc.errors()
    details = [{"field": _field(e.get("loc", ())), "message": _describe(e)} for e in errors]
    message = "; ".join(d["message"] for d in details) or "invalid request"
    return JSONResponse(status_code=422, content=error_body("invalid_request", message, details=details))


async def _http(_: Request, exc: HTTPException) -> JSONResponse:
    code = {401: "unauthorized", 403: "forbidden", 404: "not_found", 405: "method_not_allowed", 409: "conflict", 413: "payload_too_large"}.get(
        exc.status_code, "error"
    )
    detail = exc.detail if isinstance(exc.detail, str) else str(exc.detail)
    reason = getattr(exc, "reason", None)  # {"code", "params"}: a stable reason a page words in its language
    extra = {"reason": reason} if reason else {}
    return JSONResponse(status_code=exc.status_code, content=error_body(code, detail, **extra), headers=exc.headers)


async def _axis(_: Request, exc: AxisError) -> JSONResponse:
    return JSONResponse(status_code=409, content=error_body("conflict", str(exc)))


async def _device(_: Request, exc: DeviceError) -> JSONResponse:
    return JSONResponse(status_code=503, content=error_body("device_unavailable", str(exc)))


async def _invalid(_: Request, exc: InvalidRequest) -> JSONResponse:
    details = [{"field": exc.field, "message": str(exc)}]
    return JSONResponse(status_code=422, content=error_body("invalid_request", str(exc), details=details))


async def _store(request: Request, exc: StoreError) -> JSONResponse:
    """A disk fault is the robot's, not the client's: 503 without paths; the details go to diagnostics."""
    robot = getattr(request.app.state, "robot", None)
    if robot is not None:
        previous = robot.server_faults.get("store", {})
        robot.server_faults["store"] = {"error": str(exc), "at": utc_now(), "count": previous.get("count", 0) + 1}
    log.error("store fault: %s", exc)
    message = "the robot could not read or write its store (a fault on the robot, see /diagnostics); nothing changed"
    return JSONResponse(status_code=503, content=error_body("store_unavailable", message))


async def _mobika(_: Request, exc: MobikaError) -> JSONResponse:
    return JSONResponse(status_code=409, content=error_body("conflict", str(exc)))


def install_error_handlers(app: FastAPI) -> None:
    app.add_exception_handler(RequestValidationError, _validation)
    app.add_exception_handler(HTTPException, _http)
    app.add_exception_handler(AxisError, _axis)
    app.add_exception_handler(DeviceError, _device)
    app.add_exception_handler(StoreError, _store)
    app.add_exception_handler(InvalidRequest, _invalid)
    app.add_exception_handler(MobikaError, _mobika)
