"""A care home's data over months: list queries search indexes, old deliveries and recordings are pruned, reminders'
recurrence state is lazy (next due time stored, DST kept on the resident's wall clock)."""

import json
import math
import os
import sqlite3
from datetime import UTC, datetime
from pathlib import Path

import pytest
from alerts_receivers import light_config

from mobika_server.care.alerts import store as alerts_store
from mobika_server.care.alerts.retention import prune_deliveries
from mobika_server.care.reminders import rows
from mobika_server.care.reminders import store as rem_store
from mobika_server.care.reminders.expand import expand_due
from mobika_server.config import load_config
from mobika_server.errors import ConfigError
from mobika_server.slam.retention import prune_recordings
from mobika_server.store.db import _statements

DAY = 86400.0


def migrated(path: Path) -> sqlite3.Connection:
    conn = sqlite3.connect(path, isolation_level=None)
    for scripts in (rem_store.MIGRATIONS, alerts_store.MIGRATIONS):
        for script in scripts:
            for statement in _statements(script):
                conn.execute(statement)
    return conn


def plans(conn: sqlite3.Connection, call) -> list[tuple[str, str]]:
    """(statement, its query plan) for every SELECT ``call(conn)`` runs, as SQLite would run it."""
    seen: list[str] = []
    conn.set_trace_callback(seen.append)
    call(conn)
    conn.set_trace_callback(None)
    out = []
    for sql in seen:
        if sql.lstrip().upper().startswith("SELECT"):
            detail = " | ".join(r[3] for r in conn.execute("EXPLAIN QUERY PLAN " + sql))
            out.append((sql, detail))
    return out


def test_every_list_query_searches_an_index_and_scans_no_table(tmp_path):
    conn = migrated(tmp_path / "db.sqlite3")
    t0, t1 = 1_790_000_000.0, 1_790_000_000.0 + DAY
    queries = {
        "occurrences of a day": lambda c: rem_store.query_occurrences(c, t0, t1, None, None, 2000),
        "a resident's day": lambda c: rem_store.query_occurrences(c, t0, t1, "anna", None, 2000),
        "a resident's all": lambda c: rem_store.query_occurrences(c, None, None, "anna", None, 2000),
        "a state's day": lambda c: rem_store.query_occurrences(c, t0, t1, None, "missed", 2000),
        "waiting, due": lambda c: rem_store.due_waiting(c, t1, 500, [3, 4]),
        "waiting, first": lambda c: rem_store.first_waiting(c, []),
        "active": rem_store.active,
        "a resident's reminders": lambda c: rows.listed(c, "anna", {}, t0),
        "reminders due first": rows.first_due,
        "reminders to expand": lambda c: expand_due(c, t1, 200, {}, t0),
        "alerts of a state": lambda c: alerts_store.list_alerts(c, ["open"], [], None, 200),
        "alerts of a kind": lambda c: alerts_store.list_alerts(c, [], ["fall"], None, 200),
        "alerts since": lambda c: alerts_store.list_alerts(c, [], [], t0, 200),
        "an alert's deliveries": lambda c: alerts_store.deliveries(c, alert_id=7),
        "webhook deliveries": lambda c: alerts_store.deliveries(c, kind="webhook", limit=200),
        "a target's deliveries": lambda c: alerts_store.deliveries(c, target="hook", limit=200),
        "a delivery's attempts": lambda c: alerts_store.attempts_of(c, 7),
        "an alert's steps": lambda c: alerts_store.steps_of(c, 7),
        "notices to send": lambda c: alerts_store.insert_notices(c, 7, "resolved", t0),
        "deliveries to prune": lambda c: prune_deliveries(c, t0),
    }
    for name, call in queries.items():
        found = plans(conn, call)
        assert found, name
        for sql, plan in found:
            assert "USING" in plan and not any(
                step.startswith("SCAN") and "USING" not in step for step in plan.split(" | ")
            ), (name, sql, plan)
            assert "SCAN occurrences" not in plan and "SCAN alert_deliveries" not in plan, (name, sql, plan)


def add_delivery(conn, alert_id, state, updated):
    did = conn.execute(
        "INSERT INTO alert_deliveries(alert_id, target, type, state, created, updated) VALUES (?, 'hook', 'webhook',"
        " ?, ?, ?)", (alert_id, state, updated, updated),
    ).lastrowid
    conn.execute("INSERT INTO webhook_attempts(delivery_id, at, status) VALUES (?, ?, 204)", (did, updated))
    return did


def test_finished_deliveries_past_the_retention_go_with_their_attempts_and_pending_ones_stay(tmp_path):
    conn = migrated(tmp_path / "db.sqlite3")
    now = 1_790_000_000.0
    aid = conn.execute("INSERT INTO alerts(kind, severity, message, created) VALUES ('help', 'info', 'x', ?)",
                       (now - 200 * DAY,)).lastrowid
    old = [add_delivery(conn, aid, s, now - 100 * DAY) for s in ("delivered", "failed", "skipped")]
    pending = add_delivery(conn, aid, "pending", now - 100 * DAY)
    recent = add_delivery(conn, aid, "delivered", now - 10 * DAY)
    assert prune_deliveries(conn, now - 90 * DAY, limit=2) == 2
    assert prune_deliveries(conn, now - 90 * DAY, limit=2) == 1
    assert prune_deliveries(conn, now - 90 * DAY, limit=2) == 0
    left = {r[0] for r in conn.execute("SELECT id FROM alert_deliveries")}
    assert left == {pending, recent} and not left & set(old)
    assert {r[0] for r in conn.execute("SELECT delivery_id FROM webhook_attempts")} == {pending, recent}
    assert conn.execute("SELECT COUNT(*) FROM alerts").fetchone()[0] == 1  # the alert's history stays


