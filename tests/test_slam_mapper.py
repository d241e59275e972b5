"""Graph SLAM on scans of the simulated care home: a there-and-back drive on drifting odometry closes its loop,
the map build CLI reads MCAP recordings and CARMEN logs, and the loop-closure gates hold."""

from __future__ import annotations

import gzip
import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import WORLDS

from mobika_server.cli import main
from mobika_server.config import LidarConfig
from mobika_server.mapping.map_io import load_map
from mobika_server.messages import Odometry, Pose2D, Twist
from mobika_server.sim.lidar import SimLidar
from mobika_server.sim.world import load_world
from mobika_server.slam.agreement import map_agreement
from mobika_server.slam.synthetic_odometry import synthetic_odometry
from mobika_server.slam.config import SlamConfig
from mobika_server.slam import loop_closure
from mobika_server.slam.loop_closure import LoopCandidate, consistent
from mobika_server.slam.mapper import GraphSlam
from mobika_server.slam.recording import McapRecorder
from mobika_server.slam.se2 import between

LOG = Path(__file__).parent / "data" / "datasets" / "intel-corrected.log.gz"


def _there_and_back() -> np.ndarray:
    """Down the care home's corridor (y = 5.3 m) from x = 1.5 m to 12 m, turn on the spot, and back to 2 m."""
    out = [(x, 5.3, 0.0) for x in np.arange(1.5, 12.0, 0.2)]
    out += [(12.0, 5.3, th) for th in np.linspace(0.0, math.pi, 12)[1:]]
    out += [(x, 5.3, math.pi) for x in np.arange(11.8, 2.0, -0.2)]
    return np.array(out)


def _scans(truth: np.ndarray) -> list:
    lidar = SimLidar(load_world(WORLDS / "care_home.toml"), LidarConfig(), 0.005, 0.0, np.random.default_rng(2))
    return [lidar.scan(Pose2D(*p), 0.1 * k) for k, p in enumerate(truth)]


@pytest.fixture(scope="module")
def drive() -> tuple[np.ndarray, np.ndarray, list]:
    truth = _there_and_back()
    odom = synthetic_odometry(truth, np.random.default_rng(5), noise=0.05, drift=0.04)
    return truth, odom, _scans(truth)


def _final_error(traj: np.ndarray, truth: np.ndarray) -> float:
    est = between(traj[0], traj[-1])
    ref = between(truth[0], truth[-1])
    return float(np.hypot(*(est[:2] - ref[:2])))


def test_the_loop_closes_and_beats_the_front_end_alone(drive) -> None:
    truth, odom, scans = drive
    errors, closures = {}, {}
    for lc in (False, True):
        slam = GraphSlam(SlamConfig(loop_closure=lc, loop_min_travel=6.0))
        for o, s in zip(odom, scans, strict=True):
            slam.update(o, s)
        errors[lc], closures[lc] = _final_error(slam.trajectory(), truth), slam.graph.loop_edges
    assert _final_error(odom, truth) > 0.3  # the odometry drifted
    assert closures[False] == 0 and closures[True] >= 2
    assert errors[True] < 0.05, errors
    assert errors[True] <= errors[False]


def test_map_build_from_a_recording(drive, tmp_path: Path, capsys) -> None:
    truth, odom, scans = drive
    rec = McapRecorder(tmp_path / "drive.mcap")
    for k, (o, s) in enumerate(zip(odom, scans, strict=True)):
        rec.odometry(Odometry(s.stamp - 0.01, Pose2D(*o), Twist()))
        rec.scan(s)
        rec.odometry(Odometry(s.stamp + 0.01, Pose2D(*o), Twist()))
        if k == 0:
            rec.virtual_scan(s)
    rec.close()
    out = tmp_path / "built.yaml"
    assert main(["map", "build", str(tmp_path / "drive.mcap"), str(out), "--json"]) == 0
    captured = capsys.readouterr()
    summary = json.loads(captured.out.strip().splitlines()[-1])
    assert summary["scans"] == len(scans) and summary["loop_closures"] >= 2
    assert "scan matching [" in captured.err and "grid [" in captured.err  # the progress bars
    grid = load_map(out)
    assert grid.resolution == 0.05 and (grid.data == 100).sum() > 500
    # the map frame starts at the first scan (the truth's start): the walls it saw are where the world has them
    agree = map_agreement(grid, load_map(WORLDS / "care_home.yaml"), (truth[0, 0], truth[0, 1]))
    assert agree.truth_cells > 500 and agree.truth_found >= 0.85 and agree.built_true >= 0.95, agree


