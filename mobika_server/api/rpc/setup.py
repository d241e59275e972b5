"""Install JSON-RPC on an app: the method registry from its REST operations, the in-process handler stack, the
hub of app-registered methods and the OpenRPC document."""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI

from .hub import RpcHub
from .inprocess import handler_stack
from .registry import build, openrpc


def install(app: FastAPI) -> None:
    """After the routers, the error handlers and ``operations.install``."""
    app.state.rpc_methods = build(app.state.operations)
    app.state.rpc_stack = handler_stack(app)
    app.state.rpc_hub = RpcHub()

    def document(extra: list[dict[str, Any]]) -> dict[str, Any]:
        return openrpc(app.state.rpc_methods, app.openapi(), extra)

    app.state.rpc_document = document
