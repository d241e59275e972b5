"""The mapping commands of the CLI: ``record`` a run and ``map build`` from an MCAP recording or a CARMEN log."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import MobikaError
from ..mapping.map_io import save_map
from .accuracy import FAR, against_reference, against_relations, rpe_line
from .config import SlamConfig
from .log_inputs import Inputs, add_log_options, carmen_inputs
from .progress import ProgressBar
from .trajectory_io import read_relations, tum_path, write_tum

if TYPE_CHECKING:  # the builder (scan matching, the pose graph: scipy.optimize, scipy.spatial) loads with `map build`
    from .builder import BuildResult


class BuildArgumentError(MobikaError):
    """Bad arguments to ``map build``."""


def add_record_parser(sub: argparse._SubParsersAction) -> None:
    rp = sub.add_parser("record", help="run the robot and record scans, odometry and virtual scans to MCAP")
    rp.add_argument("out", type=Path, help="the MCAP file to write (flushed every [mapping] flush_interval s, "
                    "finished when the server stops)")
    rp.add_argument("--overwrite", action="store_true", help="replace OUT if it exists (else exit 2)")


def add_build_parser(msub: argparse._SubParsersAction) -> None:
    mb = msub.add_parser("build", help="build a map (scan matching, loop closure, pose graph) from a recording")
    mb.add_argument("files", type=Path, nargs="+", help="RECORDING.mcap OUT.yaml, or OUT.yaml with --carmen LOG; "
                    "the trajectory is written beside OUT.yaml as OUT.tum")
    mb.add_argument("--carmen", type=Path, help="a CARMEN log (FLASER, RLASER or ROBOTLASER1/2 lines), mapped on "
                    "its own odometry")
    mb.add_argument("--bag", type=Path, help="a ROS 1 .bag or a ROS 2 bag folder (sqlite3 or MCAP): its "
                    "sensor_msgs/LaserScan on nav_msgs/Odometry or /tf")
    mb.add_argument("--scan-topic", help="--bag: the LaserScan topic (default: the bag's only one)")
    mb.add_argument("--odom-topic", help="--bag: the nav_msgs/Odometry topic, or /tf (default: the bag's only "
                    "Odometry topic, else /tf)")
    mb.add_argument("--odom-frame", default="odom", help="--bag with /tf: the odometry frame (default odom)")
    mb.add_argument("--base-frame", default="base_link", help="--bag with /tf: the robot's frame (default base_link)")
    add_log_options(mb)
    mb.add_argument("--no-loop-closure", action="store_true", help="the front end alone (no loop closure)")
    mb.add_argument("--json", action="store_true", help="also print a JSON summary as the last line")


def add_eval_parser(esub: argparse._SubParsersAction) -> None:
    es = esub.add_parser("slam", help="graph SLAM and its front end alone on a CARMEN log: RPE (Kümmerle et al. "
                         "2009) on the benchmark's relations or against a reference, scale error, time, memory")
    es.add_argument("carmen", type=Path, help="the CARMEN log to map")
    add_log_options(es)
    es.add_argument("--out", type=Path, default=Path("slam-eval"), help="folder for the maps (YAML, PGM, PNG) and "
                    "trajectories (TUM); default ./slam-eval")
    es.add_argument("--graph-only", action="store_true", help="skip the build without loop closure")
    es.add_argument("--json", action="store_true", help="also print a JSON summary as the last line")


def record_config(cfg, out: Path, overwrite: bool = False):
    """The config with the mapping service recording the whole run to ``out`` (refused if it exists, unless
    ``overwrite``: it may be a recording a crash interrupted, that ``map build`` can still use)."""
    if cfg.mapping is None:
        raise BuildArgumentError("record: the config has no [mapping] section")
    if out.exists() and not overwrite:
        raise BuildArgumentError(f"record: {out} exists: give another file or --overwrite")
    update = {"record_to": str(out.resolve()), "record_overwrite": overwrite}
    return cfg.model_copy(update={"mapping": cfg.mapping.model_copy(update=update)})


def build(args: argparse.Namespace) -> int:
    """Run ``map build``; prints the figures, and the RPE when there is a reference or relations."""
    from .builder import build_map

    cfg = SlamConfig(loop_closure=not args.no_loop_closure)
    inputs, out, recording = _inputs(args)
    for note in inputs.notes:
        print(note)
    bar = ProgressBar()
    try:
        result = build_map(inputs.odometry, inputs.scans, cfg, bar)
    finally:
        bar.close()
    save_map(result.grid, out)
    write_tum(tum_path(out), inputs.stamps, result.trajectory)
    summary = _summary(result, out) | {"trajectory": str(tum_path(out))}
    if recording is not None:
        summary["recording"] = recording
    if inputs.reference is not None:
        summary["accuracy"] = against_reference(result.trajectory, inputs.reference, np.random.default_rng(args.seed))
        summary["accuracy_odometry"] = against_reference(
            inputs.odometry, inputs.reference, np.random.default_rng(args.seed)
        )
    if inputs.relations is not None:
        summary["relations"] = against_relations(result.trajectory, inputs.stamps, inputs.relations)
        summary["relations_odometry"] = against_relations(inputs.odometry, inputs.stamps, inputs.relations)
    _print(summary)
    if args.json:
        print(json.dumps(summary))
    return 0


def _inputs(args: argparse.Namespace) -> tuple[Inputs, Path, dict | None]:
    if args.carmen is not None and args.bag is not None:
        raise BuildArgumentError("map build: give --carmen or --bag, not both")
    if args.bag is None and (args.scan_topic or args.odom_topic):
        raise BuildArgumentError("--scan-topic and --odom-topic are for bags (--bag)")
    if args.carmen is None and (args.reference is not None or args.synthetic_odometry or args.laser is not None):
        raise BuildArgumentError("--reference, --synthetic-odometry and --laser are for CARMEN logs (--carmen)")
    if args.carmen is not None:
        if len(args.files) != 1:
            raise BuildArgumentError("map build --carmen LOG OUT.yaml: give exactly one output")
        return carmen_inputs(args), args.files[0], None
    relations = None if args.relations is None else read_relations(args.relations)
    if args.bag is not None:
        if len(args.files) != 1:
            raise BuildArgumentError("map build --bag BAG OUT.yaml: give exactly one output")
        from .bag import BagTopics, read_bag

        topics = BagTopics(args.scan_topic, args.odom_topic, args.odom_frame, args.base_frame)
        bag = read_bag(args.bag, topics)
        return Inputs(bag.scans, bag.odometry, bag.stamps, None, relations, bag.notes), args.files[0], None
    if len(args.files) != 2:
        raise BuildArgumentError("map build RECORDING.mcap OUT.yaml: give a recording and an output")
    from .recording import read_recording

    rec = read_recording(args.files[0])
    stamps = np.array([s.stamp for s in rec.scans])
    return Inputs(rec.scans, rec.odometry, stamps, None, relations), args.files[1], rec.report.as_dict()


def _summary(result: BuildResult, out: Path) -> dict:
    st = result.stats
    g = result.grid
    return {
        "map": str(out), "scans": st.scans, "matched": st.matched, "keyframes": st.keyframes,
        "loop_candidates": st.loop_candidates, "loop_closures": result.loop_edges, "seconds": round(result.seconds, 2),
        "size": [g.width, g.height], "resolution": g.resolution,
    }


def _print(s: dict) -> None:
    r = s.get("recording")
    if r is not None and not r["complete"]:
        print(f"recovered an interrupted recording ({r['damage']}): used {r['messages']} messages over "
              f"{r['seconds']} s, {r['bytes_used']} of {r['bytes']} bytes; {r['bytes_ignored']} bytes ignored")
    elif r is not None:
        print(f"read {r['messages']} messages over {r['seconds']} s from {r['path']}")
    print(f"wrote {s['map']} ({s['size'][0]} x {s['size'][1]} cells at {s['resolution']} m)")
    print(f"scans {s['scans']} (matched {s['matched']}), keyframes {s['keyframes']}, "
          f"loop closures {s['loop_closures']} of {s['loop_candidates']} candidates, {s['seconds']} s")
    for key, label in (("accuracy", ""), ("accuracy_odometry", "odometry alone ")):
        if key in s:
            a = s[key]
            print(rpe_line(f"{label}relative pose error per step", a["rpe"]))
            print(rpe_line(f"{label}relative pose error, scans >= {FAR:g} m apart", a["rpe_far"]))
            print(f"{label}scale error {100 * a['scale_error']:+.2f} %")
    for key, label in (("relations", ""), ("relations_odometry", "odometry alone ")):
        if key in s:
            print(rpe_line(f"{label}relative pose error on the relations", s[key]) +
                  (f" ({s[key]['missing']} relations name no scan)" if s[key]["missing"] else ""))
    print(f"trajectory {s['trajectory']} (TUM: t x y z qx qy qz qw)")
