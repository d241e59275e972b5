"""Command line: run the robot (simulation by default), check a config, inspect or generate maps."""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import logging
import sys
from collections.abc import Iterator
from pathlib import Path

from .config import DEFAULT_CONFIG, Config, load_config
from .errors import MobikaError


class InvalidArgument(MobikaError):
    """A command-line argument out of range."""

EXIT_USAGE = 2


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mobika-server", description="The MobiKa care robot server.")
    p.add_argument("--config", type=Path, default=DEFAULT_CONFIG, help="TOML config (default: the simulation)")
    p.add_argument("--host", help="listen address (overrides [server] host)")
    p.add_argument("--port", type=int, help="listen port (overrides [server] port)")
    p.add_argument("--log-level", default="info", choices=["debug", "info", "warning", "error"])
    sub = p.add_subparsers(dest="cmd")
    sub.add_parser("run", help="run the robot (the default)")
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
    ev = sub.add_parser("eval", help="reproducible evaluations in lockstep simulation")
    esub = ev.add_subparsers(dest="eval_cmd", required=True)
    en = esub.add_parser("navigation", help="patrol, table route (depth on/off), person in corridor, kidnap")
    en.add_argument("--world", type=Path, help="world file (its map beside it as WORLD.yaml); default: care home")
    en.add_argument("--seed", type=int, default=1)
    en.add_argument("--json", action="store_true", help="also print a JSON summary as the last line")
    ea = esub.add_parser("approach", help="the paper's lab evaluation: 10 rounds approaching 5 seated persons")
    ea.add_argument("--world", type=Path, help="world file (its map beside it as WORLD.yaml); default: the lab")
    ea.add_argument("--rounds", type=int, default=10)
    ea.add_argument("--seed", type=int, default=1)
    ea.add_argument("--json", action="store_true", help="also print a JSON summary as the last line")
    ec = esub.add_parser("care", help="a compressed day in the care home: 3 residents, 21 reminders, a restart")
    ec.add_argument("--short", action="store_true", help="the tests' 75-minute day around the restart")
    ec.add_argument("--seed", type=int, default=1)
    ec.add_argument("--json", action="store_true", help="also print a JSON summary as the last line")
    return p


def _eval(args: argparse.Namespace) -> int:
    from .evaluation.report import navigation_rows, print_report

    logging.getLogger("mobika_server").setLevel(logging.WARNING)
    if args.eval_cmd == "care":
        from dataclasses import replace

        from .evaluation import care

        scenario = replace(care.SHORT if args.short else care.Scenario(), seed=args.seed)
        result = care.run(scenario)
        print_report(f"care evaluation (seed {args.seed})", care.rows(result), result, args.json)
        return 0
    if args.eval_cmd == "approach":
        from .evaluation import approach

        if args.rounds < 1:
            raise InvalidArgument("--rounds must be at least 1")
        result = approach.run(args.world, args.rounds, args.seed)
        title = f"approach evaluation, paper section V.B ({args.rounds} rounds x 5 persons, seed {args.seed})"
        print_report(title, approach.rows(result), result, args.json)
        return 0
    from .evaluation.navigation import run_all

    result = run_all(args.world, args.seed)
    print_report(f"navigation evaluation (seed {args.seed})", navigation_rows(result), result, args.json)
    return 0


def _preflight(cfg: Config, backends: bool) -> None:
    """Load what the config points at (map, world) and, before a run, check the backends are available."""
    from .hardware.factory import check_supported
    from .mapping.map_io import load_map

    if backends:
        check_supported(cfg)
    load_map(cfg.resolve(cfg.map.file))
    if cfg.sim is not None:
        from .sim.world import load_world

        load_world(cfg.resolve(cfg.sim.world))


def _check_config(path: Path) -> int:
    cfg = load_config(path)
    _preflight(cfg, backends=False)
    print(f"{path}: ok ({'simulation' if cfg.simulated else 'hardware'})")
    return 0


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


def _login_hint(cfg: Config, host: str, port: int, generated: dict[str, str]) -> str:
    from .auth import read_credentials

    shown = "localhost" if host in ("0.0.0.0", "::", "127.0.0.1") else host
    url = f"http://{shown}:{port}/dashboard/"
    creds = generated or read_credentials(cfg.data_dir())
    lines = [f"mobika-server is running ({'simulation' if cfg.simulated else 'hardware'}): {url}"]
    if "operator" in creds:
        lines.append(f"  operator login (one click): {url}#token={creds['operator']}")
        lines.append(f"  all role tokens: {cfg.data_dir() / 'credentials.txt'}")
    else:
        lines.append("  log in with your operator token (MOBIKA_TOKEN_OPERATOR or the token file)")
    lines.append(f"  API docs: http://{shown}:{port}/docs")
    return "\n".join(lines)


def _run(cfg: Config, host: str, port: int, log_level: str) -> int:
    import uvicorn

    from .api.app import create_app

    app = create_app(cfg)

    class Server(uvicorn.Server):
        def handle_exit(self, sig: int, frame: object) -> None:
            robot = app.state.robot
            if robot is not None:
                robot.emergency_zero()
            super().handle_exit(sig, frame)

        @contextlib.contextmanager
        def capture_signals(self) -> Iterator[None]:
            # like uvicorn's, but a signal is a normal, successful shutdown: do not re-raise it afterwards
            with super().capture_signals():
                yield
                self._captured_signals.clear()

        async def startup(self, sockets: list | None = None) -> None:
            await super().startup(sockets)
            robot = app.state.robot
            if robot is not None and not self.should_exit:
                print(_login_hint(cfg, host, port, robot.generated_tokens), flush=True)

    config = uvicorn.Config(
        app, host=host, port=port, log_level=log_level, timeout_graceful_shutdown=1, ws_ping_interval=20, lifespan="on"
    )
    server = Server(config)
    asyncio.run(server.serve())
    return 0 if server.started else 1


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    logging.basicConfig(level=args.log_level.upper(), format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        if args.cmd == "check-config":
            return _check_config(args.file)
        if args.cmd == "eval":
            return _eval(args)
        if args.cmd == "map":
            if args.map_cmd == "info":
                return _map_info(args.file, args.json)
            return _map_generate(args.world, args.out)
        cfg = load_config(args.config)
        host = args.host or cfg.server.host
        port = args.port if args.port is not None else cfg.server.port
        _preflight(cfg, backends=True)
        return _run(cfg, host, port, args.log_level)
    except MobikaError as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 0


if __name__ == "__main__":
    sys.exit(main())
