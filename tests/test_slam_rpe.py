"""The accuracy measures: far pairs sampled without bias, the scale error, keyframe edges along and across the
heading, relations files matched by time, the TUM trajectory, and ``eval slam`` on a log excerpt with a relations
file."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import numpy as np
import pytest

from mobika_server.cli import main
from mobika_server.slam.carmen import read_carmen
from mobika_server.slam.rpe import distant_pairs, edge_components, far_pairs, scale_error
from mobika_server.slam.se2 import between, compose
from mobika_server.slam.trajectory_io import RelationsError, match_stamps, read_relations, relation_errors, write_tum

LOG = Path(__file__).parent / "data" / "datasets" / "intel-corrected.log.gz"


def test_far_pairs_are_uniform_over_the_pairs_far_enough_apart() -> None:
    n, gap = 910, 100
    p = far_pairs(n, np.random.default_rng(1), count=4000, gap=gap)
    assert len(p) == 4000 and np.all(p[:, 1] - p[:, 0] >= gap)
    # of all pairs ≥ 100 apart, those ending at the last scan are 810 of 327 645 (0.25 %); it was 49 %
    assert np.mean(p[:, 1] == n - 1) < 0.01
    i = np.arange(n - gap)
    expected_i = float(np.sum(i * (n - gap - i)) / np.sum(n - gap - i))  # mean first index over all such pairs
    assert abs(p[:, 0].mean() - expected_i) < 10


def test_distant_pairs_lie_far_apart_in_the_reference_and_the_scale_error_has_its_sign() -> None:
    rng = np.random.default_rng(0)
    ref = np.column_stack((rng.uniform(0, 30, 300), rng.uniform(0, 30, 300), rng.uniform(-3, 3, 300)))
    p = distant_pairs(ref, np.random.default_rng(2), count=500, distance=10.0)
    assert len(p) == 500 and np.all(np.hypot(*(ref[p[:, 1], :2] - ref[p[:, 0], :2]).T) >= 10.0)
    moved = compose(np.array([3.0, -2.0, 0.7]), ref * np.array([0.9, 0.9, 1.0]))  # 10 % too small, moved, turned
    assert scale_error(moved, ref) == pytest.approx(-0.1)
    assert scale_error(ref, ref) == pytest.approx(0.0, abs=1e-12)


def test_edge_components_split_each_motion_along_and_across_the_heading() -> None:
    """A drive north then west; the estimate's steps are 1 % short and its heading 0.01 rad off to the right (so
    its motion turns up 0.01 rad to the left of its own heading)."""
    ref = np.array([[0.0, 0.0, np.pi / 2], [0.0, 0.2, np.pi / 2], [0.0, 0.4, np.pi], [-0.2, 0.4, np.pi]])
    est = ref.copy()
    est[:, :2] *= 0.99
    est[:, 2] -= 0.01
    along, across, turn = edge_components(est, ref, np.array([0, 1, 3]))
    assert along[1] == pytest.approx([0.2, 0.2]) and across[1] == pytest.approx([0.0, 0.2])
    assert along[0, 0] == pytest.approx(0.198 * np.cos(0.01)) and across[0, 0] == pytest.approx(0.198 * np.sin(0.01))
    assert turn == pytest.approx([0.0, np.pi / 2])


def test_relations_are_matched_to_scans_by_time(tmp_path: Path) -> None:
    log = read_carmen(LOG)
    ref, t = log.poses[:50], log.stamps[:50]
    lines = []
    for i, j in ((0, 10), (5, 30), (31, 49)):
        d = between(ref[i], ref[j])
        lines.append(f"{t[i]:.6f} {t[j]:.6f} {d[0]:.6f} {d[1]:.6f} 0.000000 0.000000 0.000000 {d[2]:.6f}")
    lines.append(f"{t[0]:.6f} 99.0 1 0 0 0 0 0")  # names a time no scan has
    rel_file = tmp_path / "intel.relations"
    rel_file.write_text("\n".join(lines) + "\n")
    rel = read_relations(rel_file)
    trans, rot, missing = relation_errors(ref, t, rel)
    assert missing == 1 and len(trans) == 3 and trans.max() < 1e-5 and rot.max() < 1e-5
    off = ref.copy()
    off[30:, 0] += 0.2  # every scan from 30 on 0.2 m off in x
    trans, _, _ = relation_errors(off, t, rel)
    assert trans[0] < 1e-5 and trans[1] > 0.1 and trans[2] < 1e-5
    assert match_stamps(t, np.array([t[3] + 0.0005, t[3] + 0.01])).tolist() == [3, -1]
    bad = tmp_path / "bad.relations"
    bad.write_text("1.0 2.0 0.5 0\n")
    with pytest.raises(RelationsError, match=r"bad.relations:1: a relation is 8 numbers"):
        read_relations(bad)


def test_the_trajectory_is_written_in_tum_format(tmp_path: Path) -> None:
    f = tmp_path / "t.tum"
    write_tum(f, np.array([1.5, 2.5]), np.array([[1.0, 2.0, 0.0], [3.0, 4.0, np.pi / 2]]))
    rows = [ln.split() for ln in f.read_text().splitlines()[1:]]
    assert rows[1][:3] == ["2.500000", "3.000000", "4.000000"]
    assert float(rows[1][6]) == pytest.approx(np.sqrt(0.5)) and float(rows[1][7]) == pytest.approx(np.sqrt(0.5))
    assert f.stat().st_mode & 0o777 == 0o600


def test_eval_slam_measures_the_build_on_the_relations_and_the_reference(tmp_path: Path, capsys) -> None:
    short = tmp_path / "intel-short.log"
    with gzip.open(LOG, "rt") as src:
        short.write_text("".join(line for _, line in zip(range(700), src)))
    log = read_carmen(short)
    ref, t = log.poses, log.stamps
    rel = tmp_path / "short.relations"
    rel.write_text("".join(
        f"{t[i]:.6f} {t[i + 1]:.6f} {d[0]:.6f} {d[1]:.6f} 0 0 0 {d[2]:.6f}\n"
        for i, d in enumerate(between(ref[:-1], ref[1:]))
    ))
    argv = ["eval", "slam", str(short), "--synthetic-odometry", "--relations", str(rel), "--out", str(tmp_path / "o"),
            "--graph-only", "--json"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    result = json.loads(out.strip().splitlines()[-1])
    g, o = result["graph_slam"], result["odometry"]
    assert "graph_slam: RPE on the relations" in out and "front_end" not in result
    assert g["relations"]["pairs"] == len(ref) - 1 and g["relations"]["missing"] == 0
    assert g["relations"]["trans_mean_m"] == pytest.approx(g["rpe"]["trans_mean_m"], abs=1e-3)  # the same pairs
    assert g["relations"]["rot_mean_deg"] < o["relations"]["rot_mean_deg"]
    assert g["peak_rss_mb"] > 0 and Path(g["png"]).is_file() and Path(g["map"]).with_suffix(".tum").is_file()
    assert main(["eval", "slam", str(short), "--out", str(tmp_path / "o")]) == 2
    assert "nothing to measure against" in capsys.readouterr().err