def test_map_build_from_a_carmen_log_prints_the_rpe(tmp_path: Path, capsys) -> None:
    short = tmp_path / "short.log.gz"
    with gzip.open(LOG, "rt") as src, gzip.open(short, "wt") as dst:
        n = 0
        for line in src:
            if line.startswith("FLASER"):
                n += 1
                if n > 40:
                    break
            dst.write(line)
    out = tmp_path / "intel.yaml"
    argv = ["map", "build", "--carmen", str(short), str(out), "--json", "--synthetic-odometry", "--seed", "3"]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    acc, odo = summary["accuracy"], summary["accuracy_odometry"]
    assert summary["scans"] == 40 and acc["rpe"]["pairs"] == 39
    assert acc["rpe"]["rot_mean_deg"] < odo["rpe"]["rot_mean_deg"]
    assert acc["rpe"]["trans_mean_m"] < 0.06
    assert main(["map", "build", "--carmen", str(short), str(out), str(out)]) == 2
    assert main(["map", "build", str(tmp_path / "missing.mcap"), str(out)]) == 2
    assert "cannot read recording" in capsys.readouterr().err


def test_map_build_uses_the_logs_own_odometry_and_prints_no_rpe_without_a_reference(tmp_path: Path, capsys) -> None:
    short = tmp_path / "short.log"
    with gzip.open(LOG, "rt") as src:
        short.write_text("".join(line for _, line in zip(range(400), src)))
    out = tmp_path / "own.yaml"
    assert main(["map", "build", "--carmen", str(short), str(out), "--json"]) == 0
    printed = capsys.readouterr().out
    summary = json.loads(printed.strip().splitlines()[-1])
    assert "accuracy" not in summary and "relative pose error" not in printed and "odometry alone" not in printed
    rows = [ln.split() for ln in (tmp_path / "own.tum").read_text().splitlines() if not ln.startswith("#")]
    assert len(rows) == summary["scans"] and all(len(r) == 8 for r in rows)
    first = next(ln.split() for ln in short.read_text().splitlines() if ln.startswith("FLASER"))
    assert float(rows[0][0]) == pytest.approx(float(first[188]))  # the scan's own time
    assert main(["map", "build", "--carmen", str(short), str(out), "--odom-noise", "0.1"]) == 2
    assert "need --synthetic-odometry" in capsys.readouterr().err
    assert main(["map", "build", "--carmen", str(short), str(out), "--json", "--reference", str(LOG)]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    # the log's own odometry is the corrected trajectory here: the build moves off it by the scan matching alone
    assert summary["accuracy_odometry"]["rpe"]["trans_mean_m"] == 0.0
    assert summary["accuracy"]["rpe"]["pairs"] == summary["scans"] - 1


def test_closures_agree_only_when_their_corrections_do() -> None:
    cfg = SlamConfig()
    poses = np.array([[0.1 * k, 0.0, 0.0] for k in range(60)])
    shift = np.array([0.0, 0.5, 0.0])  # the recent poses drifted 0.5 m to the left
    a = LoopCandidate(50, 2, between(poses[2], poses[50] - shift), 0.9, 0.9)
    b = LoopCandidate(54, 6, between(poses[6], poses[54] - shift), 0.9, 0.9)
    wrong = LoopCandidate(54, 6, between(poses[6], poses[54] + shift), 0.9, 0.9)
    far = LoopCandidate(10, 2, between(poses[2], poses[10] - shift), 0.9, 0.9)
    assert consistent(poses, a, b, cfg)
    assert not consistent(poses, a, wrong, cfg)
    assert not consistent(poses, a, far, cfg)  # more than loop_consistency_window keyframes apart


def test_two_closures_of_one_keyframe_do_not_confirm_each_other(monkeypatch: pytest.MonkeyPatch) -> None:
    """The same scan matched in two overlapping windows agrees with itself, right or wrong: keyframe 50's two
    closures wait; keyframe 52's, agreeing with them, confirms both."""
    cfg = SlamConfig()
    poses = np.array([[0.1 * k, 0.0, 0.0] for k in range(60)])
    shift = np.array([0.0, 0.5, 0.0])
    found = {(i, j): LoopCandidate(i, j, between(poses[j], poses[i] - shift), 0.9, 0.9) for i, j in
             [(50, 2), (50, 14), (52, 4)]}
    monkeypatch.setattr(loop_closure, "candidates", lambda p, t, k, c: [j for i, j in found if i == k])
    monkeypatch.setattr(loop_closure, "match_candidate", lambda p, cl, k, j, c, m: found[(k, j)])
    searcher = loop_closure.LoopSearcher(cfg, [])
    travel = np.arange(60.0)
    assert searcher.search(50, poses, travel).accepted == []
    assert {(c.i, c.j) for c in searcher.search(52, poses, travel).accepted} == {(50, 2), (50, 14), (52, 4)}


def test_a_closure_agreeing_only_with_its_own_keyframes_other_closure_waits(monkeypatch: pytest.MonkeyPatch) -> None:
    """Keyframe 52's closure to 4 agrees with keyframe 50's waiting one and both are accepted; its closure to 14
    agrees only with that one of its own keyframe (0.2 m off it, 0.4 m off keyframe 50's): it waits."""
    cfg = SlamConfig()
    poses = np.array([[0.1 * k, 0.0, 0.0] for k in range(60)])
    drift = {(50, 2): 0.5, (52, 4): 0.7, (52, 14): 0.9}  # [m] to the left
    found = {(i, j): LoopCandidate(i, j, between(poses[j], poses[i] - [0.0, y, 0.0]), 0.9, 0.9)
             for (i, j), y in drift.items()}
    monkeypatch.setattr(loop_closure, "candidates", lambda p, t, k, c: [j for i, j in found if i == k])
    monkeypatch.setattr(loop_closure, "match_candidate", lambda p, cl, k, j, c, m: found[(k, j)])
    searcher = loop_closure.LoopSearcher(cfg, [])
    travel = np.arange(60.0)
    assert searcher.search(50, poses, travel).accepted == []
    assert {(c.i, c.j) for c in searcher.search(52, poses, travel).accepted} == {(50, 2), (52, 4)}
    assert [(c.i, c.j) for c in searcher.pending] == [(52, 14)]


def test_the_motion_filter_matches_only_scans_that_moved_enough(drive) -> None:
    truth, odom, scans = drive
    cfg = SlamConfig(loop_closure=False, motion_filter_distance=0.5, motion_filter_angle=0.5)
    slam = GraphSlam(cfg)
    placed = [slam.update(o, s) for o, s in zip(odom, scans, strict=True)]
    assert slam.stats.filtered > len(scans) // 2
    traj, last = slam.trajectory(), 0
    for k in range(1, len(scans)):
        moved = between(odom[last], odom[k])
        step_ok = np.allclose(between(traj[k - 1], traj[k]), between(odom[k - 1], odom[k]), atol=1e-9)
        if math.hypot(moved[0], moved[1]) < 0.5 and abs(moved[2]) < 0.5:
            assert step_ok, k  # placed by odometry from the previous scan, not matched
        else:
            last = k
    assert np.allclose(traj, np.array(placed), atol=1e-9)  # without loop closure nothing moves them later
    every = GraphSlam(SlamConfig(loop_closure=False))
    for o, s in zip(odom, scans, strict=True):
        every.update(o, s)
    assert every.stats.filtered == 0 and every.stats.matched > slam.stats.matched
    assert _final_error(traj, truth) < _final_error(odom, truth) / 2  # the matched scans still correct the drift


def test_keyframe_edges_shaped_by_the_match_are_weak_along_the_corridor(drive) -> None:
    truth, odom, scans = drive
    sigmas = {}
    for mode in ("isotropic", "match"):
        slam = GraphSlam(SlamConfig(loop_closure=False, odom_information=mode))
        for o, s in zip(odom[:40], scans[:40], strict=True):  # along the corridor (x), heading 0
            slam.update(o, s)
        sigmas[mode] = np.array([np.sqrt(np.diag(np.linalg.inv(e.sqrt_info.T @ e.sqrt_info))) for e in slam.graph.edges])
    assert np.allclose(sigmas["isotropic"], [0.05, 0.05, 0.02])
    along, across = sigmas["match"][:, 0], sigmas["match"][:, 1]
    assert np.allclose(across, 0.05, atol=1e-3)  # the walls fix the pose across the corridor: odom_sigma_xy
    assert np.median(along) > 1.5 * 0.05  # the corridor's axis is left to the odometry prior and the closures


def test_closures_that_agree_with_the_poses_wait_for_the_next_optimisation(drive) -> None:
    truth, odom, scans = drive
    runs = {}
    for every in (1, 10):
        slam = GraphSlam(SlamConfig(loop_min_travel=6.0, optimise_every=every))
        for o, s in zip(odom, scans, strict=True):
            slam.update(o, s)
        slam.optimise()
        runs[every] = (slam.stats.optimisations, slam.graph.loop_edges, _final_error(slam.trajectory(), truth))
    assert runs[10][1] >= 2 and runs[10][0] < runs[1][0], runs  # the same drive closes with fewer optimisations
    assert runs[10][2] < 0.05, runs
