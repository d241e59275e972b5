"""JSON-RPC 2.0 on /api/v1/ws of the real daemon, through a client written from the specification: every REST
operation by name with the same validation, errors and scopes; batches, notifications and the error codes;
subscriptions, identify, app-registered methods and app events; rpc.discover."""

from __future__ import annotations

import asyncio
from typing import Any

import httpx
import pytest
from conftest import TOKENS, auth, write_sim_config
from daemon import Daemon
from jsonrpc_client import JsonRpcClient, JsonRpcError


@pytest.fixture(scope="module")
def daemon(tmp_path_factory):
    d = Daemon(write_sim_config(tmp_path_factory.mktemp("jsonrpc")))
    yield d
    d.stop()


def _url(daemon: Daemon) -> str:
    return f"ws://127.0.0.1:{daemon.port}/api/v1/ws"


def _bearer(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def _app(daemon: Daemon, name: str, *scopes: str) -> str:
    r = httpx.post(daemon.base + "/api/v1/apps", json={"name": name, "scopes": list(scopes)}, headers=auth("operator"))
    assert r.status_code == 201, r.text
    return r.json()["token"]


async def _error(coro: Any) -> JsonRpcError:
    with pytest.raises(JsonRpcError) as caught:
        await coro
    return caught.value


def test_rest_operations_by_name_with_the_same_validation_errors_and_scopes(daemon):
    bad_task = {"type": "navigate", "location": "nowhere!", "priority": 500}
    rest_bad = httpx.post(daemon.base + "/api/v1/tasks", json=bad_task, headers=auth("operator")).json()
    rest_forbidden = httpx.get(daemon.base + "/api/v1/alerts", headers=auth("app")).json()

    async def main() -> dict[str, Any]:
        out: dict[str, Any] = {}
        async with JsonRpcClient(_url(daemon), auth("operator")) as op, JsonRpcClient(_url(daemon), auth("app")) as app:
            out["status"] = await op.call("status.get_status")
            out["bad"] = await _error(op.call("tasks.create_task", {"body": bad_task}))
            out["forbidden"] = await _error(app.call("alerts.list_alerts"))
            out["missing"] = await _error(op.call("locations.get_location", {"name": "nowhere"}))
            out["unknown_method"] = await _error(op.call("robot.fly"))
            out["unknown_param"] = await _error(op.call("status.get_status", {"verbose": True}))
            out["by_position"] = await _error(op.call("locations.get_location", ["home"]))
            put = {"name": "rpc_spot", "body": {"x": 2.0, "y": 5.3, "theta": 0.0}}
            out["put"] = await op.call("locations.put_location", put)
            out["read_back"] = httpx.get(daemon.base + "/api/v1/locations/rpc_spot", headers=auth("app")).json()
        return out

    out = asyncio.run(main())
    assert {"pose", "battery", "estop"} <= set(out["status"])
    assert out["bad"].code == -32602 and out["bad"].data["error"] == rest_bad["error"]
    assert out["forbidden"].code == -32003 and out["forbidden"].data["error"] == rest_forbidden["error"]
    assert out["forbidden"].data["status"] == 403
    assert out["missing"].code == -32004 and out["missing"].data["status"] == 404
    assert out["unknown_method"].code == -32601
    assert out["unknown_param"].code == -32602 and "params.verbose" in out["unknown_param"].message
    assert out["by_position"].code == -32602
    assert out["read_back"]["x"] == 2.0 and out["put"]["x"] == 2.0


def test_batches_notifications_and_the_specifications_error_codes(daemon):
    async def main() -> dict[str, Any]:
        out: dict[str, Any] = {}
        async with JsonRpcClient(_url(daemon), auth("operator")) as c:
            await c.call("identify", {"name": "spec client"})  # from now on the stream speaks JSON-RPC
            out["batch"] = await c.batch([
                {"jsonrpc": "2.0", "method": "status.get_status", "id": "a"},
                {"jsonrpc": "2.0", "method": "locations.list_locations"},  # a notification: no answer
                {"jsonrpc": "2.0", "method": 1, "id": "b"},
                {"foo": "boo"},
                {"jsonrpc": "2.0", "method": "no.such", "id": "c"},
            ])
            out["numbers"] = await c.batch([1, 2, 3])
            out["empty"] = await c.send_raw("[]")
            out["parse"] = await c.send_raw('{"jsonrpc": "2.0", "method": "status.get_status", "params": ')
            out["parse_batch"] = await c.send_raw('[{"jsonrpc": "2.0", "method": "status.get_status"},{"jsonrpc"')
            await c.notify("status.get_status")
            await c.ws.send('[{"jsonrpc": "2.0", "method": "status.get_status"}]')  # notifications only: silence
            out["after"] = await c.request("locations.list_locations")  # answered next: nothing came before it
            out["unmatched_left"] = c.unmatched.qsize()
            out["wrong_version"] = await c.send_raw('{"jsonrpc": "1.0", "method": "status.get_status", "id": 9}')
        return out

    out = asyncio.run(main())
    by_id = {r["id"]: r for r in out["batch"]}
    assert len(out["batch"]) == 4
    assert "result" in by_id["a"] and by_id["b"]["error"]["code"] == -32600 and by_id["c"]["error"]["code"] == -32601
    assert by_id[None]["error"]["code"] == -32600
    assert [r["error"]["code"] for r in out["numbers"]] == [-32600] * 3 and all(r["id"] is None for r in out["numbers"])
    assert out["empty"]["error"]["code"] == -32600 and out["empty"]["id"] is None
    assert out["parse"]["error"]["code"] == -32700 and out["parse"]["id"] is None
    assert out["parse_batch"]["error"]["code"] == -32700
    assert "result" in out["after"] and out["unmatched_left"] == 0
    assert out["wrong_version"]["error"]["code"] == -32600 and out["wrong_version"]["id"] == 9


def test_subscriptions_identify_app_methods_and_app_events_filtered_by_scope(daemon):
    mood = _app(daemon, "Mood check-in", "robot:read", "reminders:read")
    board = _app(daemon, "Ward board", "robot:read")
    maps = _app(daemon, "Map viewer", "map:read")

    async def main() -> dict[str, Any]:
        out: dict[str, Any] = {}
        url = _url(daemon)
        async with JsonRpcClient(url, _bearer(mood)) as m, JsonRpcClient(url, _bearer(board)) as b, \
                JsonRpcClient(url, auth("operator")) as op, JsonRpcClient(url, _bearer(maps)) as v:
            out["identify"] = await m.call("identify", {"name": "mood", "version": "1.0"})

            async def today(params: Any) -> Any:
                return {"resident": params["resident"], "mood": "good"}

            m.handlers["mood.today"] = today
            out["register"] = await m.call("rpc.register", {"method": "mood.today", "scope": "robot:read",
                                                            "description": "today's mood of a resident"})
            out["taken"] = await _error(b.call("rpc.register", {"method": "mood.today"}))
            out["core_name"] = await _error(b.call("rpc.register", {"method": "tasks.mine"}))
            out["not_an_app"] = await _error(op.call("rpc.register", {"method": "staff.thing"}))
            out["called"] = await op.call("mood.today", {"resident": "anna"})
            out["no_scope"] = await _error(v.call("mood.today", {"resident": "anna"}))
            out["discovered"] = [x["name"] for x in (await op.call("rpc.discover"))["methods"]]
            out["maps_apps"] = await _error(v.call("subscribe", {"topic": "apps"}))
            await b.call("subscribe", {"topic": "apps"})
            await op.call("subscribe", {"topic": "apps"})
            await op.call("subscribe", {"topic": "events"})
            secret = {"event": "mood.secret", "data": {}, "scope": "alerts:read"}
            out["bad_scope"] = await _error(m.call("emit", secret))
            await m.call("emit", {"event": "mood.private", "data": {"anna": "sad"}, "scope": "reminders:read"})
            await m.call("emit", {"event": "mood.recorded", "data": {"count": 3}})
            out["board_first"] = await b.notification()
            out["op_apps"] = [await op.notification(), await op.notification()]
            task = await op.call("tasks.create_task", {"body": {"type": "navigate", "location": "rpc_spot"}})
            out["task_event"] = await op.notification()
            await op.call("tasks.cancel_task", {"task_id": task["id"]})
        out["after_close"] = None
        async with JsonRpcClient(url, auth("operator")) as op:
            out["gone"] = await _error(op.call("mood.today", {"resident": "anna"}))
        return out

    httpx.put(daemon.base + "/api/v1/locations/rpc_spot", json={"x": 2.0, "y": 5.3, "theta": 0.0},
              headers=auth("operator"))
    out = asyncio.run(main())
    assert out["identify"]["app"] and out["identify"]["scopes"] == ["reminders:read", "robot:read"]
    assert out["register"] == {"registered": "mood.today"}
    assert out["taken"].code == -32009 and out["core_name"].code == -32602 and out["not_an_app"].code == -32003
    assert out["called"] == {"resident": "anna", "mood": "good"}
    assert out["no_scope"].code == -32003
    assert "mood.today" in out["discovered"]
    assert out["maps_apps"].code == -32003
    assert out["bad_scope"].code == -32602
    assert out["board_first"]["params"]["data"]["event"] == "mood.recorded"  # the private one was not for it
    assert [n["params"]["data"]["event"] for n in out["op_apps"]] == ["mood.private", "mood.recorded"]
    assert out["op_apps"][1]["params"]["data"]["name"] == "Mood check-in"
    assert out["task_event"]["method"] == "event" and out["task_event"]["params"]["topic"] == "events"
    assert out["gone"].code == -32601


def test_rpc_discover_describes_every_rest_operation_with_its_scopes(daemon):
    openapi = httpx.get(daemon.base + "/openapi.json").json()
    rest = {(m.upper(), p) for p, ops in openapi["paths"].items() for m in ops if p.startswith("/api/v1/")}

    async def main() -> dict[str, Any]:
        async with JsonRpcClient(_url(daemon), auth("tablet")) as c:
            return await c.call("rpc.discover")

    doc = asyncio.run(main())
    methods = {m["name"]: m for m in doc["methods"]}
    assert doc["openrpc"].startswith("1.2")
    described = {tuple(m["x-operation"].split(" ", 1)) for m in doc["methods"] if "x-operation" in m}
    assert described == rest
    create = methods["tasks.create_task"]
    assert create["x-scopes"] == ["tasks:write"] and [p["name"] for p in create["params"]] == ["body"]
    assert [p["name"] for p in methods["tasks.get_task"]["params"]] == ["task_id"]
    assert {"rpc.discover", "identify", "subscribe", "emit", "rpc.register"} <= set(methods)
    assert TOKENS["tablet"] not in str(doc)


def test_a_revoked_apps_stream_is_closed_at_its_next_message(daemon):
    r = httpx.post(daemon.base + "/api/v1/apps", json={"name": "Short-lived", "scopes": ["robot:read"]},
                   headers=auth("operator"))
    token, app_id = r.json()["token"], r.json()["app"]["id"]

    async def main() -> tuple[Any, int | None]:
        async with JsonRpcClient(_url(daemon), _bearer(token)) as c:
            before = await c.call("status.get_status")
            httpx.delete(f"{daemon.base}/api/v1/apps/{app_id}", headers=auth("operator"))
            await c.notify("status.get_status")
            await asyncio.wait_for(c.ws.wait_closed(), 10)
            return before, c.ws.close_code

    before, code = asyncio.run(main())
    assert "pose" in before and code == 4401
