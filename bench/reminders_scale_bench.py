"""A whole care home's reminders: start-up, memory and the longest loop stall of the daemon with N stored reminders.

The store is seeded with --reminders reminders (the mix of bench/scheduler_bench.py: daily 08:00 … 20:00 in three
zones, every 2 hours, weekdays, one-off; started 30 days ago) for 20 residents. Each measurement runs in a fresh
process so its RSS is its own, with a lag probe on the event loop (a 5 ms sleep; its overshoot is the stall):

- ours, first start: the real robot (simulation, light config, real time) on the seeded store: ``robot.start()``
  [s], then until the background expansion has stored every occurrence within the horizon [s], then --seconds of
  running; the longest stall over all of it once started [ms] (and the longest within ``robot.start()``, the
  empty robot's as much as ours) and the RSS once expanded [MiB];
- ours, restart: the same store again (expanded: a day of occurrences stored): start-up, stall, RSS;
- for both: the longest scheduler step (wall time, holding the reminders' lock) with the occurrences it saved and
  the store writes (transactions) it took; and, once started, where the stalls come from (``loop_watch.LoopWatch``:
  the loop thread's CPU in its longest iteration and callback and the task it ran, the longest garbage collection,
  how late the loop's select woke);
- ours runs as ``serve`` runs the daemon: its GIL switch interval, and the start-up heap frozen out of the
  garbage collector once started;
- empty: the same robot without reminders: what the reminders add is ours minus this;
- peer, the previous approach: every reminder's body validated, its rule parsed and one live dateutil iterator
  per reminder in a heap (``ReminderScheduler``), on the loop as the component did at start: time [s], stall, RSS
  delta over the process before it.

Usage: .venv/bin/python bench/reminders_scale_bench.py [--reminders 100000] [--seconds 10]
"""

from __future__ import annotations

import argparse
import asyncio
import gc
import json
import logging
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "bench"))

ZONES = ("Europe/Berlin", "America/New_York", "Asia/Tokyo")
RULES = ("FREQ=DAILY", "FREQ=HOURLY;INTERVAL=2", "FREQ=WEEKLY;BYDAY=MO,TU,WE,TH,FR", None)
RESIDENTS = 20
# The robot's clock is pinned, so that every run sees the same reminders fall due: the first start at
# 2026-02-10 09:59:30 UTC (10:59:30 in Berlin, 18:59:30 in Tokyo, 04:59:30 in New York; no DST change near), the
# restart a quarter of an hour later. The schedules start 30 days before the first start.
EPOCH = 1_770_717_570.0
RESTART_AFTER = 900.0  # [s]


def rss_mib() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS")


class LagProbe:
    """The longest overshoot of a 5 ms sleep on the running loop [s]."""

    def __init__(self) -> None:
        self.worst = 0.0
        self._task: asyncio.Task[None] | None = None

    async def _run(self) -> None:
        loop = asyncio.get_running_loop()
        while True:
            t0 = loop.time()
            await asyncio.sleep(0.005)
            self.worst = max(self.worst, loop.time() - t0 - 0.005)

    def start(self) -> None:
        self._task = asyncio.ensure_future(self._run())

    def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()


def config(directory: Path):
    from alerts_receivers import light_config

    from mobika_server.config import load_config

    return load_config(light_config(directory))


def body(i: int, now: float) -> tuple[str, str]:
    """(resident, body JSON) of bench reminder ``i``: schedules started 30 days before ``now``."""
    from datetime import UTC, datetime, timedelta

    rule = RULES[i % len(RULES)]
    start = datetime.fromtimestamp(now, UTC) - timedelta(days=30)
    if rule is None:
        start += timedelta(days=31 + i % 5)
    local = start.strftime("%Y-%m-%d") + f"T{8 + i % 13:02d}:{(i * 7) % 60:02d}"
    resident = f"res{i % RESIDENTS}"
    data = {"resident_id": resident, "kind": "medication" if i % 2 else "drink", "title": f"reminder {i}",
            "text": "One tablet with a glass of water, please", "schedule": {"start": local,
            "timezone": ZONES[i % len(ZONES)], "rrule": rule}, "late_window": 1800.0, "reask_interval": 120.0,
            "reask_count": 2, "escalate_after": 3600.0, "needs_confirmation": True}
    return resident, json.dumps(data)


