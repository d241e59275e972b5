"""One stream's JSON-RPC 2.0 endpoint: requests, notifications and batches (the specification's error codes), the
REST operations by name, and the stream's own methods (discover, identify, subscribe, register, emit)."""

from __future__ import annotations

import json
import logging
from typing import Any

from ...scopes import Scope
from . import inprocess, setup
from .hub import METHOD_NAME, AppMethod
from .registry import Method

log = logging.getLogger(__name__)
PARSE_ERROR, INVALID_REQUEST, METHOD_NOT_FOUND, INVALID_PARAMS, INTERNAL_ERROR = -32700, -32600, -32601, -32602, -32603
# REST statuses as implementation-defined server errors (-32000..-32099); data holds {"status", "error"}
HTTP_CODES = {401: -32001, 403: -32003, 404: -32004, 409: -32009, 413: -32013, 429: -32029, 503: -32053}
APP_ERROR = -32050  # an app's method failed to answer
STREAM_METHODS = {
    "rpc.discover": "this document (OpenRPC)",
    "identify": "say who you are ({name, version}); answers role, app and scopes",
    "subscribe": "{topic}: the topic's messages arrive as notifications {method: 'event', params: {topic, data}}",
    "unsubscribe": "{topic}",
    "rpc.register": "apps only: {method, scope?, description?}: others may call it while this stream is open",
    "rpc.unregister": "apps only: {method}",
    "emit": "apps only: {event, data, scope?}: published on the 'apps' topic to subscribers holding scope",
}


class RpcError(Exception):
    def __init__(self, code: int, message: str, data: Any = None) -> None:
        super().__init__(message)
        self.code, self.message, self.data = code, message, data

    def body(self) -> dict[str, Any]:
        err: dict[str, Any] = {"code": self.code, "message": self.message}
        if self.data is not None:
            err["data"] = self.data
        return err


def _error(req_id: Any, err: RpcError) -> dict[str, Any]:
    return {"jsonrpc": "2.0", "error": err.body(), "id": req_id}


def _valid_id(msg: dict[str, Any]) -> bool:
    value = msg.get("id")
    return value is None or isinstance(value, str) or (isinstance(value, (int, float)) and not isinstance(value, bool))


