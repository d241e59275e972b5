"""Reminder scheduler cost: 10,000 reminders, start-up and finding what is due, against a direct linear scan.

Reminders: a mix of daily (08:00 … 20:00 in three zones), every-2-hours, weekly on weekdays and one-off
schedules, started 30 days before the bench's "now" (so start-up has to skip a month of occurrences). Both
schedulers hold one lazy dateutil iterator per reminder (the same Recurrence objects):

- ours: ``ReminderScheduler`` — a binary heap of each reminder's next instant; a tick pops what is due, O(log n)
  per occurrence;
- peer: a dict of each reminder's next instant scanned in full at every tick (what one writes first), O(n) per tick.

Start-up is also timed with the rules walked from their start (dateutil's own xafter, no re-basing of the start
by whole periods), the cost a month-old schedule would have without it.

A simulated day is stepped at a 60 s tick; both must return the same (reminder, instant) pairs. Prints start-up
[s], the mean and p99 cost of one tick [µs] and the ratio peer/ours (> 1: ours is faster).

Usage: .venv/bin/python bench/scheduler_bench.py [--reminders 10000] [--tick 60] [--hours 24]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from collections.abc import Iterator
from datetime import UTC, datetime

from mobika_server.care.reminders.schedule import Recurrence, parse_schedule
from mobika_server.care.reminders.scheduler import ReminderScheduler

ZONES = ("Europe/Berlin", "America/New_York", "Asia/Tokyo")
RULES = ("FREQ=DAILY", "FREQ=HOURLY;INTERVAL=2", "FREQ=WEEKLY;BYDAY=MO,TU,WE,TH,FR", None)
NOW = datetime(2026, 10, 24, 12, tzinfo=UTC).timestamp()


class LinearScheduler:
    """The direct peer: every reminder's next instant in a dict, all of them looked at on every tick."""

    def __init__(self) -> None:
        self.next: dict[str, tuple[float, Iterator[float]]] = {}

    def set(self, rid: str, rec: Recurrence, after: float) -> None:
        it = rec.iter_after(after)
        t = next(it, None)
        if t is not None:
            self.next[rid] = (t, it)

    def pop_until(self, t: float) -> list[tuple[str, float]]:
        out = []
        for rid, (due, it) in list(self.next.items()):
            while due <= t:
                out.append((rid, due))
                nxt = next(it, None)
                if nxt is None:
                    del self.next[rid]
                    break
                due = nxt
                self.next[rid] = (due, it)
        out.sort(key=lambda p: (p[1], p[0]))
        return out


def recurrences(n: int) -> dict[str, Recurrence]:
    out = {}
    for i in range(n):
        rule = RULES[i % len(RULES)]
        start = f"2026-09-24T{8 + i % 13:02d}:{(i * 7) % 60:02d}" if rule else f"2026-10-{25 + i % 5}T{8 + i % 13:02d}:00"
        out[f"r{i}"] = parse_schedule(start, ZONES[i % len(ZONES)], rule)
    return out


def run(sched, recs: dict[str, Recurrence], tick: float, hours: float) -> tuple[float, list[float], list]:
    t0 = time.perf_counter()
    for rid, rec in recs.items():
        sched.set(rid, rec, NOW)
    startup = time.perf_counter() - t0
    costs, got, t = [], [], NOW
    while t < NOW + hours * 3600:
        t += tick
        a = time.perf_counter()
        got += sched.pop_until(t)
        costs.append(time.perf_counter() - a)
    return startup, costs, got


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reminders", type=int, default=10000)
    ap.add_argument("--tick", type=float, default=60.0, help="[s] scheduler period")
    ap.add_argument("--hours", type=float, default=24.0)
    args = ap.parse_args()
    recs = recurrences(args.reminders)
    s_ours, c_ours, got_ours = run(ReminderScheduler(), recs, args.tick, args.hours)
    s_peer, c_peer, got_peer = run(LinearScheduler(), recs, args.tick, args.hours)
    walked = {rid: dataclasses.replace(rec, period_days=None) for rid, rec in recs.items()}
    s_walk = run(ReminderScheduler(), walked, args.tick, 0.0)[0]
    same = sorted(got_ours, key=lambda p: (p[1], p[0])) == got_peer
    if not same:
        raise SystemExit("the two schedulers disagree")
    us = 1e6

    def p99(c: list[float]) -> float:
        return sorted(c)[int(0.99 * (len(c) - 1))]

    mean_o, mean_p = statistics.fmean(c_ours), statistics.fmean(c_peer)
    print(f"{args.reminders} reminders, {len(got_ours)} occurrences in {args.hours:g} h at a {args.tick:g} s tick "
          f"(both agree: {same})")
    print(f"start-up (each reminder to its next occurrence after now): ours {s_ours:.3f} s, peer {s_peer:.3f} s, "
          f"rules walked from their start {s_walk:.3f} s (ratio {s_walk / s_ours:.1f}x)")
    print(f"one tick: ours mean {mean_o * us:.1f} us, p99 {p99(c_ours) * us:.1f} us; "
          f"peer mean {mean_p * us:.1f} us, p99 {p99(c_peer) * us:.1f} us")
    print(f"ratio peer/ours per tick: mean {mean_p / mean_o:.1f}x, p99 {p99(c_peer) / p99(c_ours):.1f}x")


if __name__ == "__main__":
    main()
