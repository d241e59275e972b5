"""`eval mapping` in small: a short scripted drive in the care home mapped and patrolled on, a piece of the Intel
lab log with and without loop closure (the CLI runs the whole route, the ten-goal patrol and the whole log)."""

from __future__ import annotations

import json
from pathlib import Path

from mobika_server.cli import main
from mobika_server.evaluation import mapping
from mobika_server.evaluation.report import table
from mobika_server.messages import Pose2D
from mobika_server.slam.config import SlamConfig

SMALL = mapping.Scenario(
    route=[(1.5, 5.3), (4.5, 5.3), (2.0, 5.3)],  # along the corridor and back: the way back closes the loop
    goals=[Pose2D(3.5, 5.3, 0.0)],
    dwell=0.5,
    intel_scans=20,
    slam=SlamConfig(loop_min_travel=2.0),
    overrides="[lidar]\nrate = 2.5\n",
)


def test_a_short_drive_maps_the_corridor_and_the_robot_navigates_on_the_map(tmp_path: Path) -> None:
    r = mapping.run(SMALL, tmp_path)
    c, i = r["care_home"], r["intel_lab"]
    assert c["waypoints_reached"] == "2/2" and c["drive_collisions"] == 0
    g, f = c["graph_slam"], c["front_end"]
    assert g["loop_closures"] >= 1 and f["loop_closures"] == 0
    for m in (g, f):  # the corridor walls beyond x = 5.5 m are seen only grazing from afar: few of them are found
        assert m["truth_found_pct"] >= 60.0 and m["built_true_pct"] >= 95.0, m
        assert m["free_true_pct"] >= 99.0 and m["wall_offset_mean_m"] <= 0.05, m
        assert m["ate_rms_m"] < c["odometry"]["ate_rms_m"], (m, c["odometry"])
        assert Path(m["png"]).read_bytes().startswith(b"\x89PNG")
    assert c["patrol"]["arrivals"] == 1 and c["patrol"]["collisions"] == 0
    assert (tmp_path / "care_home.mcap").stat().st_size > 0
    assert json.loads((tmp_path / "care_home.json").read_text())["patrol"]["arrivals"] == 1
    assert i["scans"] == 20
    for name in ("graph_slam", "front_end"):
        assert i[name]["rpe"]["trans_mean_m"] < i["odometry"]["rpe"]["trans_mean_m"]
        assert Path(i[name]["png"]).read_bytes().startswith(b"\x89PNG")
    text = table(mapping.rows(r))
    assert "truth found" in text and "Intel lab, graph SLAM: RPE consecutive" in text


def test_bad_arguments_are_refused(tmp_path: Path, capsys) -> None:
    assert main(["eval", "mapping", "--intel-scans", "3", "--out", str(tmp_path)]) == 2
    assert "--intel-scans" in capsys.readouterr().err
    assert main(["eval", "mapping", "--intel-log", str(tmp_path / "none.log"), "--out", str(tmp_path)]) == 2
    assert "no such file" in capsys.readouterr().err
