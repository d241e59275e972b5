"""The scope matrix: every REST operation and WebSocket topic names its scope; an app token holding one scope is let
through exactly the operations of that scope, over REST and JSON-RPC alike; each role is let through exactly what it
was before scopes existed."""

from __future__ import annotations

import json
import re
from typing import Any

import httpx
from apiharness import Harness, run_app
from conftest import TEST_DATA, TOKENS, write_sim_config

from mobika_server.api.app import create_app
from mobika_server.api.operations import collect
from mobika_server.api.routers import ws
from mobika_server.api.rpc.session import RpcEndpoint
from mobika_server.api.rpc.setup import methods as rpc_methods
from mobika_server.auth import Role
from mobika_server.config import load_config
from mobika_server.scopes import APP_SCOPES, STAFF_ONLY, Principal, Scope, role_principal

OPEN = {"POST /api/v1/auth/login", "POST /api/v1/pairing/redeem"}  # no token at all
ANY_TOKEN = {"POST /api/v1/auth/logout", "GET /api/v1/auth/whoami", "POST /api/v1/auth/ws-ticket"}
OLD_ROLES = json.loads((TEST_DATA / "role_matrix.json").read_text())["operations"]
# the topics' roles before scopes (the role sets the components and ws.py declared)
OLD_TOPICS = {
    "state": {"operator", "tablet", "app"}, "scan": {"operator", "tablet", "app"},
    "persons": {"operator", "tablet", "app"}, "events": {"operator", "tablet", "app"},
    "mapping": {"operator", "tablet", "app"}, "emergencies": {"operator", "tablet", "app"},
    "alerts": {"operator", "tablet"}, "calls": {"operator", "tablet"}, "reminders": {"operator", "tablet"},
    "services": {"operator", "tablet"}, "residents": {"operator", "tablet"}, "autonomy": {"operator"},
}
# apps' own events (JSON-RPC emit) and the robot's events for apps, as robot:read (each event needs its own scope too)
NEW_TOPICS = {"apps": {"operator", "tablet", "app"}, "app_events": {"operator", "tablet", "app"}}
# the kiosk's stream ticket as an app with a page (tablet:kiosk, the tablet's own scope)
NEW_KIOSK_OPS = {"POST /api/v1/tablet/apps/{app_id}/ticket"}
REFUSED = re.compile(r"may not do this \(needs scope")


def operations() -> dict[str, frozenset[Scope] | None]:
    """Every REST operation of the app with every component on: "METHOD /path" -> the scopes it admits."""
    return {op.name: op.scopes for op in collect(create_app(load_config()))}


def test_every_operation_declares_its_scopes_and_every_scope_is_used():
    ops = operations()
    undeclared = sorted(op for op, scopes in ops.items() if scopes is None and op not in OPEN | ANY_TOKEN)
    assert undeclared == []
    used = set().union(*(s for s in ops.values() if s)) | set(ws.TOPIC_SCOPES.values())
    assert used == set(Scope)
    assert {"POST /api/v1/apps", "GET /api/v1/apps", "DELETE /api/v1/apps/{app_id}"} <= set(ops)


def _filled(path: str) -> str:
    """A concrete path: every parameter a well-formed id that names nothing."""
    return re.sub(r"\{[^}]+\}", "0123456789ab", path)


async def _refused(h: Harness, op: str, token: str) -> bool:
    method, path = op.split(" ", 1)
    r = await h.client.request(method, _filled(path), headers={"Authorization": f"Bearer {token}"})
    assert r.status_code < 500, (op, r.status_code, r.text)
    refused = r.status_code == 403 and REFUSED.search(r.text) is not None
    assert r.status_code != 401, (op, r.text)
    return refused


async def _topic_refusals(robot_app: Any, principal: Principal) -> set[str]:
    """The topics a client holding ``principal`` is refused, asked through the stream's own session code."""
    sent: list[dict[str, Any]] = []

    class Socket:  # the session's only use of its socket here: sending text
        app = robot_app

        async def send_text(self, text: str) -> None:
            sent.append(json.loads(text))

    robot = robot_app.state.robot
    session = ws.Session(robot, Socket(), principal)  # type: ignore[arg-type]
    refused = set()
    for topic in ws.topic_scopes(robot):
        sent.clear()
        await session.handle({"op": "subscribe", "topic": topic})
        if sent and sent[-1]["type"] == "error":
            refused.add(topic)
    session.close()
    return refused


async def _rpc_refused(app: Any, method: Any, principal: Principal) -> bool:
    """Whether the JSON-RPC method of an operation refuses ``principal`` for want of a scope (the stream's endpoint,
    called as a stream of that principal would)."""

    class Stream:
        def __init__(self) -> None:
            self.principal = principal

        async def send(self, obj: dict[str, Any]) -> None:
            raise AssertionError(f"nothing is sent for one call: {obj}")

    params = {name: "0123456789ab" for name in method.path_params}
    answer = await RpcEndpoint(app, Stream()).one({"jsonrpc": "2.0", "method": method.name, "params": params, "id": 1})
    error = answer.get("error")
    assert error is None or error["code"] != -32603, (method.name, error)
    return error is not None and error["code"] == -32003 and REFUSED.search(error["message"]) is not None