def seed(directory: Path, n: int) -> None:
    """Residents through the component (locations first), then ``n`` reminders as rows (as N creates would)."""
    from conftest import TOKEN_ENV

    from mobika_server.care.residents.model import ResidentBody
    from mobika_server.runtime import Robot

    async def main() -> None:
        robot = Robot(config(directory), environ=TOKEN_ENV, epoch=EPOCH - 60.0)
        await robot.start()
        try:
            await robot.put_location("room_1", 1.0, 1.0, 0.0)
            residents = robot.components["residents"]
            for k in range(RESIDENTS):
                await residents.create(ResidentBody.model_validate(
                    {"name": f"Resident {k}", "room": "room_1", "timezone": ZONES[k % len(ZONES)]}), f"res{k}")
        finally:
            await robot.stop()

    asyncio.run(main())
    now = EPOCH - 60.0
    conn = sqlite3.connect(directory / "data" / "mobika.sqlite3")
    with conn:
        conn.executemany(
            "INSERT INTO reminders (id, resident_id, body, cursor, created_at, updated_at, changed_by)"
            " VALUES (?, ?, ?, ?, '2026-01-01T00:00:00.000Z', '2026-01-01T00:00:00.000Z', 'bench')",
            ((f"r{i:011d}", *body(i, now), now) for i in range(n)),
        )
    conn.close()


def measure_ours(directory: Path, seconds: float, epoch: float) -> dict[str, float]:
    from conftest import TOKEN_ENV

    from loop_watch import LoopWatch

    from mobika_server.api.server import GIL_SWITCH_INTERVAL
    from mobika_server.care.reminders import component
    from mobika_server.care.reminders.component import Reminders
    from mobika_server.runtime import Robot

    own = {"start": 0.0, "step": 0.0, "step_writes": 0, "step_saved": 0}
    start, step, save_states = Reminders.start, Reminders.step, component.save_states
    writes = {"calls": 0, "items": 0}

    async def timed(self: Reminders) -> None:
        t = time.perf_counter()
        await start(self)
        own["start"] = time.perf_counter() - t

    async def timed_step(self: Reminders) -> None:
        calls, items, t = writes["calls"], writes["items"], time.perf_counter()
        await step(self)
        took = time.perf_counter() - t
        if took > own["step"]:
            own["step"], own["step_writes"] = took, writes["calls"] - calls
            own["step_saved"] = writes["items"] - items

    def counted(c, items):  # noqa: ANN001, ANN202
        writes["calls"] += 1
        writes["items"] += len(items)
        return save_states(c, items)

    Reminders.start, Reminders.step, component.save_states = timed, timed_step, counted

    watch = LoopWatch()
    watch.install()
    sys.setswitchinterval(GIL_SWITCH_INTERVAL)  # as ``serve`` runs the daemon

    async def main() -> dict[str, float]:
        probe = LagProbe()
        rss0 = rss_mib()
        probe.start()
        robot = Robot(config(directory), environ=TOKEN_ENV, epoch=epoch)
        t0 = time.perf_counter()
        await robot.start()
        startup = time.perf_counter() - t0
        gc.freeze()  # as ``serve`` does once serving: the start-up heap is out of every later collection
        in_start, probe.worst = probe.worst, 0.0
        watch.reset()
        comp = robot.components.get("reminders")
        horizon = comp.cfg.horizon if comp is not None else 0.0
        while comp is not None and comp._next_expand is not None and comp._next_expand <= robot.epoch_now() + horizon:
            await asyncio.sleep(0.1)
        expanded = time.perf_counter() - t0
        await asyncio.sleep(seconds)
        out = {"startup": startup, "own": own["start"], "step": own["step"], "step_writes": own["step_writes"],
               "step_saved": own["step_saved"], "expanded": expanded, "stall": probe.worst, "stall_start": in_start,
               "rss": rss_mib(), "rss0": rss0, "stored": 0, **watch.report()}
        probe.stop()
        await robot.stop()
        return out

    out = asyncio.run(main())
    conn = sqlite3.connect(directory / "data" / "mobika.sqlite3")
    out["stored"] = conn.execute("SELECT COUNT(*) FROM occurrences").fetchone()[0]
    conn.close()
    return out


