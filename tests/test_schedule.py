"""Schedules and the scheduler: wall-clock recurrences across daylight-saving changes, the heap against a scan."""

import gc
import itertools
from datetime import UTC, datetime
from zoneinfo import ZoneInfo

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mobika_server.care.reminders.schedule import compact, expanded, parse_schedule
from mobika_server.care.reminders.scheduler import ReminderScheduler
from mobika_server.errors import InvalidRequest

BERLIN = ZoneInfo("Europe/Berlin")


def local(ts: float, tz=BERLIN) -> str:
    return datetime.fromtimestamp(ts, tz).strftime("%Y-%m-%d %H:%M %Z")


def day(y, m, d) -> float:
    return datetime(y, m, d, tzinfo=UTC).timestamp()


@pytest.mark.parametrize("first, last", [((2026, 3, 26), (2026, 4, 1)), ((2026, 10, 22), (2026, 10, 29))])
def test_the_0800_dose_is_taken_once_a_day_across_the_change(first, last):
    rec = parse_schedule("2026-01-01T08:00", "Europe/Berlin", "FREQ=DAILY")
    times = rec.between(day(*first), day(*last))
    assert [local(t)[11:16] for t in times] == ["08:00"] * len(times)
    assert len(times) == (datetime(*last) - datetime(*first)).days
    assert len({local(t)[:10] for t in times}) == len(times)  # no day doubled or skipped
    gaps = sorted({round(b - a) for a, b in zip(times, times[1:])})
    assert gaps == [82800, 86400] if first[1] == 3 else [86400, 90000]  # the 23 h and 25 h days


def test_a_time_in_the_spring_gap_moves_forward_and_an_ambiguous_one_is_taken_once():
    gap = parse_schedule("2026-03-27T02:30", "Europe/Berlin", "FREQ=DAILY;COUNT=4")
    assert [local(t) for t in gap.between(0, 2e9)] == [
        "2026-03-27 02:30 CET", "2026-03-28 02:30 CET", "2026-03-29 03:30 CEST", "2026-03-30 02:30 CEST",
    ]
    twice = parse_schedule("2026-10-24T02:30", "Europe/Berlin", "FREQ=DAILY;COUNT=3")
    assert [local(t) for t in twice.between(0, 2e9)] == [
        "2026-10-24 02:30 CEST", "2026-10-25 02:30 CEST", "2026-10-26 02:30 CET",
    ]


def test_rules_with_until_weekdays_and_one_off_schedules():
    weekly = parse_schedule("2026-12-01T10:30", "America/New_York", "FREQ=WEEKLY;BYDAY=TU,TH;UNTIL=20261215T235959Z")
    assert [local(t, ZoneInfo("America/New_York"))[:10] for t in weekly.between(0, 2e9)] == [
        "2026-12-01", "2026-12-03", "2026-12-08", "2026-12-10", "2026-12-15",
    ]
    once = parse_schedule("2026-12-24T18:00", "Europe/Berlin", None)
    assert once.between(0, 2e9) == [datetime(2026, 12, 24, 17, tzinfo=UTC).timestamp()]
    assert once.between(day(2026, 12, 25), 2e9) == []


@pytest.mark.parametrize("start, zone, rule, field", [
    ("2026-01-01T08:00", "Europe/Berlin", "FREQ=FORTNIGHTLY", "schedule.rrule"),
    ("2026-01-01T08:00", "Europe/Berlin", "FREQ=DAILY;BYHOUR=25", "schedule.rrule"),
    ("2026-01-01T08:00", "Europe/Berlin", "FREQ=SECONDLY", "schedule.rrule"),
    ("2026-01-01T08:00", "Europe/Berlin", "DTSTART:20260101T080000\nRRULE:FREQ=DAILY", "schedule.rrule"),
    ("2026-01-01T08:00", "Europe/Berlin", "FREQ=DAILY;UNTIL=20260301T000000", "schedule.rrule"),
    ("2026-01-01T08:00", "Berlin", "FREQ=DAILY", "schedule.timezone"),
    ("08:00", "Europe/Berlin", "FREQ=DAILY", "schedule.start"),
])
def test_bad_schedules_name_the_field(start, zone, rule, field):
    with pytest.raises(InvalidRequest) as err:
        parse_schedule(start, zone, rule)
    assert err.value.field == field


