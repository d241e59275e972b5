"""The robot's status and diagnostics views, as the API and the WebSocket's state topic show them."""

from __future__ import annotations

import math
import time
from datetime import UTC, datetime
from typing import Any

from .hardware.interfaces import TOPIC_BATTERY, TOPIC_BUMPER, TOPIC_ODOM
from .messages import BatteryState, BumperState, Odometry
from .store.db import utc_now


class StatusViews:
    """Mixed into :class:`~mobika_server.runtime.Robot`: read-only views of its state."""

    def status(self) -> dict[str, Any]:
        odom: Odometry | None = self.hub.latest(TOPIC_ODOM)
        battery: BatteryState | None = self.hub.latest(TOPIC_BATTERY)
        bumper: BumperState | None = self.hub.latest(TOPIC_BUMPER)
        axis = self.axis_state()
        pose = self.pose()
        ax_cfg = self.cfg.axis
        return {
            "stamp": round(self.now(), 4),
            "time": self.clock_iso(),
            "simulated": self.simulated,
            "pose": {"x": float(pose.x), "y": float(pose.y), "theta": float(pose.theta)},
            "velocity": {
                "linear": float(odom.twist.linear) if odom else 0.0,
                "angular": float(odom.twist.angular) if odom else 0.0,
            },
            "command": {"linear": float(self.command.linear), "angular": float(self.command.angular)},
            "battery": None if battery is None else {
                "voltage": round(float(battery.voltage), 3),
                "current": round(float(battery.current), 3),
                "percentage": round(float(battery.percentage), 4),
                "charging": bool(battery.charging),
                "low": bool(battery.percentage < self.cfg.battery.low_percentage),
            },
            "axis": {
                "height": axis.height if axis else None,
                "target": axis.target if axis else None,
                "homed": axis.homed if axis else False,
                "moving": axis.moving if axis else False,
                "lower_limit": axis.lower_limit if axis else False,
                "upper_limit": axis.upper_limit if axis else False,
                "fault": axis.fault if axis else "no data",
                "min_height": ax_cfg.min_height,
                "max_height": ax_cfg.max_height,
                "presets": ax_cfg.presets.model_dump(),
            },
            "bumper": bool(bumper and bumper.pressed),
            **self.latch.view(),
            "mode": "stopping" if self._stopping else self.gate.mode,
            "localization": self._localization_status(),
            "map": self.map_identity(),
            "footprint": {"radius": self.cfg.robot.radius},
            "task": self._task_status(),
        }

    def clock_iso(self) -> str:
        """The robot's wall clock, UTC ISO-8601 to the millisecond: the clock reminders and the day plan run on
        (the host's in real time; scaled or virtual in simulation)."""
        return datetime.fromtimestamp(self.epoch_now(), UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")

    def _localization_status(self) -> dict[str, Any]:
        d = self.localization.diagnostics()
        return {
            "quality": d["quality"],
            "sigma_xy": round(math.hypot(d["sigma_x"], d["sigma_y"]), 4),
            "sigma_theta": round(d["sigma_theta"], 4),
            "inlier_fraction": None if d["inlier_fraction"] is None else round(d["inlier_fraction"], 3),
            "consistency": None if d["consistency"] is None else round(d["consistency"], 3),
            "checking_declared_pose": d["checking_declared_pose"],
            "message": self.relocalization.status()["message"] if d["quality"] == "lost" or d["checking_declared_pose"]
            else None,
        }

    def diagnostics(self, lag_window: float | None = None) -> dict[str, Any]:
        devices = {}
        if self.backends is not None:
            for dev in self.backends.devices():
                devices[dev.name] = dev.health()
        return {
            "time": utc_now(),
            "uptime_s": None if self.started_at is None else round(time.time() - self.started_at, 3),
            "start_duration_s": self.start_duration,
            "loop_lag": self.lag.stats(lag_window),
            "watchdog": None if self.watchdog is None else self.watchdog.diagnostics(),
            "server_faults": self.server_faults,
            "websocket_clients": {r.value: n for r, n in self.ws_clients.items()},
            "components": {name: c.diagnostics() for name, c in self.components.items()},
            "tasks": self.supervisor.report(),
            "devices": devices,
            "topics": dict(self.hub.counts),
            "restored_pose": self.restored_pose,
            "start": self.start_report,
            "task_journal_errors": self.task_journal.write_errors,
            "map": {**self.map_state, "path": str(self.map_path)},
            "localization": {**self.localization.diagnostics(), "relocalization": self.relocalization.status()},
            "simulator": None if not self.simulated else {
                "time": round(self.backends.simulator.time, 4),
                "collisions": self.backends.simulator.collisions,
            },
        }
