"""The lockstep runner: deterministic with a seed, the same pieces as the daemon."""

import math
from pathlib import Path

from conftest import write_sim_config

from mobika_server.clock import VirtualTimeLoop
from mobika_server.config import load_config
from mobika_server.lockstep import LockstepRunner


def drive_square(run: LockstepRunner) -> tuple:
    for _ in range(4):
        for _ in range(15):
            run.robot.teleop(0.3, 0.0)
            run.advance(0.2)
        for _ in range(6):
            run.robot.teleop(0.0, 1.3)
            run.advance(0.2)
    run.advance(1.0)
    truth = run.sim.truth()
    odom = run.robot.hub.latest("odom")
    scan = run.robot.hub.latest("scan")
    return truth, odom.pose, scan.ranges.tobytes(), run.sim.time


def test_same_seed_gives_the_same_run(tmp_path: Path) -> None:
    results = []
    for i in range(2):
        d = tmp_path / str(i)
        d.mkdir()
        cfg = load_config(write_sim_config(d))
        with LockstepRunner(cfg) as run:
            results.append(drive_square(run))
    assert results[0] == results[1]
    truth, odom_pose, _, sim_time = results[0]
    assert sim_time > 17.0
    assert math.hypot(truth.x - odom_pose.x, truth.y - odom_pose.y) > 0.0


def test_different_seeds_differ(tmp_path: Path) -> None:
    out = []
    for seed in (1, 2):
        d = tmp_path / str(seed)
        d.mkdir()
        cfg = load_config(write_sim_config(d))
        cfg = cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"seed": seed})})
        with LockstepRunner(cfg) as run:
            run.advance(1.0)
            out.append(run.robot.hub.latest("scan").ranges.tobytes())
    assert out[0] != out[1]


def test_timers_of_one_deadline_run_in_the_order_they_were_scheduled() -> None:
    """asyncio orders its timer heap by deadline alone; in lockstep equal deadlines must come out first-in first-out
    whatever else was pushed meanwhile, or a run depends on when a worker thread's answer arrived."""
    loop = VirtualTimeLoop()
    order: list[int] = []
    try:
        for i in range(40):
            loop.call_at(1.0, order.append, i)
            loop.call_at(0.5 + (i * 7 % 11) / 10.0, lambda: None)  # other deadlines reshuffle the heap
        loop.call_at(1.5, loop.stop)
        loop.run_forever()
    finally:
        loop.close()
    assert order == list(range(40))