RULES = ["FREQ=DAILY", "FREQ=HOURLY;INTERVAL=2", "FREQ=WEEKLY;BYDAY=MO,WE,FR", "FREQ=DAILY;COUNT=3", None]


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(RULES), st.integers(0, 23), st.integers(0, 59)), min_size=1, max_size=12),
       st.lists(st.integers(60, 6 * 3600), min_size=1, max_size=10))
def test_the_heap_scheduler_gives_what_a_scan_of_every_reminder_gives(reminders, steps):
    t0 = day(2026, 3, 28)
    sched, recs = ReminderScheduler(), {}
    for i, (rule, hh, mm) in enumerate(reminders):
        recs[f"r{i}"] = parse_schedule(f"2026-03-27T{hh:02d}:{mm:02d}", "Europe/Berlin", rule)
        sched.set(f"r{i}", recs[f"r{i}"], t0)
    sched.remove("r0")
    t, got, want = t0, [], []
    for dt in steps:
        got += sched.pop_until(t + dt)
        want += sorted(((rid, x) for rid, rec in recs.items() if rid != "r0" for x in rec.between(t, t + dt)),
                       key=lambda p: (p[1], p[0]))
        t += dt
    assert sorted(got, key=lambda p: (p[1], p[0])) == want
    assert [x for _, x in got] == sorted(x for _, x in got)


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(["FREQ=DAILY", "FREQ=DAILY;INTERVAL=3", "FREQ=WEEKLY;BYDAY=MO,FR", "FREQ=WEEKLY;INTERVAL=2",
                        "FREQ=HOURLY;INTERVAL=5", "FREQ=HOURLY;INTERVAL=3;BYMINUTE=0,30",
                        "FREQ=DAILY;UNTIL=20270101T000000Z"]),
       st.sampled_from(["Europe/Berlin", "America/New_York", "Australia/Sydney"]),
       st.integers(0, 900 * 86400), st.integers(0, 86399))
def test_a_rule_moved_forward_by_whole_periods_gives_the_same_occurrences(rule, zone, offset, tod):
    rec = parse_schedule(f"2025-01-01T{tod // 3600:02d}:{tod % 3600 // 60:02d}", zone, rule)
    after = day(2025, 1, 1) + offset
    quick = rec.iter_after(after)
    full = (dt.timestamp() for dt in rec.rule.xafter(datetime.fromtimestamp(after, UTC), inc=False))
    assert [next(quick, None) for _ in range(12)] == [next(full, None) for _ in range(12)]


@pytest.mark.parametrize("rule", [
    None, "FREQ=DAILY", "FREQ=HOURLY;INTERVAL=2", "FREQ=WEEKLY;BYDAY=MO,TU,WE,TH,FR", "FREQ=MONTHLY;BYDAY=2TU",
    "FREQ=MONTHLY;BYDAY=-1FR;COUNT=10", "FREQ=YEARLY;BYMONTH=3;BYMONTHDAY=15", "FREQ=YEARLY;BYDAY=1MO",
    "FREQ=WEEKLY;INTERVAL=2;BYDAY=SA,SU;UNTIL=20270101T000000Z", "FREQ=MONTHLY;BYDAY=MO,TU,WE,TH,FR;BYSETPOS=-1",
    "FREQ=DAILY;BYHOUR=8,20;BYMINUTE=0,30", "FREQ=WEEKLY;WKST=SU;BYDAY=TU,TH;INTERVAL=2", "FREQ=DAILY;COUNT=5",
])
@pytest.mark.parametrize("zone", ["Europe/Berlin", "America/New_York"])
def test_a_compact_schedule_gives_the_same_occurrences_and_the_collector_untracks_it(rule, zone):
    rec = parse_schedule("2025-03-30T02:30", zone, rule, check=False)
    kept = compact(rec)
    again = expanded(kept)
    for after in (day(2025, 1, 1), day(2025, 3, 30), day(2026, 10, 20), day(2029, 6, 1)):
        assert list(itertools.islice(again.iter_after(after), 40)) == list(itertools.islice(rec.iter_after(after), 40))
    for _ in range(4):  # a tuple is untracked once all it holds is: one level of nesting a collection
        gc.collect()
    assert gc.is_tracked(kept) == ("2TU" in (rule or "") or "-1FR" in (rule or "") or "1MO" in (rule or ""))
