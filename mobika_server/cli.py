"""Command line: run the robot (simulation by default), check a config, inspect or generate maps."""

from __future__ import annotations

import argparse
import gc
import json
import logging
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from .config import DEFAULT_CONFIG, Config, load_config
from .errors import ConfigError, MobikaError
from .evaluation.cameras import DETECTORS
from .logthrottle import install as install_logging
from .slam import commands as slam_commands
from . import staff_commands
from .apps import commands as app_commands

if TYPE_CHECKING:
    from .evaluation.home import Home


class InvalidArgument(MobikaError):
    """A command-line argument out of range."""

EXIT_USAGE = 2
SERVING = (None, "run", "record")  # the commands that run the robot and serve
WORLD_HELP = ("any world file (its map beside it as WORLD.yaml) with a residents file: its residents, rooms, "
              "routines, reminders and fall spots; default: the care home")
RESIDENTS_HELP = "with --world: the residents file (default: WORLD.residents.toml beside the world)"
DETECTOR_HELP = ("the simulated person detector: camera (what the robot's camera and, in the care home, the rooms' "
                 "cameras see; the default) or omniscient (every person anywhere, as before issue 24)")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mobika-server", description="The MobiKa care robot server.")
    p.add_argument("--config", type=Path, default=DEFAULT_CONFIG, help="TOML config (default: the simulation)")
    p.add_argument("--host", help="listen address (overrides [server] host)")
    p.add_argument("--port", type=int, help="listen port (overrides [server] port)")
    p.add_argument("--log-level", default="info", choices=["debug", "info", "warning", "error"])
    p.add_argument(
        "--init-store", action="store_true", help="make an empty store where the store file is empty (0 bytes), has "
        "none of the store's tables, or is missing although its backups are there (else exit 2)"
    )
    sub = p.add_subparsers(dest="cmd")
    sub.add_parser("run", help="run the robot (the default)")
    staff_commands.add_parser(sub)
    app_commands.add_parser(sub)
    cc = sub.add_parser("check-config", help="validate a config file and exit (status 2 if invalid)")
    cc.add_argument("file", type=Path)
    mp = sub.add_parser("map", help="map tools")
    msub = mp.add_subparsers(dest="map_cmd", required=True)
    mi = msub.add_parser("info", help="size, resolution, origin and free/occupied/unknown fractions")
    mi.add_argument("file", type=Path)
    mi.add_argument("--json", action="store_true")
    mg = msub.add_parser("generate", help="write the map a lidar would make of a simulated world")
    mg.add_argument("world", type=Path)
    mg.add_argument("out", type=Path, help="output YAML (the PGM is written beside it)")
    slam_commands.add_build_parser(msub)
    slam_commands.add_record_parser(sub)
    wp = sub.add_parser("world", help="simulated world tools")
    wsub = wp.add_subparsers(dest="world_cmd", required=True)
    wf = wsub.add_parser("from-map", help="a simulated world from a ROS map: every occupied cell becomes a wall")
    wf.add_argument("map", type=Path, help="map_server YAML (+ image)")
    wf.add_argument("out", type=Path, help="world TOML to write (the map is copied beside it as OUT.yaml)")
    ev = sub.add_parser("eval", help="reproducible evaluations in lockstep simulation")
    esub = ev.add_subparsers(dest="eval_cmd", required=True)
    en = esub.add_parser("navigation", help="patrol, table route (depth on/off), person in corridor, kidnap(s), lying person, loaded loop")
    en.add_argument("--world", type=Path, help="any world file (its map beside it as WORLD.yaml): seeded far goals "
                    "among the cells reachable from its start and seeded kidnaps; default: the care home's fixed suite")
    en.add_argument("--goals", type=int, default=8, help="with --world: far goals (the last back at the start)")
    en.add_argument("--kidnaps", type=int, default=3, help="with --world: seeded kidnaps")
    en.add_argument("--seed", type=int, default=1)
    en.add_argument("--detector", choices=DETECTORS, default="camera", help=DETECTOR_HELP + "; with --world")
    en.add_argument("--json", action="store_true", help="also print a JSON summary as the last line")
    ea = esub.add_parser(
        "approach", help="the paper's lab evaluation (10 rounds approaching 5 seated persons), or any world: every "
        "person with every mode fitting their posture, then rounds of visits from person to person"
    )
    ea.add_argument("--world", type=Path, help="any world file (its map beside it as WORLD.yaml); default: the lab")
    ea.add_argument("--rounds", type=int, default=10, help="rounds of the person-to-person sequence")
    ea.add_argument("--path-metric", choices=("octile", "steps"), help="override [approach] path_metric")
    ea.add_argument(
        "--extra-config", type=Path, help="a TOML file of more settings for the evaluated robot (any section but "
        "[server], [auth], [sim] top-level, [map] and [sim.detector], which the evaluation sets)"
    )
    ea.add_argument("--seed", type=int, default=1)
    ea.add_argument("--detector", choices=DETECTORS, default="camera", help=DETECTOR_HELP)
    ea.add_argument("--json", action="store_true", help="also print a JSON summary as the last line")
    ec = esub.add_parser("care", help="a compressed day in the care home: 3 residents, 21 reminders, a restart")
    ec.add_argument("--short", action="store_true", help="the tests' 7-minute day around the restart")
    ec.add_argument("--seed", type=int, default=1)
    ec.add_argument("--detector", choices=DETECTORS, default="camera", help=DETECTOR_HELP)
    ec.add_argument("--world", type=Path, help=WORLD_HELP)
    ec.add_argument("--residents", type=Path, help=RESIDENTS_HELP)
    ec.add_argument("--json", action="store_true", help="also print a JSON summary as the last line")
    eu = esub.add_parser("autonomy", help="a day on its own: day plan, reminders, two falls, ten dockings from 40 %% "
                         "charge (lockstep)")
    eu.add_argument("--short", action="store_true", help="the 75-minute version (the tests' and the quick run's)")
    eu.add_argument("--hours", type=float, default=None, help="simulate only this many hours of the full day")
    eu.add_argument("--seed", type=int, default=1)
    eu.add_argument("--json", action="store_true", help="also print a JSON summary as the last line")
    ee = esub.add_parser("emergency", help="seeded falls of simulated residents in every room (robot idle, "
                         "delivering a reminder, at the far end) and sensor false alarms")
    ee.add_argument("--falls", type=int, default=20, help="falls (rooms and conditions cycle)")
    ee.add_argument("--false-alarms", type=int, default=3, help="sensor reports with nobody there")
    ee.add_argument("--seed", type=int, default=1)
    ee.add_argument("--detector", choices=DETECTORS, default="camera", help=DETECTOR_HELP)
    ee.add_argument("--world", type=Path, help=WORLD_HELP)
    ee.add_argument("--residents", type=Path, help=RESIDENTS_HELP)
    ee.add_argument("--rounds", metavar="RRULE", help="planned rounds through the residents' rooms, e.g. FREQ=HOURLY "
                    "(the first 5 minutes after the start): a fall that no camera sees is then found by the next round")
    ee.add_argument("--json", action="store_true", help="also print a JSON summary as the last line")
    es = esub.add_parser("services", help="guides with simulated followers of different speeds, transports to "
                         "residents, a drinks round and guides preempted by an emergency, in the care home and the "
                         "flat")
    es.add_argument("--guides", type=int, default=20, help="guides per world (follower profiles cycle)")
    es.add_argument("--transports", type=int, default=10, help="transports per world (recipients cycle)")
    es.add_argument("--preempted", type=int, default=3, help="guides preempted by an emergency per world")
    es.add_argument("--world", action="append", choices=("care_home", "flat"), help="only these worlds (repeatable)")
    es.add_argument("--seed", type=int, default=1)
    es.add_argument("--json", action="store_true", help="also print a JSON summary as the last line")
    em = esub.add_parser(
        "mapping", help="map the care home from a scripted drive on 1 %% biased odometry and patrol on the built map; "
        "map the Intel lab log with and without loop closure"
    )
    em.add_argument("--out", type=Path, default=Path("mapping-eval"), help="folder for the recording and the maps "
                    "(YAML, PGM, PNG); default ./mapping-eval")
    em.add_argument("--intel-log", type=Path, help="the CARMEN log (default: tests/data/datasets/intel-corrected.log.gz)")
    em.add_argument("--intel-scans", type=int, help="only the first N scans of the log (default: all)")
    em.add_argument("--seed", type=int, default=1)
    em.add_argument("--json", action="store_true", help="also print a JSON summary as the last line")
    slam_commands.add_eval_parser(esub)
    return p