class RpcEndpoint:
    """JSON-RPC for one stream session (``session``: principal, send, subscribe, unsubscribe)."""

    def __init__(self, app: Any, session: Any) -> None:
        self.app, self.session = app, session
        self.identity: dict[str, Any] = {}

    @property
    def hub(self) -> Any:
        return self.app.state.rpc_hub

    async def handle(self, msg: Any) -> None:
        """A request, notification or batch; sends what the specification says to answer (nothing for
        notifications only)."""
        if isinstance(msg, list):
            if not msg:
                await self.session.send(_error(None, RpcError(INVALID_REQUEST, "an empty batch")))
                return
            answers = [a for a in [await self.one(m) for m in msg] if a is not None]
            if answers:
                await self.session.send_text(json.dumps(answers, separators=(",", ":")))
            return
        answer = await self.one(msg)
        if answer is not None:
            await self.session.send(answer)

    async def parse_error(self, why: str) -> None:
        await self.session.send(_error(None, RpcError(PARSE_ERROR, f"parse error: {why}")))

    async def one(self, msg: Any) -> dict[str, Any] | None:
        if isinstance(msg, dict) and msg.get("jsonrpc") == "2.0" and "method" not in msg and (
                "result" in msg or "error" in msg):
            self.hub.answer(self.session, msg)  # an app answering a call forwarded to it
            return None
        if (not isinstance(msg, dict) or msg.get("jsonrpc") != "2.0" or not isinstance(msg.get("method"), str)
                or not _valid_id(msg) or set(msg) - {"jsonrpc", "method", "params", "id"}):
            req_id = msg.get("id") if isinstance(msg, dict) and _valid_id(msg) else None
            return _error(req_id, RpcError(INVALID_REQUEST, "invalid request: a JSON-RPC 2.0 request object has "
                                           "jsonrpc '2.0', a string method, optional params and id"))
        notification = "id" not in msg
        try:
            result = await self.dispatch(msg["method"], msg.get("params"))
        except RpcError as err:
            return None if notification else _error(msg["id"], err)
        except Exception as err:  # noqa: BLE001 - one call's fault never ends the stream
            log.exception("JSON-RPC %s failed", msg["method"])
            return None if notification else _error(msg["id"], RpcError(INTERNAL_ERROR, f"internal error: {err}"))
        return None if notification else {"jsonrpc": "2.0", "result": result, "id": msg["id"]}

    async def dispatch(self, name: str, params: Any) -> Any:
        if params is not None and not isinstance(params, dict):
            raise RpcError(INVALID_PARAMS, "params: give them by name (an object)")
        params = params or {}
        if name in STREAM_METHODS:
            return await self._stream_method(name, params)
        method = setup.methods(self.app).get(name)
        if method is not None:
            return await self._rest(method, params)
        app_method = self.hub.methods.get(name)
        if app_method is not None:
            return await self._forward(app_method, params)
        raise RpcError(METHOD_NOT_FOUND, f"method not found: {name!r} (rpc.discover lists them)")

    async def _rest(self, method: Method, params: dict[str, Any]) -> Any:
        unknown = set(params) - method.path_params - method.query_params - ({"body"} if method.has_body else set())
        if unknown:
            raise RpcError(INVALID_PARAMS, f"params.{sorted(unknown)[0]}: unknown parameter of {method.name}")
        missing = sorted(method.path_params - set(params))
        if missing:
            raise RpcError(INVALID_PARAMS, f"params.{missing[0]}: required")
        path = inprocess.fill_path(method.op.path, {k: params[k] for k in method.path_params})
        query = {k: v for k, v in params.items() if k in method.query_params}
        try:
            status, data = await inprocess.call(
                self.app, self.app.state.rpc_stack, method.op.method, path, query, params.get("body"),
                self.session.principal, method.has_body and "body" in params, getattr(self.session, "token", None),
            )
        except ValueError as err:  # the body holds NaN or infinity: not JSON
            raise RpcError(INVALID_PARAMS, f"params.body: {err}") from err
        if status < 400:
            return data
        if status == 422:
            raise RpcError(INVALID_PARAMS, _message(data), {"status": status, **(data or {})})
        code = HTTP_CODES.get(status, INTERNAL_ERROR if status >= 500 else -32000)
        raise RpcError(code, _message(data), {"status": status, **(data if isinstance(data, dict) else {})})

    async def _forward(self, method: AppMethod, params: dict[str, Any]) -> Any:
        if method.scope not in self.session.principal.scopes:
            raise RpcError(HTTP_CODES[403], f"{self.session.principal.who()} may not call {method.name} (needs scope: "
                           f"{method.scope})")
        if method.owner is self.session:
            raise RpcError(INVALID_REQUEST, f"{method.name} is this stream's own method")
        try:
            answer = await self.hub.forward(method, params)
        except TimeoutError as err:
            raise RpcError(APP_ERROR, f"{method.name}: the app did not answer in time") from err
        except ConnectionError as err:
            raise RpcError(APP_ERROR, f"{method.name}: {err}") from err
        if "error" in answer:
            err = answer["error"] if isinstance(answer["error"], dict) else {}
            raise RpcError(APP_ERROR, f"{method.name}: {err.get('message', 'the app answered an error')}",
                           {"app_error": answer["error"]})
        return answer.get("result")

    async def _stream_method(self, name: str, params: dict[str, Any]) -> Any:
        principal = self.session.principal
        if name == "rpc.discover":
            extra = [{"name": n, "summary": s, "params": [], "result": {"name": "result", "schema": {}}}
                     for n, s in STREAM_METHODS.items()]
            extra += [{"name": m.name, "summary": m.description, "params": [], "result": {"name": "result",
                       "schema": {}}, "x-scopes": [m.scope.value], "x-app": m.owner.principal.name}
                      for m in self.hub.methods.values()]
            return self.app.state.rpc_document(extra)
        if name == "identify":
            self.identity = {k: _text(params, k, 80) for k in ("name", "version") if k in params}
            return {"role": principal.role.value, "app": principal.app, "name": principal.name,
                    "scopes": sorted(principal.scopes), **self.identity}
        if name in ("subscribe", "unsubscribe"):
            topic = params.get("topic")
            error = await self.session.rpc_subscription(topic, name == "subscribe")
            if error is not None:
                raise RpcError(HTTP_CODES[403] if "may not" in error else INVALID_PARAMS, error)
            return {"topic": topic, "subscribed": name == "subscribe"}
        if principal.app is None:
            raise RpcError(HTTP_CODES[403], f"{principal.who()}: only an app's token may {name}")
        if name == "emit":
            event = _text(params, "event", 64)
            if not METHOD_NAME.match(event) and not event.isidentifier():
                raise RpcError(INVALID_PARAMS, "params.event: a name like 'mood.recorded'")
            scope = self._own_scope(params)
            self.session.robot.hub.publish("apps", {"app": principal.app, "name": principal.name, "event": event,
                                                    "data": params.get("data"), "scope": scope.value})
            return {"emitted": event, "scope": scope.value}
        method = _text(params, "method", 100)
        if name == "rpc.unregister":
            owned = self.hub.methods.get(method)
            if owned is None or owned.owner is not self.session:
                raise RpcError(INVALID_PARAMS, f"params.method: {method!r} is not registered by this stream")
            del self.hub.methods[method]
            return {"unregistered": method}
        if not METHOD_NAME.match(method) or method.split(".")[0] in self._taken_prefixes():
            raise RpcError(INVALID_PARAMS, "params.method: a dotted lower-case name ('mood.today') whose first part "
                           "is not the API's (rpc, tasks, status, ...)")
        held = self.hub.methods.get(method)
        if held is not None and held.owner is not self.session:
            raise RpcError(HTTP_CODES[409], f"params.method: {method!r} is registered by another app")
        self.hub.methods[method] = AppMethod(method, self.session, self._own_scope(params),
                                             _text(params, "description", 200) if "description" in params else "")
        return {"registered": method}

    def _own_scope(self, params: dict[str, Any]) -> Scope:
        """The scope a caller or subscriber needs: one the app holds itself (robot:read by default)."""
        raw = params.get("scope", Scope.ROBOT_READ.value)
        try:
            scope = Scope(raw)
        except ValueError:
            raise RpcError(INVALID_PARAMS, f"params.scope: unknown scope {raw!r}") from None
        if scope not in self.session.principal.scopes:
            raise RpcError(INVALID_PARAMS, f"params.scope: {scope.value!r} is not one of this app's scopes")
        return scope

    def _taken_prefixes(self) -> set[str]:
        return {"rpc", "identify", "subscribe", "unsubscribe", "emit"} | {
            n.split(".")[0] for n in setup.methods(self.app)}


def _text(params: dict[str, Any], key: str, limit: int) -> str:
    value = params.get(key)
    if not isinstance(value, str) or not 1 <= len(value) <= limit or any(ord(c) < 32 for c in value):
        raise RpcError(INVALID_PARAMS, f"params.{key}: 1 to {limit} characters of text")
    return value


def _message(data: Any) -> str:
    if isinstance(data, dict) and isinstance(data.get("error"), dict):
        return str(data["error"].get("message", "error"))
    return "error"
