"""The ROS 2 side: rmf_adapter's EasyFullControl fleet, each robot's callbacks bound to its MobikaRobot.

Needs a ROS 2 install with rmf_fleet_adapter_python (``import rmf_adapter``); nothing else in this package does.
The robots' frames are transformed here (frames.py), so no add_robot_coordinate_transformation is registered.
"""

from __future__ import annotations

import argparse
import asyncio
import concurrent.futures
import logging
import threading
from collections.abc import Coroutine, Sequence
from typing import Any

from .config import load_fleet_config
from .fleet import build_robots, run_fleet
from .interface import ActivityIdentifier, Destination, RobotState
from .robot import MobikaRobot

log = logging.getLogger(__name__)


def _report(future: concurrent.futures.Future[None]) -> None:
    """A callback's coroutine that raised: logged (RMF's thread has long returned)."""
    if not future.cancelled() and future.exception() is not None:
        log.error("an RMF callback failed", exc_info=future.exception())


class EasyHandle:
    """The RmfRobot Protocol over an EasyRobotUpdateHandle (and its more(): the RobotUpdateHandle)."""

    def __init__(self, handle: Any, rmf_easy: Any) -> None:
        self._handle, self._easy = handle, rmf_easy

    def update(self, state: RobotState, activity: ActivityIdentifier | None) -> None:
        self._handle.update(self._easy.RobotState(state.map, list(state.position), state.battery_soc), activity)

    def override_status(self, status: str | None) -> None:
        self._handle.more().override_status(status)

    def log_info(self, text: str) -> None:
        self._handle.more().log_info(text)

    def log_error(self, text: str) -> None:
        self._handle.more().log_error(text)

    def replan(self) -> None:
        self._handle.more().replan()


def destination_of(d: Any) -> Destination:
    """Our Destination of EasyFullControl.Destination (position is [x, y, yaw] in RMF's frame)."""
    x, y, yaw = (float(v) for v in d.position)
    return Destination(d.map, x, y, yaw, d.dock or None, d.speed_limit)


def callbacks_for(robot: MobikaRobot, loop: asyncio.AbstractEventLoop, rmf_easy: Any) -> Any:
    """RobotCallbacks running the robot's coroutines on the adapter's event loop (RMF calls from its threads)."""
    def run(coro: Coroutine[Any, Any, None]) -> None:
        asyncio.run_coroutine_threadsafe(coro, loop).add_done_callback(_report)

    return rmf_easy.RobotCallbacks(
        lambda destination, execution: run(robot.navigate(destination_of(destination), execution)),
        lambda activity: run(robot.stop(activity)),
        lambda category, description, execution: run(robot.execute_action(category, description, execution)),
    )


def main(argv: Sequence[str] | None = None) -> None:
    import rclpy  # ROS 2: only here
    import rclpy.node
    import rclpy.parameter
    import rmf_adapter
    import rmf_adapter.easy_full_control as rmf_easy
    from rmf_adapter import Adapter

    rclpy.init(args=argv)
    rmf_adapter.init_rclcpp()
    parser = argparse.ArgumentParser(prog="mobika_fleet_adapter", description="Open-RMF fleet adapter for MobiKa")
    parser.add_argument("-c", "--config_file", required=True, help="fleet YAML: rmf_fleet and mobika sections")
    parser.add_argument("-n", "--nav_graph", required=True, help="the fleet's nav graph (rmf_building_map_tools)")
    parser.add_argument("-s", "--server_uri", default="", help="the RMF API server, e.g. ws://localhost:8000/_internal")
    parser.add_argument("-sim", "--use_sim_time", action="store_true")
    args = parser.parse_args(rclpy.utilities.remove_ros_args(argv)[1:])

    cfg = load_fleet_config(args.config_file)
    fleet_config = rmf_easy.FleetConfiguration.from_config_files(args.config_file, args.nav_graph)
    if fleet_config is None:
        raise SystemExit(f"{args.config_file}: rmf_fleet does not parse")
    fleet_config.server_uri = args.server_uri or None
    unknown = sorted(set(cfg.robots) - set(fleet_config.known_robots))
    if unknown:
        raise SystemExit(f"mobika.robots.{unknown[0]}: not in rmf_fleet.robots")
    node = rclpy.node.Node(f"{fleet_config.fleet_name}_command_handle")
    adapter = Adapter.make(f"{fleet_config.fleet_name}_fleet_adapter")
    if adapter is None:
        raise SystemExit("the RMF schedule node is not running")
    if args.use_sim_time:
        node.set_parameters([rclpy.parameter.Parameter("use_sim_time", rclpy.parameter.Parameter.Type.BOOL, True)])
        adapter.node.use_sim_time()
    adapter.start()
    fleet_handle = adapter.add_easy_fleet(fleet_config)

    loop = asyncio.new_event_loop()
    threading.Thread(target=loop.run_forever, name="mobika-fleet", daemon=True).start()
    robots = build_robots(cfg)

    def add_robot(name: str, state: RobotState) -> EasyHandle:
        easy_state = rmf_easy.RobotState(state.map, list(state.position), state.battery_soc)
        handle = fleet_handle.add_robot(name, easy_state, fleet_config.get_known_robot_configuration(name),
                                        callbacks_for(robots[name], loop, rmf_easy))
        return EasyHandle(handle, rmf_easy)

    asyncio.run_coroutine_threadsafe(run_fleet(robots, add_robot, cfg.update_period), loop).add_done_callback(_report)
    try:
        rclpy.spin(node)
    finally:
        node.destroy_node()
        rclpy.shutdown()
