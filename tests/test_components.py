"""The component framework: tables migrated once per version, routers under /api/v1, topics, task types, order."""

from __future__ import annotations

import sqlite3
from typing import Annotated, Any, ClassVar

import pytest
from apiharness import run_app
from conftest import write_sim_config
from fastapi import APIRouter
from pydantic import Field

from mobika_server.api.deps import allow, component
from mobika_server.scopes import Scope
from mobika_server.api.schemas import Strict
from mobika_server.api.v1 import V1
from mobika_server.auth import Role
from mobika_server.component import Component
from mobika_server.config import load_config
from mobika_server.config_base import Section
from mobika_server.messages import Twist
from mobika_server.store.db import Store
from mobika_server.tasks.manager import Behaviour, Outcome
from mobika_server.tasks.model import Task, TaskState

EVENTS: list[str] = []


class GreeterConfig(Section):
    greeting: str = Field("hello", min_length=1, max_length=40, description="what the spin task says")


class GreetBody(Strict):
    text: str = Field(..., min_length=1, max_length=100)


class Spin(Behaviour):
    """Turns on the spot for ``seconds`` [s] of robot time, then succeeds."""

    def __init__(self, seconds: float) -> None:
        self.seconds, self.t0 = seconds, None

    def step(self, t: float, ctx: Any) -> Twist | Outcome:
        self.t0 = t if self.t0 is None else self.t0
        if t - self.t0 >= self.seconds:
            return Outcome(TaskState.SUCCEEDED)
        return Twist(0.0, 0.5)


router = APIRouter(prefix=V1 + "/greetings", tags=["greetings"])
GreeterDep = Annotated["Greeter", component("greeter")]


@router.post("", status_code=201)
async def add(
    body: GreetBody, greeter: GreeterDep, _: Annotated[Role, allow(Scope.DIAGNOSTICS_READ)]
) -> dict[str, Any]:
    return await greeter.add(body.text)


@router.get("")
async def list_all(greeter: GreeterDep, _: Annotated[Role, allow(Scope.ROBOT_READ)]) -> list[dict[str, Any]]:
    return await greeter.all()


class Greeter(Component):
    """A small but real component: a table, a router, a topic and a task type."""

    name = "greeter"
    routers = (router,)
    topics: ClassVar = {"greetings": Scope.DIAGNOSTICS_READ}
    migrations = (
        "CREATE TABLE greetings (id INTEGER PRIMARY KEY, text TEXT NOT NULL);",
        "ALTER TABLE greetings ADD COLUMN at REAL NOT NULL DEFAULT 0;",
    )

    @classmethod
    def section(cls, cfg: Any) -> Section:
        return GreeterConfig()

    async def start(self) -> None:
        EVENTS.append("greeter.start")
        self.core.register_task_type("spin", lambda task: Spin(task.params["seconds"]))

    async def close(self) -> None:
        EVENTS.append("greeter.close")

    async def add(self, text: str) -> dict[str, Any]:
        at = self.core.now()

        def insert(conn: sqlite3.Connection) -> int:
            return conn.execute("INSERT INTO greetings(text, at) VALUES (?, ?)", (text, at)).lastrowid

        row = {"id": await self.core.store.call(insert), "text": f"{self.cfg.greeting} {text}", "at": at}
        self.core.publish("greetings", row)
        return row

    async def all(self) -> list[dict[str, Any]]:
        rows = await self.core.store.call(lambda c: c.execute("SELECT id, text, at FROM greetings").fetchall())
        return [{"id": r[0], "text": r[1], "at": r[2]} for r in rows]


class Second(Component):
    name = "second"

    @classmethod
    def section(cls, cfg: Any) -> Section:
        return GreeterConfig()

    async def start(self) -> None:
        EVENTS.append("second.start")
        assert self.core.component("greeter").name == "greeter"

    async def close(self) -> None:
        EVENTS.append("second.close")


def test_components_start_in_order_serve_routes_and_run_their_task_types(tmp_path):
    cfg = load_config(write_sim_config(tmp_path))
    EVENTS.clear()

    async def scenario(h):
        r = await h.post("/api/v1/greetings", {"text": "Anna"})
        assert r.status_code == 201, r.text
        assert r.json()["text"] == "hello Anna"
        assert (await h.post("/api/v1/greetings", {"text": 5})).status_code == 422
        assert (await h.post("/api/v1/greetings", {"text": "x"}, role="app")).status_code == 403
        listed = (await h.get("/api/v1/greetings", role="app")).json()
        assert [g["text"] for g in listed] == ["Anna"]
        task = h.robot.submit_task(Task("spin", {"seconds": 1.0}))
        await h.sleep(2.0)
        assert h.robot.tasks.get(task.id).state is TaskState.SUCCEEDED
        assert h.robot.ws_topics() == {"greetings": Scope.DIAGNOSTICS_READ}
        return EVENTS[:]

    started = run_app(cfg, scenario, components=(Greeter, Second))
    assert started == ["greeter.start", "second.start"]
    assert EVENTS == ["greeter.start", "second.start", "second.close", "greeter.close"]


def test_a_component_route_is_absent_when_the_component_is_not_configured(tmp_path):
    cfg = load_config(write_sim_config(tmp_path))

    async def scenario(h):
        return (await h.get("/api/v1/greetings")).status_code

    assert run_app(cfg, scenario) == 404


def test_the_app_serves_each_route_as_its_decorator_built_it(tmp_path):
    """No route is built a second time when the app is made (``include_router`` would derive each one afresh)."""
    from mobika_server.api.app import create_app
    from mobika_server.api.routers import status, ws

    app = create_app(load_config(write_sim_config(tmp_path)), components=(Greeter, Second))
    served = [r for r in app.routes if getattr(r, "path", "").startswith(V1 + "/")]
    assert {id(r) for r in served} >= {id(r) for r in (*router.routes, *status.router.routes, *ws.router.routes)}
    assert len(served) == len({id(r) for r in served})
    assert {r.path for r in router.routes} == {V1 + "/greetings"}


def test_a_router_outside_api_v1_is_refused_naming_its_prefix():
    from fastapi import FastAPI

    from mobika_server.api.v1 import add_routes

    stray = APIRouter(prefix="/greetings")
    stray.get("")(lambda: None)
    app = FastAPI()
    before = list(app.routes)
    with pytest.raises(ValueError, match="'/greetings'"):
        add_routes(app, [stray])
    assert app.routes == before


def test_migrations_run_once_each_and_a_newer_schema_is_refused(tmp_path):
    from mobika_server.clock import run_virtual
    from mobika_server.errors import StoreError

    async def main():
        store = Store(tmp_path / "s.sqlite3")
        await store.open()
        assert await store.migrate("greeter", Greeter.migrations[:1]) == 1
        await store.call(lambda c: c.execute("INSERT INTO greetings(text) VALUES ('kept')"))
        assert await store.migrate("greeter", Greeter.migrations) == 2
        assert await store.migrate("greeter", Greeter.migrations) == 2
        rows = await store.call(lambda c: c.execute("SELECT text, at FROM greetings").fetchall())
        assert rows == [("kept", 0.0)]
        with pytest.raises(StoreError, match="version 2, newer than this program"):
            await store.migrate("greeter", Greeter.migrations[:1])
        with pytest.raises(StoreError):
            await store.migrate("broken", ("CREATE TABLE a (x INTEGER); CREATE TABLE oops (;",))
        tables = await store.call(lambda c: [r[0] for r in c.execute("SELECT name FROM sqlite_master")])
        assert "a" not in tables
        await store.close()

    run_virtual(main())