def test_recordings_past_their_age_or_beyond_the_total_size_go_oldest_first_never_the_one_being_written(tmp_path):
    now = 1_790_000_000.0
    files = {}
    for name, age_days, size in (("a", 40, 100), ("b", 20, 300), ("c", 10, 300), ("d", 5, 300), ("live", 50, 50)):
        path = tmp_path / f"{name}.mcap"
        path.write_bytes(b"x" * size)
        os.utime(path, (now - age_days * DAY, now - age_days * DAY))
        files[name] = path
    (tmp_path / "notes.txt").write_text("not a recording")
    keep = {files["live"].resolve()}
    assert prune_recordings(tmp_path, now, 30 * DAY, None, keep) == [files["a"]]
    assert prune_recordings(tmp_path, now, None, 700, keep) == [files["b"]]  # 950 bytes > 700: the oldest goes
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.mcap", "d.mcap", "live.mcap", "notes.txt"]
    assert prune_recordings(tmp_path, now, None, None, keep) == []
    assert prune_recordings(tmp_path / "none", now, 1.0, 1, set()) == []


def test_retention_options_are_bounded_and_named_when_wrong(tmp_path):
    for text, says in (("[alerts]\ndelivery_retention = 0.5", "alerts.delivery_retention"),
                       ("[mapping]\nrecordings_keep_days = -1", "mapping.recordings_keep_days"),
                       ("[reminders]\nexpand_batch = 0", "reminders.expand_batch")):
        with pytest.raises(ConfigError) as err:
            load_config(light_config(tmp_path, text + "\n"))
        assert says in str(err.value), str(err.value)
    cfg = load_config(light_config(tmp_path))
    assert cfg.alerts.delivery_retention == 90.0 and cfg.mapping.recordings_keep_days == 30.0


def add_reminder(conn, rid, start, zone, rule, cursor, resident="anna"):
    body = {"resident_id": resident, "kind": "medication", "title": f"dose {rid}", "text": "",
            "schedule": {"start": start, "timezone": zone, "rrule": rule}}
    rem_store.insert_reminder(conn, rid, resident, json.dumps(body), cursor, "2026-10-01T00:00:00Z", None)


def test_expansion_stores_a_day_ahead_moves_the_stored_next_due_and_keeps_the_wall_clock_across_dst(tmp_path):
    conn = migrated(tmp_path / "db.sqlite3")
    before_dst = datetime(2026, 10, 24, 12, tzinfo=UTC).timestamp()  # Berlin goes from +02:00 to +01:00 on the 25th
    add_reminder(conn, "daily", "2026-09-01T08:00", None, "FREQ=DAILY", before_dst)
    add_reminder(conn, "once", "2026-10-24T09:00", "Europe/Berlin", None, before_dst - DAY)
    add_reminder(conn, "late", "2026-10-30T08:00", "Europe/Berlin", None, before_dst)
    assert rows.first_due(conn) == -1.0  # not worked out yet: due for expansion now
    occs, n = expand_due(conn, before_dst + 2 * DAY, 200, {"anna": "Europe/Berlin"}, before_dst)
    assert n == 3
    got = sorted((o.reminder_id, datetime.fromtimestamp(o.due, UTC).strftime("%d %H:%M")) for o in occs)
    assert got == [("daily", "25 07:00"), ("daily", "26 07:00"), ("once", "24 07:00")]  # 08:00 and 09:00 local
    nxt = dict(conn.execute("SELECT id, next_due FROM reminders").fetchall())
    assert datetime.fromtimestamp(nxt["daily"], UTC).strftime("%d %H:%M") == "27 07:00"
    assert nxt["once"] == math.inf and nxt["late"] == datetime(2026, 10, 30, 7, tzinfo=UTC).timestamp()
    assert rows.first_due(conn) == nxt["daily"]
    assert expand_due(conn, before_dst + 2 * DAY, 200, {}, before_dst) == ([], 0)  # nothing twice
    waiting = rem_store.due_waiting(conn, before_dst + DAY, 10, [])
    assert [o.reminder_id for o in waiting] == ["once", "daily"]
    assert rem_store.due_waiting(conn, before_dst + DAY, 10, [waiting[0].id]) == waiting[1:]
    assert rem_store.first_waiting(conn, [waiting[0].id]) == waiting[1].due
    canceled = rem_store.cancel_waiting(conn, "daily", before_dst, [], before_dst, "operator", "the reminder was changed")
    assert sorted(o.id for o in canceled) == sorted(o.id for o in occs if o.reminder_id == "daily")
    body = json.loads(conn.execute("SELECT body FROM reminders WHERE id = 'daily'").fetchone()[0])
    rows.update(conn, "daily", "anna", json.dumps({**body, "title": "edited"}), before_dst, "now", "operator")
    back, _ = expand_due(conn, before_dst + 2 * DAY, 200, {"anna": "Europe/Berlin"}, before_dst)
    assert sorted((o.id, o.title, o.state.value) for o in back) == sorted(
        (o.id, "edited", "scheduled") for o in canceled)  # the same doses, scheduled afresh with the new title
