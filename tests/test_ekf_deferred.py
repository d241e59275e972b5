"""Scan corrections measured off the event loop: prepare / measure / apply, stale results, the runtime's service."""

from __future__ import annotations

import asyncio
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import WORLDS, write_sim_config

from mobika_server.config import load_config
from mobika_server.localization.ekf import EkfLocalizer
from mobika_server.localization.service import CorrectionService
from mobika_server.mapping.grid import OccupancyGrid
from mobika_server.mapping.map_io import load_map
from mobika_server.messages import Odometry, Pose2D
from mobika_server.sim.simulator import Simulator

DT = 0.02  # [s] odometry period


@pytest.fixture(scope="module")
def grid() -> OccupancyGrid:
    return load_map(WORLDS / "care_home.yaml")


def new_sim(tmp_path: Path) -> Simulator:
    tmp_path.mkdir(parents=True, exist_ok=True)
    sim = Simulator.from_config(load_config(write_sim_config(tmp_path)))
    sim.set_truth(Pose2D(4.7, 5.3, 0.0))
    return sim


def offset_ekf(grid: OccupancyGrid, sim: Simulator) -> EkfLocalizer:
    """An EKF a few centimetres off the truth, so that a correction visibly moves it."""
    t = sim.truth()
    ekf = EkfLocalizer(grid)
    ekf.set_pose(Pose2D(t.x + 0.06, t.y - 0.04, t.theta + 0.03), sim.odometry())
    return ekf


def drive(sim: Simulator, ekf: EkfLocalizer, steps: int) -> None:
    for _ in range(steps):
        sim.step(DT)
        ekf.predict(sim.odometry())


def test_correct_is_prepare_measure_apply(grid: OccupancyGrid, tmp_path: Path) -> None:
    a_sim, b_sim = new_sim(tmp_path / "a"), new_sim(tmp_path / "b")
    a, b = offset_ekf(grid, a_sim), offset_ekf(grid, b_sim)
    c = a.correct(a_sim.scan(), a_sim.time)
    job = b.prepare(b_sim.scan(), b_sim.time)
    d = b.apply(job, job.measure())
    assert c.accepted and d.accepted and c.d2 == d.d2
    assert a.pose() == b.pose()
    np.testing.assert_array_equal(a.covariance, b.covariance)


def test_a_measurement_applied_later_is_carried_by_the_odometry_since(grid: OccupancyGrid, tmp_path: Path) -> None:
    # reference: corrected at once, then driven; deferred: prepared, driven 0.2 s (10 predictions), then applied
    a_sim, b_sim = new_sim(tmp_path / "a"), new_sim(tmp_path / "b")
    for sim in (a_sim, b_sim):
        sim.set_velocity_command(0.4, 0.5)
        sim.step(0.5)
    a, b = offset_ekf(grid, a_sim), offset_ekf(grid, b_sim)
    assert a.correct(a_sim.scan(), a_sim.time).accepted
    job = b.prepare(b_sim.scan(), b_sim.time)
    m = job.measure()
    drive(a_sim, a, 10)
    drive(b_sim, b, 10)
    moved = math.dist(b.pose().as_tuple()[:2], job.guess.as_tuple()[:2])
    assert moved > 0.05  # the robot really moved between prepare and apply
    assert b.apply(job, m).accepted
    pa, pb = a.pose(), b.pose()
    assert math.hypot(pa.x - pb.x, pa.y - pb.y) < 2e-3 and abs(pa.theta - pb.theta) < 1e-3
    truth = b_sim.truth()
    assert math.hypot(pb.x - truth.x, pb.y - truth.y) < 0.03  # and not the prepare-time pose


def test_a_pose_declared_during_the_measurement_drops_it(grid: OccupancyGrid, tmp_path: Path) -> None:
    sim = new_sim(tmp_path)
    ekf = offset_ekf(grid, sim)
    job = ekf.prepare(sim.scan(), sim.time)
    declared = Pose2D(10.6, 4.2, 1.0)
    ekf.set_pose(declared, sim.odometry())
    counts = ekf.diagnostics()["counts"]
    c = ekf.apply(job, job.measure())
    assert c.status == "stale" and not c.accepted
    assert ekf.pose() == declared
    d = ekf.diagnostics()
    assert d["counts"] == counts and d["stale_corrections"] == 1


def test_relocalize_and_an_odometry_restart_make_a_prepared_job_stale(grid: OccupancyGrid, tmp_path: Path) -> None:
    sim = new_sim(tmp_path)
    ekf = offset_ekf(grid, sim)
    job = ekf.prepare(sim.scan(), sim.time)
    ekf.relocalize(Pose2D(4.7, 5.3, 0.0), sim.odometry(), np.diag([0.01, 0.01, 0.01]))
    assert ekf.apply(job, job.measure()).status == "stale"
    sim.step(0.3)
    ekf.predict(sim.odometry())
    job = ekf.prepare(sim.scan(), sim.time)
    ekf.predict(Odometry(0.0, Pose2D(), sim.odometry().twist))  # the base restarted: stamps and pose from zero
    assert ekf.apply(job, job.measure()).status == "stale"
    assert ekf.diagnostics()["stale_corrections"] == 2


def test_the_service_measures_in_a_worker_thread_and_applies_on_the_loop(grid: OccupancyGrid, tmp_path: Path) -> None:
    sim = new_sim(tmp_path)
    ekf = offset_ekf(grid, sim)
    service = CorrectionService(ekf)

    async def main() -> tuple[int, int]:
        service.offer(sim.scan())
        busy_at_once = ekf.diagnostics()["counts"]["accepted"]  # the loop has not yielded: nothing applied yet
        for _ in range(500):  # bounded: 5 s
            if ekf.diagnostics()["counts"]["accepted"]:
                break
            await asyncio.sleep(0.01)
        return busy_at_once, ekf.diagnostics()["counts"]["accepted"]

    before, after = asyncio.run(main())
    assert (before, after) == (0, 1)
    truth = sim.truth()
    assert math.hypot(ekf.pose().x - truth.x, ekf.pose().y - truth.y) < 0.03


def test_the_service_drops_a_measurement_overtaken_by_set_pose(grid: OccupancyGrid, tmp_path: Path) -> None:
    sim = new_sim(tmp_path)
    ekf = offset_ekf(grid, sim)
    service = CorrectionService(ekf)
    declared = Pose2D(10.6, 4.2, 1.0)

    async def main() -> None:
        service.offer(sim.scan())
        ekf.set_pose(declared, sim.odometry())  # before the loop can run the measurement's completion
        for _ in range(500):  # bounded: 5 s
            if ekf.diagnostics()["stale_corrections"]:
                return
            await asyncio.sleep(0.01)

    asyncio.run(main())
    assert ekf.diagnostics()["stale_corrections"] == 1
    assert ekf.pose() == declared
