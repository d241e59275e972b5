"""Serving the app with uvicorn hardened for a care-home LAN: connection caps, deadlines, file limits, one banner."""

from __future__ import annotations

import asyncio
import contextlib
import gc
import logging
import resource
import socket
import sys
from asyncio.trsock import TransportSocket
from collections.abc import Iterable, Iterator, Mapping

import uvicorn

from ..auth import ENV_PREFIX, Role, read_credentials
from ..config import Config
from .app import create_app
from .connections import ConnectionTable, guarded_protocol, role_shares
from .gate import AcceptGate, GatedSocket
from .lane import ReadLane

log = logging.getLogger(__name__)
FD_RESERVE = 64  # [files] kept free beyond the connection cap: serial ports, the store, logs, the map
HELD_PER_SLOT = 4  # refused connections held (see gate.AcceptGate) at most per connection slot
WS_MAX_BYTES = 131072  # [bytes] largest WebSocket message accepted (a person batch is far smaller)
# [s] longest a thread holding the GIL keeps the event loop waiting for it (CPython's default: 5 ms). Scan matching
# and the simulator's ray casting run in worker threads; with the default, every socket call of the loop can wait
# 5 ms behind them (the convoy effect), which an attacker's connection churn multiplies.
GIL_SWITCH_INTERVAL = 0.0005


def raise_file_limit(wanted: int) -> int:
    """Raise the soft RLIMIT_NOFILE towards ``wanted`` (up to the hard limit); returns the soft limit in force."""
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    target = wanted if hard == resource.RLIM_INFINITY else min(wanted, hard)
    if soft != resource.RLIM_INFINITY and soft < target:
        with contextlib.suppress(ValueError, OSError):
            resource.setrlimit(resource.RLIMIT_NOFILE, (target, hard))
            soft = target
    return soft


def login_hint(cfg: Config, host: str, port: int, generated: Mapping[str, str], environ: Mapping[str, str]) -> str:
    """The start-up banner: where the dashboard is and how to log in, with a link that works."""
    shown = "localhost" if host in ("0.0.0.0", "::", "127.0.0.1") else host
    url = f"http://{shown}:{port}/dashboard/"
    lines = [f"mobika-server is running ({'simulation' if cfg.simulated else 'hardware'}): {url}"]
    env_name = ENV_PREFIX + Role.OPERATOR.value.upper()
    if env_name in environ:
        lines.append(f"  log in with the operator token from the environment ({env_name})")
    else:
        creds = dict(generated) or read_credentials(cfg.data_dir())
        if "operator" in creds:
            lines.append(f"  operator login (one click): {url}#token={creds['operator']}")
            lines.append(f"  all role tokens: {cfg.data_dir() / 'credentials.txt'}")
        else:
            lines.append(f"  log in with your operator token ({env_name} or the token file)")
    lines.append(f"  API docs: http://{shown}:{port}/docs")
    return "\n".join(lines)


def widen_listen_queues(sockets: Iterable[socket.socket | TransportSocket], queue: int) -> None:
    """Give the kernel a long queue of pending connections, while asyncio accepts only ``accept_batch`` of them per
    loop step (it uses one number for both): a flood waits in the kernel instead of in the control loop, and a new
    connection from a valid client is still queued rather than dropped (its SYN would be retried after 1 s)."""
    for listening in sockets:
        with listening.dup() as sock:
            sock.listen(queue)


def listening_sockets(host: str, port: int) -> list[socket.socket]:
    """Bound, not yet listening sockets for every address ``host`` names (as asyncio's ``create_server`` binds)."""
    infos = socket.getaddrinfo(host or None, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    sockets: list[socket.socket] = []
    try:
        for family, kind, proto, _, address in dict.fromkeys(infos):
            sock = socket.socket(family, kind, proto)
            sockets.append(sock)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            if family == socket.AF_INET6:
                sock.setsockopt(socket.IPPROTO_IPV6, socket.IPV6_V6ONLY, 1)
            sock.bind(address)
            sock.setblocking(False)
    except OSError:
        for sock in sockets:
            sock.close()
        raise
    return sockets


def serve(cfg: Config, host: str, port: int, log_level: str, environ: Mapping[str, str]) -> int:
    """Run until SIGINT/SIGTERM; 0 after a clean stop, 1 if the server could not start. The garbage collector, if
    the caller turned it off for the start-up (``cli``), is turned on once serving."""
    app = create_app(cfg)
    app.state.listen_host = host
    sys.setswitchinterval(GIL_SWITCH_INTERVAL)
    s = cfg.server
    limit = raise_file_limit(s.max_connections + FD_RESERVE)
    max_total = s.max_connections
    if limit != resource.RLIM_INFINITY and limit < max_total + FD_RESERVE:
        max_total = max(8, limit - FD_RESERVE)
        log.warning("only %d open files allowed: at most %d connections (raise LimitNOFILE)", limit, max_total)
    table = ConnectionTable(
        max_total, s.max_connections_per_client, role_shares(max_total, s.connection_shares.roles())
    )

    def role_of(token: str) -> Role | None:
        robot = app.state.robot
        return None if robot is None else robot.tokens.role_of(token)

    app.state.connections = table
    # refused connections held before their reset: as many as the files left allow, at most HELD_PER_SLOT a slot
    files_left = HELD_PER_SLOT * max_total if limit == resource.RLIM_INFINITY else limit - max_total - FD_RESERVE
    gate = app.state.accept_gate = AcceptGate(table, max(0, min(files_left, HELD_PER_SLOT * max_total)))
    read_lane = app.state.read_lane = ReadLane(s.read_lane_per_turn)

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

        async def shutdown(self, sockets: list | None = None) -> None:
            gate.close()
            await super().shutdown(sockets)

        async def startup(self, sockets: list | None = None) -> None:
            await super().startup(sockets)
            widen_listen_queues((ts for server in self.servers for ts in server.sockets), s.listen_queue)
            # The start-up heap (modules, the app, the map, the planners) lives as long as the process: out of
            # every later collection with it, so that a full collection under connection churn scans only what
            # is new (one took 87 ms of loop time in the abuse bench, against a few ms frozen).
            gc.freeze()
            gc.enable()
            robot = app.state.robot
            if robot is not None and not self.should_exit:
                print(login_hint(cfg, host, port, robot.generated_tokens, environ), flush=True)

    config = uvicorn.Config(
        app,
        host=host,
        port=port,
        log_level=log_level,
        log_config=None,
        access_log=log_level == "debug",
        http=guarded_protocol(table, s.header_timeout, s.body_timeout, role_of, read_lane, app.state.head_check),
        timeout_keep_alive=max(1, round(s.keep_alive_timeout)),
        timeout_graceful_shutdown=1,
        ws_ping_interval=20,
        ws_ping_timeout=20,
        ws_max_size=WS_MAX_BYTES,
        ws_per_message_deflate=s.ws_compression,
        lifespan="on",
        server_header=False,
        backlog=s.accept_batch,
    )
    try:
        listening = [GatedSocket.wrap(sock, gate) for sock in listening_sockets(host, port)]
    except OSError as err:
        log.error("cannot listen on %s:%d: %s", host, port, err)
        return 1
    log.info("listening on %s", ", ".join(_named(sock) for sock in listening))
    server = Server(config)
    try:
        asyncio.run(server.serve(listening))
    finally:
        for sock in listening:
            sock.close()
    return 0 if server.started else 1


def _named(sock: socket.socket) -> str:
    host, port = sock.getsockname()[:2]
    return f"http://[{host}]:{port}" if sock.family == socket.AF_INET6 else f"http://{host}:{port}"
