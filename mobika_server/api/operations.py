"""The app's REST operations by name ("METHOD /api/v1/path"), each with the scopes it admits: for the audit log,
the scope matrix and the JSON-RPC registry."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from fastapi import FastAPI, Request, routing

from ..scopes import Scope


@dataclass(frozen=True)
class Operation:
    method: str
    path: str  # the full route template, "/api/v1/tasks/{task_id}"
    route: Any  # the APIRoute
    scopes: frozenset[Scope] | None  # None: any token (or none) will do

    @property
    def name(self) -> str:
        return f"{self.method} {self.path}"


def declared_scopes(dependant: Any) -> frozenset[Scope] | None:
    """The scopes a route's ``deps.allow`` dependency admits (None: the route takes any token, or none)."""
    found = getattr(dependant.call, "scopes", None)
    if found is not None:
        return found
    for sub in dependant.dependencies:
        found = declared_scopes(sub)
        if found is not None:
            return found
    return None


def collect(app: FastAPI) -> list[Operation]:
    """Every HTTP operation under /api/v1, in routing order."""
    out = []
    for rc in routing.iter_route_contexts(app.routes):
        route = rc.original_route
        if not rc.path or not rc.path.startswith("/api/v1/") or not hasattr(route, "dependant"):
            continue
        for method in sorted(getattr(route, "methods", None) or ()):
            out.append(Operation(method, rc.path, route, declared_scopes(route.dependant)))
    return out


def index(app: FastAPI) -> list[Operation]:
    """The app's operations, collected on first use (building every route's context at start-up cost seconds that
    routing would spend lazily) and kept on ``app.state``."""
    ops = getattr(app.state, "operations", None)
    if ops is None:
        ops = collect(app)
        app.state.operations = ops
        app.state.route_paths = {id(op.route): op.path for op in ops}
    return ops


def operation_name(request: Request) -> str:
    """The operation a request is: "DELETE /api/v1/tasks/{task_id}" (its URL path for a route not indexed)."""
    index(request.app)
    route = request.scope.get("route")
    return f"{request.method} {request.app.state.route_paths.get(id(route)) or request.url.path}"
