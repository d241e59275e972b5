"""The loop search in a worker process: the same map as the sequential mapper, bit for bit, rewinds and all."""

from __future__ import annotations

import signal

import numpy as np
import pytest
from pydantic import ValidationError
from test_slam_mapper import _scans, _there_and_back

from mobika_server.slam.builder import build_map
from mobika_server.slam.config import SlamConfig
from mobika_server.slam.loop_worker import LoopWorker
from mobika_server.slam.mapper import GraphSlam
from mobika_server.slam.pipelined import PipelinedSlam
from mobika_server.slam.synthetic_odometry import synthetic_odometry


@pytest.fixture(scope="module")
def drive() -> tuple[np.ndarray, list]:
    truth = _there_and_back()
    return synthetic_odometry(truth, np.random.default_rng(5), noise=0.05, drift=0.04), _scans(truth)


def _run(slam: GraphSlam, odom: np.ndarray, scans: list) -> GraphSlam:
    for o, s in zip(odom, scans, strict=True):
        slam.update(o, s)
    return slam


@pytest.mark.parametrize("every", [1, 10])
def test_the_worker_gives_the_sequential_map(drive, every: int) -> None:
    odom, scans = drive
    cfg = SlamConfig(loop_min_travel=6.0, optimise_every=every)
    seq = _run(GraphSlam(cfg), odom, scans)
    par = PipelinedSlam(cfg)
    try:
        _run(par, odom, scans).finish()
    finally:
        par.close()
    assert seq.stats.optimisations >= 2 and par.rewinds == seq.stats.optimisations  # searches that optimised
    assert np.array_equal(par.trajectory(), seq.trajectory())
    assert [(e.i, e.j, e.loop) for e in par.graph.edges] == [(e.i, e.j, e.loop) for e in seq.graph.edges]
    assert np.array_equal(np.array([e.z for e in par.graph.edges]), np.array([e.z for e in seq.graph.edges]))
    names = ("scans", "matched", "retries", "retried", "keyframes", "loop_searches", "loop_candidates")
    for name in (*names, "loop_closures", "loop_maps"):
        assert getattr(par.stats, name) == getattr(seq.stats, name), name


def test_build_map_with_and_without_the_worker_is_the_same(drive) -> None:
    odom, scans = drive
    runs = [build_map(odom, scans, SlamConfig(loop_min_travel=6.0, loop_workers=w)) for w in (0, 1)]
    assert runs[0].loop_edges >= 2
    assert np.array_equal(runs[0].trajectory, runs[1].trajectory)
    assert np.array_equal(runs[0].grid.data, runs[1].grid.data)


def test_a_worker_that_fails_raises_its_error_in_the_build() -> None:
    worker = LoopWorker(SlamConfig())
    try:
        worker.submit(3, np.zeros((2, 3)), np.zeros(2), [])  # keyframe 3 of 2: the search's own IndexError
        with pytest.raises(IndexError):
            worker.result()
    finally:
        worker.close()


def test_a_build_stopped_while_a_search_runs_ends_its_worker_at_once() -> None:
    worker = LoopWorker(SlamConfig())
    clouds = [np.random.default_rng(1).uniform(-5.0, 5.0, (400, 2)) for _ in range(60)]
    poses = np.column_stack((np.linspace(0.0, 30.0, 60), np.zeros(60), np.zeros(60)))
    worker.submit(59, poses, np.linspace(0.0, 30.0, 60), clouds)  # its answer is never read
    worker.close()
    assert worker._proc.returncode == -signal.SIGKILL


@pytest.mark.parametrize("bad", [-1, 2])
def test_loop_workers_is_zero_or_one(bad: int) -> None:
    with pytest.raises(ValidationError, match="loop_workers"):
        SlamConfig(loop_workers=bad)
    assert SlamConfig().loop_workers == 1
