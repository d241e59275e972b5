"""The method registry: one JSON-RPC method per REST operation, named from its route ("tasks.create_task"), with
its path, query and body parameters; and the OpenRPC description of them all (``rpc.discover``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ... import __version__
from ..operations import Operation


@dataclass(frozen=True)
class Method:
    name: str
    op: Operation
    path_params: frozenset[str]
    query_params: frozenset[str]
    has_body: bool  # the operation takes a JSON body: params["body"]


def method_name(op: Operation) -> str:
    """The first path segment after /api/v1 and the endpoint's name: ``POST /api/v1/tasks`` -> ``tasks.create_task``."""
    segment = op.path.removeprefix("/api/v1/").split("/")[0].split(".")[0]
    return f"{segment}.{op.route.endpoint.__name__}"


def _params(dependant: Any, kind: str) -> set[str]:
    """The names of a route's path or query parameters, its dependencies' included."""
    names = {p.alias for p in getattr(dependant, kind)}
    for sub in dependant.dependencies:
        names |= _params(sub, kind)
    return names


def build(operations: list[Operation]) -> dict[str, Method]:
    out: dict[str, Method] = {}
    for op in operations:
        name = method_name(op)
        if name in out:  # one endpoint on two methods or two paths: the HTTP method tells them apart
            name = f"{name}.{op.method.lower()}"
        dependant = op.route.dependant
        out[name] = Method(name, op, frozenset(_params(dependant, "path_params")),
                           frozenset(_params(dependant, "query_params")), op.route.body_field is not None)
    return out


def openrpc(methods: dict[str, Method], openapi: dict[str, Any], extra: list[dict[str, Any]]) -> dict[str, Any]:
    """The OpenRPC 1.2.6 document: each method with its parameters (schemas from the OpenAPI document), the REST
    operation it is and the scopes it needs; then ``extra`` (the stream's own and apps' methods)."""
    described = []
    for m in methods.values():
        doc = openapi["paths"].get(m.op.path, {}).get(m.op.method.lower(), {})
        params = [
            {"name": p["name"], "required": bool(p.get("required")), "schema": p.get("schema", {}),
             "description": p.get("description", p["in"] + " parameter")}
            for p in doc.get("parameters", ()) if p["in"] in ("path", "query")
        ]
        if m.has_body:
            body = doc.get("requestBody", {})
            schema = body.get("content", {}).get("application/json", {}).get("schema", {})
            params.append({"name": "body", "required": bool(body.get("required")), "schema": schema,
                           "description": "the JSON body of the REST operation"})
        described.append({
            "name": m.name, "summary": doc.get("summary", m.name), "paramStructure": "by-name", "params": params,
            "result": {"name": "result", "schema": {}}, "x-operation": m.op.name,
            "x-scopes": None if m.op.scopes is None else sorted(m.op.scopes),
        })
    return {
        "openrpc": "1.2.6",
        "info": {"title": "mobika-server", "version": __version__},
        "methods": described + extra,
        "components": {"schemas": openapi.get("components", {}).get("schemas", {})},
    }
