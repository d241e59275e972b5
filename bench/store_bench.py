"""A year of a care home in the store: the list queries' p50/p95 with the indexes, beside the same store without them.

The store holds --residents residents' reminder occurrences for a year (--per-day each, every one with three
history lines) and --alerts-per-day alerts a day, each with two ladder steps, two deliveries (dashboard, webhook)
and a webhook attempt. Each query of the API and the scheduler runs --runs times on random days, through the
project's own query functions; peer: the same data with the indexes of the version before (due, state; alerts'
state) — what the queries cost without the new ones. Prints each query's plan (EXPLAIN QUERY PLAN) and p50/p95 [ms].

Usage: .venv/bin/python bench/store_bench.py [--residents 100] [--per-day 8] [--alerts-per-day 100] [--runs 50]
"""

from __future__ import annotations

import argparse
import random
import shutil
import sqlite3
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mobika_server.care.alerts import store as alerts_store
from mobika_server.care.reminders import store as rem_store
from mobika_server.store.db import _statements

DAY = 86400.0
T0 = 1_767_225_600.0  # 2026-01-01T00:00Z
# the peer keeps occurrences_waiting: the scheduler's queries name it (INDEXED BY)
NEW_INDEXES = ("occurrences_state_due", "occurrences_resident_due", "alerts_state_id",
               "alerts_kind_id", "alerts_created", "alert_deliveries_alert", "alert_deliveries_type",
               "alert_deliveries_target", "alert_deliveries_updated", "webhook_attempts_delivery")


def build(path: Path, residents: int, per_day: int, alerts_per_day: int) -> None:
    conn = sqlite3.connect(path, isolation_level=None)
    for scripts in (rem_store.MIGRATIONS, alerts_store.MIGRATIONS):
        for script in scripts:
            for statement in _statements(script):
                conn.execute(statement)
    rng = random.Random(1)
    states = ["confirmed"] * 8 + ["missed", "escalated", "declined", "canceled"]
    conn.execute("BEGIN")
    oid = 0
    for d in range(365):
        for r in range(residents):
            for k in range(per_day):
                oid += 1
                due = T0 + d * DAY + 7 * 3600 + k * 5400
                state = "scheduled" if d == 364 else rng.choice(states)
                conn.execute(
                    f"INSERT INTO occurrences({rem_store.OCC_COLUMNS}) VALUES"
                    " (?, ?, ?, 'medication', 'dose', ?, ?, ?, 1, 1, NULL, NULL, NULL, ?)",
                    (oid, f"rem{r}-{k}", f"res{r}", due, state, due, due + 600),
                )
                conn.executemany("INSERT INTO occurrence_history(occurrence_id, at, state, by, detail)"
                                 " VALUES (?, ?, ?, 'scheduler', '')",
                                 [(oid, due + i * 300, s) for i, s in enumerate(("scheduled", "delivering", state))])
        for a in range(alerts_per_day):
            created = T0 + d * DAY + a * (DAY / alerts_per_day)
            aid = conn.execute(
                "INSERT INTO alerts(kind, severity, message, resident_id, state, created) VALUES (?, 'warning', ?,"
                " ?, ?, ?)", (rng.choice(("help", "fall", "reminder_unconfirmed", "robot_stuck")), f"alert {a}",
                              f"res{a % residents}", "open" if d == 364 and a > alerts_per_day - 5 else "resolved",
                              created),
            ).lastrowid
            for n in range(2):
                sid = conn.execute("INSERT INTO alert_steps(alert_id, n, step, repeat, due, sent, targets) VALUES"
                                   " (?, ?, ?, 0, ?, ?, '[]')", (aid, n, n, created + n * 60, created + n * 60)).lastrowid
                for target, kind in (("dashboard", "dashboard"), ("hook", "webhook")):
                    did = conn.execute(
                        "INSERT INTO alert_deliveries(alert_id, step_id, target, type, state, created, updated) VALUES"
                        " (?, ?, ?, ?, 'delivered', ?, ?)", (aid, sid, target, kind, created, created + 1),
                    ).lastrowid
                    if kind == "webhook":
                        conn.execute("INSERT INTO webhook_attempts(delivery_id, at, status) VALUES (?, ?, 204)",
                                     (did, created + 1))
    conn.execute("COMMIT")
    conn.close()