def test_each_scope_allows_exactly_its_operations_and_each_role_exactly_its_old_ones(tmp_path):
    cfg = load_config(write_sim_config(tmp_path))
    ops = {op: s for op, s in operations().items() if op not in OPEN | ANY_TOKEN}

    async def scenario(h: Harness) -> dict[str, Any]:
        out: dict[str, Any] = {"apps": {}, "roles": {}, "app_topics": {}, "role_topics": {}, "rpc_apps": {},
                               "rpc_roles": {}}
        tokens = {}
        for scope in sorted(APP_SCOPES):
            r = await h.post("/api/v1/apps", {"name": f"only {scope}", "scopes": [scope]})
            assert r.status_code == 201, r.text
            tokens[scope] = (r.json()["token"], r.json()["app"])
        for scope, (token, _) in tokens.items():
            out["apps"][scope] = {op for op in ops if not await _refused(h, op, token)}
        for role in ("app", "tablet", "detector", "sensor", "operator"):
            out["roles"][role] = {op for op in ops if not await _refused(h, op, TOKENS[role])}
        methods = {m.op.name: m for m in rpc_methods(h.app).values()}
        for scope, (_, app) in tokens.items():
            principal = Principal(Role.APP, frozenset({Scope(scope)}), app["id"], app["name"])
            out["rpc_apps"][scope] = {op for op in ops if not await _rpc_refused(h.app, methods[op], principal)}
        for role in ("app", "tablet", "detector", "sensor", "operator"):
            principal = role_principal(Role(role))
            out["rpc_roles"][role] = {op for op in ops if not await _rpc_refused(h.app, methods[op], principal)}
        for scope, (_, app) in tokens.items():
            refused = await _topic_refusals(h.app, Principal(Role.APP, frozenset({Scope(scope)}), app["id"], "x"))
            out["app_topics"][scope] = set(ws.topic_scopes(h.robot)) - refused
        for role in ("app", "tablet", "detector", "sensor", "operator"):
            refused = await _topic_refusals(h.app, role_principal(Role(role)))
            out["role_topics"][role] = set(ws.topic_scopes(h.robot)) - refused
        out["topics"] = ws.topic_scopes(h.robot)
        return out

    out = run_app(cfg, scenario)
    assert out["rpc_apps"] == out["apps"] and out["rpc_roles"] == out["roles"]  # both transports alike
    for scope, allowed in out["apps"].items():
        assert allowed == {op for op, s in ops.items() if Scope(scope) in s}, scope
        assert allowed, f"{scope} allows no operation"
    for role, allowed in out["roles"].items():
        old = {op for op, roles in OLD_ROLES.items() if role in roles}
        new_ops = {op for op in ops if op not in OLD_ROLES}  # the apps' own routes: staff only, but the kiosk's
        assert allowed - new_ops == old, (role, sorted(allowed ^ old))
        staff = new_ops - NEW_KIOSK_OPS
        assert allowed & new_ops == {"operator": staff, "tablet": NEW_KIOSK_OPS}.get(role, set()), role
    assert set(out["topics"]) == set(OLD_TOPICS) | set(NEW_TOPICS)
    for scope, allowed in out["app_topics"].items():
        assert allowed == {t for t, s in out["topics"].items() if s == scope}, scope
    for role, allowed in out["role_topics"].items():
        assert allowed == {t for t, roles in {**OLD_TOPICS, **NEW_TOPICS}.items() if role in roles}, role


def test_staff_only_scopes_are_refused_to_apps_with_the_field_named(tmp_path):
    cfg = load_config(write_sim_config(tmp_path))

    async def scenario(h: Harness) -> list[httpx.Response]:
        bodies = [{"name": "x", "scopes": ["estop:release"]}, {"name": "x", "scopes": ["robot:fly"]},
                  {"name": "", "scopes": ["robot:read"]}, {"name": "x", "scopes": []},
                  {"name": "bad\u0007", "scopes": ["robot:read"]}]
        answers = [await h.post("/api/v1/apps", b) for b in bodies]
        answers.append(await h.post("/api/v1/apps", {"name": "x", "scopes": ["robot:read"]}, role="tablet"))
        answers.append(await h.get("/api/v1/apps"))
        return answers

    *bad, by_tablet, listed = run_app(cfg, scenario)
    assert all(r.status_code == 422 for r in bad), [r.text for r in bad]
    fields = [r.json()["error"]["details"][0]["field"] for r in bad]
    assert fields == ["scopes.0", "scopes.0", "name", "scopes", "name"]
    assert by_tablet.status_code == 403 and "needs scope: apps:admin" in by_tablet.text
    assert listed.json() == []
    assert STAFF_ONLY.isdisjoint(APP_SCOPES)
