"""Routes that parse a large JSON body in a worker thread, so no body the limit admits stalls the event loop."""

from __future__ import annotations

import asyncio
import json
from collections.abc import Callable, Coroutine, Iterable
from typing import Any

from fastapi import APIRouter, Request, Response
from fastapi.exceptions import RequestValidationError
from fastapi.routing import APIRoute

THREAD_PARSE_BYTES = 65536  # [bytes] smaller bodies parse on the loop in well under a millisecond


def json_problem(body: bytes) -> str | None:
    """Why ``body`` is not JSON the app can take, or None."""
    try:
        json.loads(body.decode("utf-8"))
    except UnicodeDecodeError as err:
        return f"body: not UTF-8 (byte {err.start})"
    except RecursionError:
        return "body: malformed JSON (nested too deeply)"
    except ValueError as err:
        return f"body: malformed JSON ({err})"
    return None


def _parse(body: bytes) -> Any:
    try:
        return json.loads(body.decode("utf-8"))
    except (UnicodeDecodeError, RecursionError, ValueError):
        return _BAD


_BAD = object()


class JsonRoute(APIRoute):
    """An APIRoute whose handler parses a JSON body over ``THREAD_PARSE_BYTES`` off the loop before FastAPI sees it.

    Starlette's ``Request.json()`` keeps what it parsed on the request, so FastAPI then takes the parsed value
    instead of parsing again on the loop.
    """

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        handler = super().get_route_handler()

        async def parse_first(request: Request) -> Response:
            if request.method in ("POST", "PUT", "PATCH"):
                body = await request.body()
                if len(body) > THREAD_PARSE_BYTES:
                    parsed = await asyncio.to_thread(_parse, body)
                    if parsed is _BAD:
                        problem = await asyncio.to_thread(json_problem, body) or "body: malformed JSON"
                        raise RequestValidationError(
                            [{"type": "value_error", "loc": ("body",), "msg": problem.removeprefix("body: ")}]
                        )
                    request._json = parsed  # Starlette's cache of Request.json()
            return await handler(request)

        return parse_first


def use_json_route(routers: Iterable[APIRouter]) -> None:
    """Make the routes of ``routers`` JsonRoutes before they are included (inclusion copies each route's class)."""
    for router in routers:
        for route in router.routes:
            if type(route) is APIRoute:
                route.__class__ = JsonRoute
