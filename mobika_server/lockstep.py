"""Lockstep runs: the daemon's own robot (simulator, devices, control) in virtual time, driven step by step."""

from __future__ import annotations

import asyncio
from collections.abc import Coroutine, Mapping, Sequence
from typing import Any, TypeVar

from .clock import VirtualTimeLoop
from .component import Component
from .components import COMPONENTS
from .config import Config
from .runtime import Robot

T = TypeVar("T")


class LockstepRunner:
    """Starts a :class:`Robot` on a :class:`VirtualTimeLoop`; ``advance(s)`` runs every task for ``s`` robot seconds.

    The physics steps at the configured fixed dt and every sensor and control task at its own rate, in the same
    order each run, so a seeded simulation is reproducible and runs as fast as the CPU allows.
    """

    def __init__(
        self,
        cfg: Config,
        environ: Mapping[str, str] | None = None,
        components: Sequence[type[Component]] = COMPONENTS,
        epoch: float | None = None,
    ) -> None:
        if not cfg.simulated:
            raise ValueError("lockstep runs need a simulation config")
        self.loop = VirtualTimeLoop()
        env = environ or {"MOBIKA_TOKEN_OPERATOR": "lockstep-runner-token"}
        self.robot = Robot(cfg, environ=env, components=components, epoch=epoch)
        self._started = False

    def run(self, coro: Coroutine[Any, Any, T]) -> T:
        """Run a coroutine (e.g. a robot command) on the virtual loop."""
        return self.loop.run_until_complete(coro)

    def start(self) -> LockstepRunner:
        if not self._started:
            self.run(self.robot.start())
            self._started = True
        return self

    def advance(self, seconds: float) -> None:
        """Let ``seconds`` of robot time pass."""
        self.run(asyncio.sleep(seconds / self.robot.clock.scale))

    @property
    def sim(self) -> Any:
        return self.robot.backends.simulator

    def close(self) -> None:
        if self._started:
            self.run(self.robot.stop())
            self._started = False
        if not self.loop.is_closed():
            self.loop.run_until_complete(self.loop.shutdown_asyncgens())
            self.loop.close()

    def __enter__(self) -> LockstepRunner:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()