def without_new_indexes(src: Path, dst: Path) -> None:
    shutil.copy(src, dst)
    conn = sqlite3.connect(dst, isolation_level=None)
    for name in NEW_INDEXES:
        conn.execute(f"DROP INDEX {name}")
    conn.execute("CREATE INDEX occurrences_state ON occurrences (state)")
    conn.execute("CREATE INDEX alerts_state ON alerts(state)")
    conn.close()


def queries(rng: random.Random, residents: int, last_alert: int) -> dict:
    def day() -> float:
        return T0 + rng.randrange(365) * DAY

    def res() -> str:
        return f"res{rng.randrange(residents)}"

    return {
        "occurrences of one day (all residents)": lambda c: rem_store.query_occurrences(
            c, (t := day()), t + DAY, None, None, 2000),
        "a resident's day": lambda c: rem_store.query_occurrences(c, (t := day()), t + DAY, res(), None, 2000),
        "a resident's month": lambda c: rem_store.query_occurrences(c, (t := day()), t + 30 * DAY, res(), None, 2000),
        "missed in a week": lambda c: rem_store.query_occurrences(c, (t := day()), t + 7 * DAY, None, "missed", 2000),
        "scheduler: waiting and due": lambda c: rem_store.due_waiting(c, T0 + 364.5 * DAY, 500, []),
        "alerts open": lambda c: alerts_store.list_alerts(c, ["open"], [], None, 200),
        "alerts of a kind": lambda c: alerts_store.list_alerts(c, ["resolved"], ["fall"], None, 200),
        "alerts since a day": lambda c: alerts_store.list_alerts(c, [], [], day(), 200),
        "one alert with steps and deliveries": lambda c: (
            alerts_store.steps_of(c, (a := rng.randrange(1, last_alert))), alerts_store.deliveries(c, alert_id=a)),
        "webhook deliveries": lambda c: alerts_store.deliveries(c, kind="webhook", target="hook", limit=200),
        "a delivery's attempts": lambda c: alerts_store.attempts_of(c, rng.randrange(1, last_alert * 4)),
    }


def timed(path: Path, residents: int, runs: int) -> dict[str, tuple[float, float, str]]:
    conn = sqlite3.connect(path, isolation_level=None)
    last = conn.execute("SELECT MAX(id) FROM alerts").fetchone()[0]
    out = {}
    for name, q in queries(random.Random(2), residents, last).items():
        seen: list[str] = []
        conn.set_trace_callback(seen.append)
        q(conn)
        conn.set_trace_callback(None)
        plan = " | ".join(r[3] for r in conn.execute("EXPLAIN QUERY PLAN " + seen[0]))
        ts = []
        for _ in range(runs):
            t = time.perf_counter()
            q(conn)
            ts.append(time.perf_counter() - t)
        ts.sort()
        out[name] = (ts[len(ts) // 2], ts[min(len(ts) - 1, int(0.95 * len(ts)))], plan)
    conn.close()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--residents", type=int, default=100)
    ap.add_argument("--per-day", type=int, default=8)
    ap.add_argument("--alerts-per-day", type=int, default=100)
    ap.add_argument("--runs", type=int, default=50)
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="store-bench-"))
    ours, peer = tmp / "ours.sqlite3", tmp / "peer.sqlite3"
    t = time.perf_counter()
    build(ours, args.residents, args.per_day, args.alerts_per_day)
    without_new_indexes(ours, peer)
    occ = args.residents * args.per_day * 365
    print(f"a year: {occ} occurrences ({3 * occ} history lines), {args.alerts_per_day * 365} alerts "
          f"({4 * args.alerts_per_day * 365} deliveries), {ours.stat().st_size / 2**20:.0f} MiB, built in "
          f"{time.perf_counter() - t:.0f} s")
    a, b = timed(ours, args.residents, args.runs), timed(peer, args.residents, args.runs)
    ms = 1000.0
    for name in a:
        print(f"{name}: ours p50 {a[name][0] * ms:.2f} ms p95 {a[name][1] * ms:.2f} ms; peer p50 {b[name][0] * ms:.2f} "
              f"ms p95 {b[name][1] * ms:.2f} ms ({b[name][1] / a[name][1]:.1f}x)\n    plan: {a[name][2]}\n"
              f"    peer: {b[name][2]}")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
