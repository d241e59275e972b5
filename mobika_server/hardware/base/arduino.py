"""Drive, bumper and battery devices on one ros_arduino_bridge board (one shared :class:`ArduinoBridge`)."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

from ...clock import Clock
from ...errors import ConfigError, DeviceError
from ...messages import BatteryState, BumperState
from ..interfaces import (
    TOPIC_BATTERY,
    TOPIC_BUMPER,
    TOPIC_ODOM,
    BatteryDevice,
    BumperDevice,
    DriveDevice,
    Publish,
)
from .arduino_codec import (
    InvalidCommandReply,
    encode_analog_read,
    encode_digital_read,
    encode_motor_speeds,
    encode_read_encoders,
    parse_analog,
    parse_digital,
    parse_encoders,
    parse_ok,
)
from .bridge import ArduinoBridge
from .config import ArduinoConfig, DriveGeometry, battery_percentage, battery_voltage
from .drive_math import EncoderOdometry, ticks_per_frame, wheel_speeds

log = logging.getLogger(__name__)
ZERO = (0, 0)


def no_base_error(port: str) -> ConfigError:
    return ConfigError(
        f"arduino on {port}: the firmware answers 'Invalid Command' to 'e'/'m': it was built without base "
        "control; enable USE_BASE (and its motor/encoder driver) in ROSArduinoBridge.ino and flash it again"
    )


class _OnBridge:
    """Shared plumbing of the three devices: connect through the bridge, report the port in health()."""

    bridge: ArduinoBridge
    status: str
    error: str | None

    async def _connect(self) -> None:
        self.status = "connecting"
        await self.bridge.ensure_connected()
        self.status, self.error = "ok", None

    def _failed(self, err: Exception) -> None:
        self.status, self.error = "error", f"{type(err).__name__}: {err}"

    def health(self) -> dict[str, Any]:
        return {
            "status": self.status,
            "error": self.error,
            "port": self.bridge.cfg.port,
            "connected": self.bridge.connected,
        }


class ArduinoDrive(_OnBridge, DriveDevice):
    """Velocity commands as ``m L R`` (ticks per PID frame), odometry (topic ``odom``) from ``e``."""

    def __init__(self, publish: Publish, bridge: ArduinoBridge, geometry: DriveGeometry, clock: Clock) -> None:
        super().__init__(publish)
        self.bridge, self.geometry, self.clock = bridge, geometry, clock
        self.odometry = EncoderOdometry(geometry.tpm, geometry.wheel_base)
        self._ticks = ZERO  # the command [ticks/frame] the board should follow
        self._sent: tuple[int, int] | None = None  # last command the board acknowledged
        self._sent_at = 0.0  # [s] robot time of that acknowledgement
        self._fault: Exception | None = None
        self._running = False
        self._generation = -1  # the bridge connection this run() started on
        bridge.attach(self)

    @property
    def ticks(self) -> tuple[int, int]:
        """The commanded left, right targets [ticks/frame]."""
        return self._ticks

    def command_ticks(self, linear: float, angular: float) -> tuple[int, int]:
        """The firmware targets for a body twist: linear [m/s], angular [rad/s]."""
        g = self.geometry
        left, right = wheel_speeds(linear, angular, g.wheel_base)
        return ticks_per_frame(left, g.tpm, g.pid_rate), ticks_per_frame(right, g.tpm, g.pid_rate)

    async def set_velocity(self, linear: float, angular: float) -> None:
        """Command the base; sent at once when it changed (never raises: a dead link shows in run())."""
        self._ticks = self.command_ticks(linear, angular)
        if self._running and self.bridge.connected and self._ticks != self._sent:
            try:
                await self._send(self._ticks)
            except InvalidCommandReply:
                self._fault = no_base_error(self.bridge.cfg.port)
            except DeviceError as err:
                self._fault = err

    def _same_connection(self) -> None:
        if self._running and self.bridge.generation != self._generation:
            raise DeviceError(f"arduino on {self.bridge.cfg.port}: the board was reconnected (it reset): restarting")

    def zero_from_thread(self) -> None:
        """``m 0 0`` written from another thread; the leading CR ends any command the stalled loop left half-sent."""
        self.bridge.write_from_thread(b"\r" + encode_motor_speeds(0, 0))

    async def _send(self, ticks: tuple[int, int]) -> None:
        self._same_connection()
        await self.bridge.request(encode_motor_speeds(*ticks), parse_ok)
        self._sent, self._sent_at = ticks, self.clock.now()

    async def _read_odometry(self) -> None:
        self._same_connection()
        left, right = await self.bridge.request(encode_read_encoders(), parse_encoders)
        self.publish(TOPIC_ODOM, self.odometry.update(left, right, self.clock.now()))

    async def run(self) -> None:
        self._fault, self._sent, self._ticks = None, None, ZERO
        try:
            await self._connect()
            self._generation = self.bridge.generation
            self.odometry.rebase()
            await self._read_odometry()
            self._running = True
            await self._loop()
        except InvalidCommandReply as err:
            cfg_err = no_base_error(self.bridge.cfg.port)
            self._failed(cfg_err)
            raise cfg_err from err
        except (DeviceError, ConfigError) as err:
            self._failed(err)
            raise
        finally:
            self._running = False
            self._ticks, self._sent = ZERO, None

    async def _loop(self) -> None:
        cfg = self.bridge.cfg
        period = 1.0 / cfg.odom_rate
        next_odom = self.clock.now() + period
        while True:
            if self._fault is not None:
                raise self._fault
            now = self.clock.now()
            due = self._ticks != self._sent or (self._ticks != ZERO and now - self._sent_at >= cfg.resend_period)
            if due:
                await self._send(self._ticks)
            if now >= next_odom:
                await self._read_odometry()
                next_odom = max(next_odom + period, now)
            wake = min(next_odom, self._sent_at + cfg.resend_period if self._ticks != ZERO else next_odom)
            await self.clock.sleep(min(max(wake - self.clock.now(), 0.0), period))

    async def close(self) -> None:
        """Command zero if the board still answers, then release the port."""
        self._ticks = ZERO
        if self.bridge.connected:
            try:
                await self._send(ZERO)
            except DeviceError as err:
                log.warning("drive: zero command at close failed: %s", err)
        self._running = False
        await self.bridge.release(self)
        await DriveDevice.close(self)


class ArduinoBumper(_OnBridge, BumperDevice):
    """The bumper switch via ``d PIN`` (topic ``bumper``); a lost link reads as pressed (fail-safe)."""

    def __init__(self, publish: Publish, bridge: ArduinoBridge, clock: Clock) -> None:
        super().__init__(publish)
        self.bridge, self.clock = bridge, clock
        bridge.attach(self)

    async def run(self) -> None:
        cfg = self.bridge.cfg
        try:
            await self._connect()
            while True:
                level = await self.bridge.request(encode_digital_read(cfg.bumper_pin), parse_digital)
                pressed = (not level) if cfg.bumper_active_low else level
                self.publish(TOPIC_BUMPER, BumperState(self.clock.now(), pressed))
                await self.clock.sleep(1.0 / cfg.bumper_rate)
        except DeviceError as err:
            self._failed(err)
            self.publish(TOPIC_BUMPER, BumperState(self.clock.now(), True))
            raise

    async def close(self) -> None:
        await self.bridge.release(self)
        await BumperDevice.close(self)


class ArduinoBattery(_OnBridge, BatteryDevice):
    """Battery voltage via ``a PIN`` through a divider (topic ``battery``); no current sensor (current = 0)."""

    def __init__(self, publish: Publish, bridge: ArduinoBridge, clock: Clock, v_empty: float, v_full: float) -> None:
        super().__init__(publish)
        self.bridge, self.clock = bridge, clock
        self.v_empty, self.v_full = v_empty, v_full
        bridge.attach(self)

    async def run(self) -> None:
        cfg = self.bridge.cfg
        try:
            await self._connect()
            while True:
                adc = await self.bridge.request(
                    encode_analog_read(cfg.battery_pin), lambda line: parse_analog(line, cfg.adc_max)
                )
                volts = battery_voltage(adc, cfg)
                pct = battery_percentage(volts, self.v_empty, self.v_full)
                self.publish(TOPIC_BATTERY, BatteryState(self.clock.now(), volts, 0.0, pct))
                await self.clock.sleep(1.0 / cfg.battery_rate)
        except DeviceError as err:
            self._failed(err)
            raise

    async def close(self) -> None:
        await self.bridge.release(self)
        await BatteryDevice.close(self)


@dataclass
class ArduinoDevices:
    """The three devices on one board and the connection they share."""

    bridge: ArduinoBridge
    drive: ArduinoDrive
    bumper: ArduinoBumper
    battery: ArduinoBattery


def build_arduino(
    cfg: ArduinoConfig,
    publish: Publish,
    clock: Clock,
    wheel_radius: float,
    wheel_base: float,
    v_empty: float,
    v_full: float,
) -> ArduinoDevices:
    """Devices for ``[arduino]``: wheel radius/base [m] from ``[robot]``, v_empty/v_full [V] from ``[battery]``."""
    bridge = ArduinoBridge(cfg, clock)
    geometry = DriveGeometry.resolve(cfg, wheel_radius, wheel_base)
    return ArduinoDevices(
        bridge,
        ArduinoDrive(publish, bridge, geometry, clock),
        ArduinoBumper(publish, bridge, clock),
        ArduinoBattery(publish, bridge, clock, v_empty, v_full),
    )