def _eval_mapping(args: argparse.Namespace) -> int:
    from .evaluation import mapping
    from .evaluation.report import print_report

    if args.intel_scans is not None and args.intel_scans < 10:
        raise InvalidArgument("--intel-scans must be at least 10")
    if args.intel_log is not None and not args.intel_log.is_file():
        raise InvalidArgument(f"--intel-log {args.intel_log}: no such file")
    log = {} if args.intel_log is None else {"intel_log": args.intel_log}
    sc = mapping.Scenario(seed=args.seed, intel_scans=args.intel_scans, **log)
    result = mapping.run(sc, args.out)
    print_report(f"mapping evaluation (seed {args.seed})", mapping.rows(result), result, args.json)
    return 0


def _eval(args: argparse.Namespace) -> int:
    from .evaluation.report import navigation_rows, print_report

    logging.getLogger("mobika_server").setLevel(logging.WARNING)
    if args.eval_cmd == "mapping":
        return _eval_mapping(args)
    if args.eval_cmd == "slam":
        from .evaluation import slam_log

        result = slam_log.run(args)
        print_report(f"SLAM evaluation of {args.carmen}", slam_log.rows(result), result, args.json)
        return 0
    if args.eval_cmd == "care":
        from dataclasses import replace

        from .evaluation import care

        home = _home(args)
        if home is not None:
            scenario = care.for_home(home, args.seed, args.detector)
        else:
            scenario = replace(care.SHORT if args.short else care.Scenario(), seed=args.seed, detector=args.detector)
        result = care.run(scenario)
        where = "" if home is None else f" in {home.name}"
        title = f"care evaluation{where} (seed {args.seed}, detector {args.detector})"
        print_report(title, care.rows(result), result, args.json)
        return 0
    if args.eval_cmd == "autonomy":
        from dataclasses import replace

        from .evaluation import autonomy

        scenario = replace(autonomy.SHORT if args.short else autonomy.Scenario(), seed=args.seed)
        if args.hours is not None:
            scenario = replace(scenario, hours=args.hours)
        result = autonomy.run(scenario)
        print_report(f"autonomy evaluation (seed {args.seed})", autonomy.rows(result), result, args.json)
        return 0
    if args.eval_cmd == "services":
        from .evaluation import services

        scenario = services.Scenario(
            tuple(args.world or services.Scenario.sites), args.guides, args.transports, args.preempted, args.seed)
        result = services.run(scenario)
        print_report(f"services evaluation (seed {args.seed})", services.rows(result), result, args.json)
        return 0
    if args.eval_cmd == "emergency":
        from .evaluation import emergency

        home = _home(args)
        sc = emergency.Scenario(args.falls, args.false_alarms, args.seed, detector=args.detector, home=home,
                                rounds=args.rounds)
        if home is not None and not emergency.layout(home).spots:
            raise InvalidArgument(f"--residents of {args.world}: no fall spot in a resident's room")
        result = emergency.run(sc)
        where = "" if home is None else f" in {home.name}"
        title = f"emergency evaluation{where} (seed {args.seed}, detector {args.detector})"
        print_report(title, emergency.rows(result), result, args.json)
        return 0
    if args.eval_cmd == "approach":
        from .evaluation import approach

        if args.rounds < 1:
            raise InvalidArgument("--rounds must be at least 1")
        extra = ""
        if args.extra_config is not None:
            try:
                extra = args.extra_config.read_text(encoding="utf-8")
            except OSError as err:
                raise InvalidArgument(f"--extra-config {args.extra_config}: {err.strerror or err}") from err
        result = approach.run(args.world, args.rounds, args.seed, path_metric=args.path_metric, extra=extra,
                              detector=args.detector)
        title = (
            f"approach evaluation in {result['summary']['world']} ({args.rounds} rounds, seed {args.seed}, "
            f"path metric {result['summary']['path_metric']}, detector {args.detector})"
        )
        print_report(title, approach.rows(result), result, args.json)
        return 0
    if args.world is not None:
        from .evaluation import navigation_world

        if not 1 <= args.goals <= 100 or not 0 <= args.kidnaps <= 100:
            raise InvalidArgument(f"--goals {args.goals} must be 1..100 and --kidnaps {args.kidnaps} 0..100")
        try:
            result = navigation_world.run_world(args.world, args.seed, args.goals, args.kidnaps, args.detector)
        except ValueError as err:
            raise InvalidArgument(f"--world {args.world}: {err}") from err
        title = f"navigation evaluation in {result['world']} (seed {args.seed}, detector {args.detector})"
        print_report(title, navigation_world.rows(result), result, args.json)
        return 0
    from .evaluation.navigation import run_all

    result = run_all(None, args.seed)
    print_report(f"navigation evaluation (seed {args.seed})", navigation_rows(result), result, args.json)
    return 0


