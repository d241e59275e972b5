"""App tokens: registered by staff (API and CLI) with scopes, shown once, stored hashed, revocable, with a last-used
time and an audit log; motion scopes need the control lease; no scope overrides the e-stop; residents' data only
with an explicit scope."""

from __future__ import annotations

import argparse
import json
import stat
from typing import Any

from apiharness import Harness, run_app
from conftest import write_sim_config

from mobika_server.apps import commands
from mobika_server.auth import hash_token
from mobika_server.calls.lease import ControlLease
from mobika_server.config import load_config


def _bearer(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


async def _register(h: Harness, name: str, *scopes: str) -> str:
    r = await h.post("/api/v1/apps", {"name": name, "scopes": list(scopes)})
    assert r.status_code == 201, r.text
    return r.json()["token"]


def test_an_app_token_is_shown_once_stored_hashed_audited_and_revocable(tmp_path):
    cfg = load_config(write_sim_config(tmp_path))

    async def scenario(h: Harness) -> dict[str, Any]:
        out: dict[str, Any] = {}
        made = (await h.post("/api/v1/apps", {"name": "Mood check-in", "scopes": ["robot:read"]})).json()
        token, app = made["token"], made["app"]
        out["made"] = app
        c = h.client
        out["status"] = (await c.get("/api/v1/status", headers=_bearer(token))).status_code
        out["map"] = await c.get("/api/v1/map", headers=_bearer(token))
        out["whoami"] = (await c.get("/api/v1/auth/whoami", headers=_bearer(token))).json()
        out["listed"] = (await h.get("/api/v1/apps")).json()
        out["audit"] = (await h.get(f"/api/v1/apps/{app['id']}/audit")).json()
        out["file"] = (tmp_path / "data" / "apps.json").read_text()
        out["mode"] = stat.S_IMODE((tmp_path / "data" / "apps.json").stat().st_mode)
        out["revoked"] = (await h.delete(f"/api/v1/apps/{app['id']}")).json()
        out["after"] = (await c.get("/api/v1/status", headers=_bearer(token))).status_code
        out["again"] = (await h.get(f"/api/v1/apps/{app['id']}")).json()
        out["unknown"] = (await h.delete("/api/v1/apps/0123456789ab")).status_code
        out["bad_id"] = (await h.delete("/api/v1/apps/nope")).status_code
        return out

    out = run_app(cfg, scenario)
    token_hash = json.loads(out["file"])["apps"][0]["hash"]
    assert out["made"]["scopes"] == ["robot:read"] and out["made"]["revoked"] is None
    assert out["status"] == 200
    assert out["map"].status_code == 403 and "app 'Mood check-in' may not do this (needs scope: map:read)" in out[
        "map"].text
    assert out["whoami"] == {"role": "app", "session": False, "app": out["made"]["id"], "name": "Mood check-in",
                             "scopes": ["robot:read"]}
    assert [a["id"] for a in out["listed"]] == [out["made"]["id"]] and out["listed"][0]["last_used"] is not None
    assert "token" not in out["listed"][0] and "hash" not in out["listed"][0]
    assert token_hash.startswith("sha256:") and out["mode"] == 0o600
    assert [(e["operation"], e["outcome"]) for e in out["audit"]] == [
        ("GET /api/v1/map", "refused"), ("GET /api/v1/status", "allowed")]
    assert out["revoked"]["revoked"] is not None and out["after"] == 401
    assert out["again"]["revoked"] == out["revoked"]["revoked"]
    assert out["unknown"] == 404 and out["bad_id"] == 422


def test_the_cli_adds_lists_and_revokes_apps_and_a_running_daemon_follows(tmp_path, capsys):
    cfg = load_config(write_sim_config(tmp_path))

    def cli(*argv: str) -> str:
        parser = argparse.ArgumentParser()
        commands.add_parser(parser.add_subparsers(dest="cmd"))
        assert commands.run(parser.parse_args(["app", *argv]), cfg) == 0
        return capsys.readouterr().out

    async def scenario(h: Harness) -> dict[str, Any]:
        out: dict[str, Any] = {}
        added = cli("add", "Drinks log", "--scope", "reminders:read", "--scope", "robot:read")
        token = added.split("token (shown once, keep it secret): ")[1].strip()
        app_id = added.split()[1]
        out["file_has_token"] = token in (tmp_path / "data" / "apps.json").read_text()
        out["hash_in_file"] = hash_token(token) in (tmp_path / "data" / "apps.json").read_text()
        out["reminders"] = (await h.client.get("/api/v1/reminders", headers=_bearer(token))).status_code
        out["listed"] = cli("list")
        out["api_listed"] = [a["name"] for a in (await h.get("/api/v1/apps")).json()]
        cli("revoke", app_id)
        out["after"] = (await h.client.get("/api/v1/reminders", headers=_bearer(token))).status_code
        out["listed_after"] = cli("list")
        return out

    out = run_app(cfg, scenario)
    assert not out["file_has_token"] and out["hash_in_file"]
    assert out["reminders"] == 200 and out["after"] == 401
    assert "Drinks log\treminders:read,robot:read" in out["listed"] and "\tactive" in out["listed"]
    assert out["api_listed"] == ["Drinks log"]
    assert "revoked 20" in out["listed_after"]


def test_residents_data_only_with_an_explicit_scope(tmp_path):
    cfg = load_config(write_sim_config(tmp_path))

    async def scenario(h: Harness) -> dict[str, Any]:
        assert (await h.put("/api/v1/locations/home", {"x": 1.0, "y": 5.3, "theta": 0.0})).status_code == 200
        body = {"id": "anna", "name": "Anna", "room": "home", "form_of_address": "Frau Anna"}
        assert (await h.post("/api/v1/residents", body)).status_code == 201
        directory = await _register(h, "ward board", "residents:directory")
        whole = await _register(h, "care record", "residents:read")
        none = await _register(h, "game", "robot:read", "reminders:read", "tablet:display")
        get = h.client.get
        return {
            "directory": (await get("/api/v1/residents/anna", headers=_bearer(directory))).json(),
            "whole": (await get("/api/v1/residents/anna", headers=_bearer(whole))).json(),
            "none": (await get("/api/v1/residents", headers=_bearer(none))).status_code,
        }

    out = run_app(cfg, scenario)
    assert set(out["directory"]) == {"id", "name", "room", "language"}
    assert out["whole"]["form_of_address"] == "Frau Anna"
    assert out["none"] == 403


def test_motion_needs_the_control_lease_and_no_scope_overrides_the_estop(tmp_path):
    cfg = load_config(write_sim_config(tmp_path))
    go = {"linear": 0.1, "angular": 0.0}

    async def scenario(h: Harness) -> dict[str, Any]:
        out: dict[str, Any] = {}
        a = await _register(h, "driver A", "drive:teleop", "tasks:write", "estop:trigger")
        b = await _register(h, "driver B", "drive:teleop")
        post = h.client.post
        out["a"] = (await post("/api/v1/teleop", json=go, headers=_bearer(a))).json()
        out["b_while_a"] = await post("/api/v1/teleop", json=go, headers=_bearer(b))
        out["lease"] = h.robot.lease.view()
        await h.sleep(cfg.apps.lease_ttl + 0.5)
        out["b_after_lapse"] = (await post("/api/v1/teleop", json=go, headers=_bearer(b))).status_code
        assert (await h.post("/api/v1/teleop", go)).status_code == 200  # staff drive: the app's lease goes
        out["lease_after_staff"] = h.robot.lease.view()
        out["b_while_staff"] = await post("/api/v1/teleop", json=go, headers=_bearer(b))
        await h.sleep(1.0)
        approach = {"type": "approach", "person_id": "p1"}
        out["approach"] = await post("/api/v1/tasks", json=approach, headers=_bearer(a))
        out["estop"] = (await post("/api/v1/stop", json={"reason": "app"}, headers=_bearer(a))).status_code
        out["moving_in_estop"] = (await post("/api/v1/teleop", json=go, headers=_bearer(a))).json()
        out["release"] = (await post("/api/v1/stop/release", headers=_bearer(a))).status_code
        out["latched"] = h.robot.gate.estop_latched
        audit = (await h.get("/api/v1/apps")).json()
        out["audit_b"] = (await h.get(f"/api/v1/apps/{audit[1]['id']}/audit")).json()
        return out

    out = run_app(cfg, scenario)
    assert out["a"]["accepted"] is True and out["lease"]["holder"] == "app"
    assert out["b_while_a"].status_code == 409 and "held by another app" in out["b_while_a"].text
    assert out["b_after_lapse"] == 200
    assert out["lease_after_staff"] is None
    assert out["b_while_staff"].status_code == 409 and "staff are driving" in out["b_while_staff"].text
    assert out["approach"].status_code == 403 and "needs scope: persons:read" in out["approach"].text
    assert out["estop"] == 200 and out["moving_in_estop"]["accepted"] is False and out["moving_in_estop"]["estop"]
    assert out["release"] == 403 and out["latched"]
    refusals = [e["detail"] for e in out["audit_b"] if e["outcome"] == "refused"]
    assert refusals == ["staff are driving the robot by hand", "the control lease is held by another app"]


def test_the_lease_ranks_staff_over_the_emergency_flow_over_guests_over_apps_and_an_apps_lease_lapses():
    lease = ControlLease()
    assert lease.acquire("app:a", "app", 0.0, ttl=2.0) == (True, None)
    assert lease.acquire("app:b", "app", 1.0, ttl=2.0) == (False, None)
    assert lease.acquire("app:b", "app", 2.5, ttl=2.0)[0]  # a's lapsed at 2.0
    granted, taken = lease.acquire("call1", "guest", 3.0)
    assert granted and taken.call_id == "app:b"
    assert lease.acquire("app:a", "app", 10.0, ttl=2.0) == (False, None)  # a guest's lease never lapses
    assert lease.acquire("e", "emergency", 11.0)[0] and not lease.acquire("call1", "guest", 12.0)[0]
    assert lease.acquire("s", "staff", 13.0)[0] and not lease.acquire("e", "emergency", 14.0)[0]


def test_an_app_may_not_move_the_robot_during_an_emergency(tmp_path):
    cfg = load_config(write_sim_config(tmp_path))

    async def scenario(h: Harness) -> dict[str, Any]:
        assert (await h.put("/api/v1/locations/home", {"x": 1.0, "y": 5.3, "theta": 0.0})).status_code == 200
        app = await _register(h, "game", "drive:teleop", "axis:move")
        report = {"kind": "fall", "source": "mat_1", "place": {"location": "home"}}
        assert (await h.post("/api/v1/emergencies", report, role="sensor")).status_code == 201
        await h.sleep(0.5)
        active = h.robot.tasks.active
        return {
            "active": None if active is None else active.type,
            "teleop": await h.client.post("/api/v1/teleop", json={"linear": 0.1, "angular": 0.0},
                                          headers=_bearer(app)),
            "axis": (await h.client.put("/api/v1/axis", json={"preset": "sitting"}, headers=_bearer(app))).status_code,
        }

    out = run_app(cfg, scenario)
    assert out["active"] == "emergency"
    assert out["teleop"].status_code == 409 and "the robot is in an emergency" in out["teleop"].text
    assert out["axis"] == 409
