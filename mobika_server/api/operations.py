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


def install(app: FastAPI) -> None:
    """Index the operations on ``app.state`` (by route, for ``operation_name``)."""
    ops = collect(app)
    app.state.operations = ops
    app.state.route_paths = {id(op.route): op.path for op in ops}


def operation_name(request: Request) -> str:
    """The operation a request is: "DELETE /api/v1/tasks/{task_id}" (its URL path if the app has no index)."""
    route = request.scope.get("route")
    paths = getattr(request.app.state, "route_paths", {})
    return f"{request.method} {paths.get(id(route)) or request.url.path}"
