"""The fleet's update loop: each robot is added to RMF once its first state is read, then updated every period."""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable, Iterable

from .client import RobotClient
from .config import FleetConfig
from .errors import RobotApiError
from .frames import Frames, UnknownMap
from .interface import RmfRobot, RobotState
from .robot import MobikaRobot

log = logging.getLogger(__name__)
AddRobot = Callable[[str, RobotState], RmfRobot]  # EasyFullControl.add_robot with the robot's callbacks bound


def build_robots(cfg: FleetConfig, clients: dict[str, RobotClient] | None = None) -> dict[str, MobikaRobot]:
    """One MobikaRobot per configured robot; ``clients`` replaces the HTTP clients (tests)."""
    frames = Frames(cfg.maps)
    robots = {}
    for name, entry in cfg.robots.items():
        client = (clients or {}).get(name) or RobotClient(entry.base_url, entry.resolved_token(), cfg.timeout)
        robots[name] = MobikaRobot(name, client, frames, cfg.priority, entry.charger_dock)
    return robots


async def step_fleet(robots: Iterable[MobikaRobot], add_robot: AddRobot) -> None:
    """One round: add the robots RMF does not have yet (those whose state can be read), update the others."""
    async def one(robot: MobikaRobot) -> None:
        try:
            if robot.handle is not None:
                await robot.update()
                return
            try:
                state = await robot.read_state()
            except (RobotApiError, UnknownMap) as err:
                log.warning("%s not added to the fleet yet: %s", robot.name, err)
                return
            robot.attach(add_robot(robot.name, state))
        except Exception:  # one robot's malformed answer must not stop the fleet's loop
            log.exception("%s: update failed", robot.name)

    await asyncio.gather(*(one(r) for r in robots))


async def run_fleet(robots: dict[str, MobikaRobot], add_robot: AddRobot, period: float) -> None:
    """Update every robot each ``period`` [s] until canceled."""
    while True:
        await step_fleet(robots.values(), add_robot)
        await asyncio.sleep(period)
