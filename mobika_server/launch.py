"""The ``mobika-server`` command and ``python -m mobika_server``: the collector off before the CLI's imports."""

from __future__ import annotations

import gc


def main() -> int:
    """Run the command line with none of the start-up's collections (~0.15 s CPU, ~1,300 cycles found): the CLI
    turns the collector on at once for a command that does not serve, a serving run once it is bound (see
    api.server.serve). The library modules nothing runs before serving load at their first use (``deferred``)."""
    gc.disable()
    from .deferred import defer_unused_at_start

    defer_unused_at_start()
    from .cli import main as cli_main

    return cli_main()
