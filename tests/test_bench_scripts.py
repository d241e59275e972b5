"""The bench scripts still run against today's code: each at a tiny size, its figures printed beside its peer's."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "bench"
NUMBER = r"[0-9]+(?:\.[0-9]+)?"


def run(script: str, *args: str) -> str:
    out = subprocess.run([sys.executable, str(BENCH / script), *args], capture_output=True, text=True, timeout=120,
                         check=False)
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout


def test_store_bench_times_every_list_query_on_its_index_beside_the_store_without_them() -> None:
    out = run("store_bench.py", "--residents", "2", "--per-day", "1", "--alerts-per-day", "2", "--runs", "2")
    figures = re.findall(rf"^(.+): ours p50 {NUMBER} ms p95 {NUMBER} ms; peer p50 {NUMBER} ms p95 {NUMBER} ms "
                         rf"\({NUMBER}x\)$", out, re.M)
    assert len(figures) == 11, out
    plans = re.findall(r"^    plan: (.+)$", out, re.M)
    assert len(plans) == 11 and not any(re.search(r"\bSCAN\b", p) for p in plans), plans


def test_scheduler_bench_prints_the_tick_ratio_against_the_previous_scheduler() -> None:
    out = run("scheduler_bench.py", "--reminders", "50", "--hours", "1")
    assert re.search(rf"ratio peer/ours per tick: mean {NUMBER}x, p99 {NUMBER}x", out), out


def test_costmap_bench_gives_the_peers_cells_and_ranges() -> None:
    out = run("costmap_bench.py", "--updates", "2", "--frames", "2")
    assert re.search(r"master cells differing from the peer's, summed over 2 updates: 0$", out, re.M), out
    assert re.search(r"virtual scan \(peer: per-point Python loop\), same ranges: True", out), out
    assert re.search(r"whole-map inflation, [0-9]+ lethal \(peer: kernel stamps\), same: True", out), out


def test_scan_match_bench_compares_the_correction_with_scipy_and_a_brute_force_search() -> None:
    out = run("scan_match_bench.py", "--scans", "2", "--repeats", "2")
    for name in ("ekf.correct", "scipy least_squares", "brute-force correlative"):
        m = re.search(rf"{name}: median +{NUMBER} ms +p95 +{NUMBER} ms +RMS error +({NUMBER}) cm +ratio +{NUMBER}x", out)
        assert m is not None, out
        assert float(m.group(1)) < 5.0, f"{name}: the bench's matches are off by {m.group(1)} cm"


def test_detector_bench_times_the_camera_model_beside_the_omniscient_one() -> None:
    out = run("detector_bench.py", "--batches", "2")
    for scene in ("care home start", "group room, facing the sofa"):
        assert re.search(rf"^{re.escape(scene)}.* +persons +[0-9]+ \(reported +[0-9]+\), cameras [0-9]+: camera model +"
                         rf"{NUMBER} ms \| omniscient +{NUMBER} ms", out, re.M), out


def test_grid_transforms_bench_gives_scipys_answers_beside_its_times() -> None:
    from mobika_server import grid_transforms

    if grid_transforms.compiled is None:
        pytest.skip("the _grid_transforms extension is not built (tests/test_grid_transforms.py fails in CI then)")
    out = run("grid_transforms_bench.py", "--repeats", "1", "--imports", "1")
    figures = re.findall(rf"^(.+?) +ours +{NUMBER} ms +scipy +{NUMBER} ms +\( *{NUMBER}x\)(?:  same: (\w+))?$", out,
                         re.M)
    assert len(figures) == 8 and [same for _, same in figures] == ["True"] * 7 + [""], out