def measure_peer(directory: Path) -> dict[str, float]:
    """The previous start-up: every reminder validated and parsed, one live dateutil iterator each, on the loop."""
    from mobika_server.care.reminders.model import ReminderBody
    from mobika_server.care.reminders.schedule import parse_schedule
    from mobika_server.care.reminders.scheduler import ReminderScheduler

    conn = sqlite3.connect(directory / "data" / "mobika.sqlite3")
    rows = conn.execute("SELECT id, body, cursor FROM reminders WHERE deleted_at IS NULL ORDER BY id").fetchall()
    conn.close()

    async def main() -> dict[str, float]:
        probe = LagProbe()
        probe.start()
        await asyncio.sleep(0.02)
        rss0 = rss_mib()
        t0 = time.perf_counter()
        sched, held = ReminderScheduler(), {}
        for rid, text, cursor in rows:
            b = ReminderBody.model_validate(json.loads(text), strict=False, context={"stored": True})
            rule = parse_schedule(b.schedule.start, b.schedule.timezone or "UTC", b.schedule.rrule)
            held[rid] = {"id": rid, **b.model_dump()}
            sched.set(rid, rule, cursor)
        startup = time.perf_counter() - t0
        await asyncio.sleep(0.02)
        probe.stop()
        return {"startup": startup, "stall": probe.worst, "rss": rss_mib(), "rss0": rss0, "held": len(held)}

    return asyncio.run(main())


def child(args: list[str]) -> dict[str, float]:
    out = subprocess.run([sys.executable, __file__, *args], capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise SystemExit(f"{args}: {out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    from loop_watch import LoopWatch

    logging.basicConfig(level=logging.ERROR)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reminders", type=int, default=100_000)
    ap.add_argument("--seconds", type=float, default=10.0, help="[s] of running after the expansion")
    ap.add_argument("--measure", choices=("ours", "peer"), help=argparse.SUPPRESS)
    ap.add_argument("--dir", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--epoch", type=float, default=EPOCH, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.measure == "ours":
        print(json.dumps(measure_ours(args.dir, args.seconds, args.epoch)))
        return
    if args.measure == "peer":
        print(json.dumps(measure_peer(args.dir)))
        return
    tmp = Path(tempfile.mkdtemp(prefix="reminders-scale-"))
    full, empty = tmp / "full", tmp / "empty"
    full.mkdir()
    empty.mkdir()
    t0 = time.perf_counter()
    seed(full, args.reminders)
    seed(empty, 0)
    print(f"seeded {args.reminders} reminders for {RESIDENTS} residents in {time.perf_counter() - t0:.1f} s")
    secs = ["--seconds", str(args.seconds)]
    base = child(["--measure", "ours", "--dir", str(empty), *secs])
    first = child(["--measure", "ours", "--dir", str(full), *secs])
    again = child(["--measure", "ours", "--dir", str(full), "--epoch", str(EPOCH + RESTART_AFTER), *secs])
    peer = child(["--measure", "peer", "--dir", str(full)])
    ms = 1000.0
    print(f"empty robot:          start-up {base['startup']:.2f} s, RSS {base['rss']:.0f} MiB, "
          f"longest stall once started {base['stall'] * ms:.1f} ms (in robot.start() {base['stall_start'] * ms:.1f} "
          f"ms); {LoopWatch.line(base)}")
    for name, r in (("ours, first start", first), ("ours, restart", again)):
        print(f"{name + ':':<21} start-up {r['startup']:.2f} s (+{r['startup'] - base['startup']:.2f}; "
              f"reminders.start() {r['own'] * ms:.1f} ms), all within "
              f"the horizon stored after {r['expanded']:.1f} s ({r['stored']} occurrences), RSS {r['rss']:.0f} MiB "
              f"(+{r['rss'] - base['rss']:.0f}), longest stall once started {r['stall'] * ms:.1f} ms (in robot.start() "
              f"{r['stall_start'] * ms:.1f} ms); longest scheduler step "
              f"{r['step']:.2f} s ({r['step_saved']} occurrences saved in {r['step_writes']} store writes)")
        print(f"{'':<22}{LoopWatch.line(r)}")
    print(f"peer (previous start): {peer['startup']:.2f} s on the loop (its stall {peer['stall'] * ms:.0f} ms), "
          f"+{peer['rss'] - peer['rss0']:.0f} MiB for {peer['held']} live iterators and reminders")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
