"""Install JSON-RPC on an app: the method registry from its REST operations, the in-process handler stack, the
hub of app-registered methods and the OpenRPC document."""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI

from .. import operations
from .hub import RpcHub
from .inprocess import handler_stack
from .registry import Method, build, openrpc


def install(app: FastAPI) -> None:
    """After the routers and the error handlers."""
    app.state.rpc_stack = handler_stack(app)
    app.state.rpc_hub = RpcHub()

    def document(extra: list[dict[str, Any]]) -> dict[str, Any]:
        return openrpc(methods(app), app.openapi(), extra)

    app.state.rpc_document = document


def methods(app: FastAPI) -> dict[str, Method]:
    """The registry, built on first use from the app's operations."""
    found = getattr(app.state, "rpc_methods", None)
    if found is None:
        found = app.state.rpc_methods = build(operations.index(app))
    return found
