"""Supervised tasks restart with backoff and stop in reverse order, in virtual time."""

import asyncio

from mobika_server.clock import Clock, run_virtual
from mobika_server.looplag import LoopLagMonitor
from mobika_server.supervisor import Supervisor


def test_crashing_task_is_restarted_with_growing_backoff_and_reported() -> None:
    starts: list[float] = []

    async def flaky() -> None:
        starts.append(asyncio.get_running_loop().time())
        if len(starts) < 4:
            raise RuntimeError("device unplugged")
        await asyncio.sleep(3600)

    async def main() -> dict:
        sv = Supervisor(min_backoff=0.2, max_backoff=10.0)
        sv.spawn("dev", flaky)
        await asyncio.sleep(5.0)
        report = sv.report()
        await sv.stop_all()
        return report

    report = run_virtual(main())
    gaps = [round(b - a, 6) for a, b in zip(starts, starts[1:])]
    assert gaps == [0.2, 0.4, 0.8]
    assert report["dev"]["state"] == "running"
    assert report["dev"]["restarts"] == 3
    assert "device unplugged" in report["dev"]["last_error"]


def test_stop_all_runs_newest_first_and_is_bounded() -> None:
    order: list[str] = []

    def job(name: str):
        async def run() -> None:
            try:
                await asyncio.sleep(3600)
            finally:
                order.append(name)

        return run

    ignored = []

    async def stubborn() -> None:
        try:
            await asyncio.sleep(3600)
        except asyncio.CancelledError:
            ignored.append(True)  # swallows the first cancel, like a driver stuck in a blocking call
        await asyncio.sleep(5.0)

    async def main() -> dict:
        sv = Supervisor()
        sv.spawn("a", job("a"))
        sv.spawn("b", job("b"))
        sv.spawn("stubborn", stubborn)
        await asyncio.sleep(0.1)
        await sv.stop_all(timeout=0.3)
        report = sv.report()
        await asyncio.sleep(6.0)
        report["after"] = sv.report()["stubborn"]
        return report

    report = run_virtual(main())
    assert order == ["b", "a"]
    assert report["stubborn"]["state"] == "abandoned" and ignored
    assert report["after"]["state"] == "stopped" and report["after"]["restarts"] == 0
    assert report["a"]["state"] == "stopped"


def test_clock_scales_robot_time() -> None:
    async def main() -> tuple[float, float]:
        clock = Clock(scale=4.0)
        clock.now()
        loop = asyncio.get_running_loop()
        t0 = loop.time()
        await clock.sleep(2.0)
        return clock.now(), loop.time() - t0

    robot_t, loop_t = run_virtual(main())
    assert robot_t == 2.0 and loop_t == 0.5


def test_loop_lag_monitor_sees_a_blocked_loop() -> None:
    import time

    async def main() -> dict:
        mon = LoopLagMonitor(interval=0.01)
        task = asyncio.create_task(mon.run())
        await asyncio.sleep(0.05)
        time.sleep(0.03)
        await asyncio.sleep(0.05)
        task.cancel()
        return mon.stats()

    stats = asyncio.run(main())
    assert stats["samples"] >= 3
    assert stats["max_ms"] >= 20.0


def test_a_one_shot_name_is_free_again_once_its_task_ended_but_not_while_it_runs() -> None:
    ran: list[int] = []

    def once(n: int):
        async def run() -> None:
            await asyncio.sleep(1.0)
            ran.append(n)
        return run

    async def main() -> tuple[str, dict]:
        sv = Supervisor()
        sv.spawn("report.anna", once(1), restart=False)
        try:
            sv.spawn("report.anna", once(2), restart=False)
            refused = "no"
        except ValueError as err:
            refused = str(err)
        await asyncio.sleep(2.0)
        sv.spawn("report.anna", once(3), restart=False)  # the first report is done: the same person falls again
        await asyncio.sleep(2.0)
        return refused, sv.report()

    refused, report = run_virtual(main())
    assert refused == "task 'report.anna' already supervised"
    assert ran == [1, 3] and report["report.anna"]["state"] == "done"