def _preflight(cfg: Config, backends: bool, init_store: bool = False) -> None:
    """Load what the config points at (map, world) and, before a run, check the backends and the store."""
    from .hardware.factory import check_supported
    from .mapping.map_io import load_map

    if backends:
        check_supported(cfg)
        _check_data(cfg, init_store)
    load_map(cfg.resolve(cfg.map.file))
    if cfg.sim is not None:
        from .sim.world import load_world

        load_world(cfg.resolve(cfg.sim.world))


def _check_data(cfg: Config, init_store: bool) -> None:
    """Before serving: the data folder, the token file and the store open (each failure is one line, exit 2);
    ``init_store`` lets an empty or table-less store file, or a lost one, start as an empty store."""
    from .auth import load_tokens
    from .store.db import Store
    from .store.files import private_dir

    data = cfg.data_dir()
    try:
        private_dir(data)
    except OSError as err:
        raise ConfigError(f"{data}: cannot create or use the data folder ({err.strerror or err})") from err
    load_tokens(data / cfg.auth.token_file, cfg.auth.generate, os.environ, cfg.auth.ws_ticket_ttl)
    Store.check(data / cfg.store.path, init_store)


def _check_config(path: Path) -> int:
    cfg = load_config(path)
    _preflight(cfg, backends=False)
    print(f"{path}: ok ({'simulation' if cfg.simulated else 'hardware'})")
    if cfg.sim is not None:
        warning = _world_map_warning(cfg)
        if warning:
            print(f"warning: {warning}", file=sys.stderr)
    return 0


WORLD_MAP_AGREEMENT = 0.9  # share of structure on both sides below which check-config warns


def _home(args: argparse.Namespace) -> Home | None:
    """The world and its residents of eval care / eval emergency --world (None: the care home)."""
    if args.world is None:
        if args.residents is not None:
            raise InvalidArgument("--residents needs --world")
        return None
    from .evaluation.home import load_home

    if not args.world.is_file():
        raise InvalidArgument(f"--world {args.world}: no such file")
    return load_home(args.world, args.residents)


def _world_map_warning(cfg: Config) -> str | None:
    """A sentence when the simulated world and the map disagree (the simulated robot would be lost)."""
    from .mapping.map_io import load_map
    from .sim.mapgen import world_map_agreement
    from .sim.world import load_world

    world_path, map_path = cfg.resolve(cfg.sim.world), cfg.resolve(cfg.map.file)
    on_map, in_world = world_map_agreement(load_world(world_path), load_map(map_path))
    if min(on_map, in_world) >= WORLD_MAP_AGREEMENT:
        return None
    return (
        f"the simulated world {world_path} and the map {map_path} disagree: {on_map * 100:.0f} % of the world's "
        f"walls lie on the map's and {in_world * 100:.0f} % of the map's walls are in the world "
        f"({WORLD_MAP_AGREEMENT * 100:.0f} % expected); the simulated robot will not find itself on this map "
        "(make the map with `mobika-server map generate` or the world with `mobika-server world from-map`)"
    )


def _map_info(path: Path, as_json: bool) -> int:
    from .mapping.map_io import load_map, map_info

    info = map_info(load_map(path))
    if as_json:
        print(json.dumps(info))
        return 0
    fr = info["fractions"] if "fractions" in info else info
    print(f"map:        {path}")
    print(f"size:       {info['width']} x {info['height']} cells")
    print(f"resolution: {info['resolution']} m/cell")
    ox, oy, oyaw = info["origin"]
    print(f"origin:     x={ox} m, y={oy} m, yaw={oyaw} rad")
    print(f"free:       {fr['free'] * 100:.1f} %")
    print(f"occupied:   {fr['occupied'] * 100:.1f} %")
    print(f"unknown:    {fr['unknown'] * 100:.1f} %")
    return 0


def _map_generate(world: Path, out: Path) -> int:
    from .sim.mapgen import generate_map
    from .sim.world import load_world

    generate_map(load_world(world), out)
    print(f"wrote {out} and its image")
    return 0


def _run(cfg: Config, host: str, port: int, log_level: str) -> int:
    # No garbage collection until serving (api.server.serve turns it on after gc.freeze): the start-up makes few
    # reference cycles, and its collections, each scanning the growing start-up heap, cost 0.2 s of CPU.
    gc.disable()
    try:
        from .api.server import serve

        return serve(cfg, host, port, log_level, os.environ)
    finally:
        gc.enable()


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.cmd not in SERVING:
        gc.enable()  # off while ``python -m mobika_server`` imported; a serving run keeps it off until serving
    install_logging(args.log_level)
    try:
        if args.cmd == "check-config":
            return _check_config(args.file)
        if args.cmd == "eval":
            return _eval(args)
        if args.cmd == "world":
            from .sim.mapgen import world_from_map

            print(f"wrote {world_from_map(args.map, args.out)} (its map beside it)")
            return 0
        if args.cmd == "map":
            if args.map_cmd == "info":
                return _map_info(args.file, args.json)
            if args.map_cmd == "build":
                return slam_commands.build(args)
            return _map_generate(args.world, args.out)
        cfg = load_config(args.config)
        if args.cmd == "user":
            return staff_commands.run(args, cfg)
        if args.cmd == "app":
            return app_commands.run(args, cfg)
        host = args.host or cfg.server.host
        port = args.port if args.port is not None else cfg.server.port
        if args.cmd == "record":
            cfg = slam_commands.record_config(cfg, args.out, args.overwrite)
        _preflight(cfg, backends=True, init_store=args.init_store)
        return _run(cfg, host, port, args.log_level)
    except MobikaError as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 0


if __name__ == "__main__":
    sys.exit(main())
