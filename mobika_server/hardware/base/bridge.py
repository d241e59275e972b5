"""The port owner for the ros_arduino_bridge board: connect (reset wait, flush, probe), request/reply, teardown."""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable
from typing import TypeVar

from ...clock import Clock
from ...errors import DeviceError
from ..serial.link import SerialLink
from .arduino_codec import (
    InvalidCommandReply,
    ReplyError,
    encode_digital_write,
    encode_get_baudrate,
    encode_motor_speeds,
    encode_pin_mode,
    encode_update_pid,
    parse_int,
    parse_ok,
)
from .config import ArduinoConfig

log = logging.getLogger(__name__)
T = TypeVar("T")
REQUEST_ATTEMPTS = 2  # every command we send is idempotent, so a lost reply is retried once


class ArduinoBridge:
    """One connection shared by the drive, bumper and battery devices.

    A link-level fault (no reply, a malformed reply, the port vanishing) sends a best-effort ``m 0 0`` and
    tears the connection down; every user's next request raises :class:`DeviceError`, and the next
    :meth:`ensure_connected` (from a restarted ``run()``) opens the port again.
    """

    def __init__(self, cfg: ArduinoConfig, clock: Clock) -> None:
        self.cfg, self.clock = cfg, clock
        self.generation = 0  # incremented at every successful connect (the board reset: encoders are zero)
        self.error: str | None = None
        self._link: SerialLink | None = None
        self._connect_lock = asyncio.Lock()
        self._users: set[int] = set()
        self._closed = False

    @property
    def connected(self) -> bool:
        return self._link is not None and self._link.is_open

    def write_from_thread(self, data: bytes) -> bool:
        """Write to the board from any thread, bypassing the request lock (the loop watchdog's zero command)."""
        link = self._link
        return link is not None and link.write_from_thread(data)

    def attach(self, user: object) -> None:
        """Register a device sharing the connection (the port closes when the last one is released)."""
        self._users.add(id(user))

    async def release(self, user: object) -> None:
        self._users.discard(id(user))
        if not self._users:
            await self.close()

    async def ensure_connected(self) -> None:
        """Open the port unless it is open: wait out the board's reset, flush, probe with ``b``."""
        async with self._connect_lock:
            if self.connected:
                return
            if self._closed:
                raise DeviceError("arduino: the connection is closed")
            link = SerialLink("arduino", lines=True)
            await link.open(self.cfg.port, self.cfg.baudrate)
            self._link = link
            try:
                await self.clock.sleep(self.cfg.reset_wait)
                link.discard_input(os_buffer=True)
                baud = await self.request(encode_get_baudrate(), parse_int, attempts=self.cfg.probe_attempts)
                if baud != self.cfg.baudrate:
                    log.warning("arduino on %s reports %d baud, configured %d", self.cfg.port, baud, self.cfg.baudrate)
                await self._setup()
            except BaseException:
                await self._teardown()
                raise
            self.generation += 1
            self.error = None
            log.info("arduino connected on %s", self.cfg.port)

    async def _setup(self) -> None:
        cfg = self.cfg
        if cfg.bumper_pullup:
            await self.request(encode_pin_mode(cfg.bumper_pin, output=False), parse_ok)
            await self.request(encode_digital_write(cfg.bumper_pin, 1), parse_ok)
        if cfg.pid is not None:
            g = cfg.pid
            try:
                await self.request(encode_update_pid(g.kp, g.kd, g.ki, g.ko), parse_ok)
            except InvalidCommandReply:
                log.warning("arduino: 'u' not supported (firmware without USE_BASE); PID gains not sent")

    async def request(self, command: bytes, parse: Callable[[bytes], T], attempts: int = REQUEST_ATTEMPTS) -> T:
        """Send one command and parse its reply line.

        Raises InvalidCommandReply (the link stays up) or DeviceError (the link is torn down).
        """
        link = self._link
        if link is not None and not link.is_open:
            await self.fault(link.failure or "link closed")
            link = None
        if link is None:
            raise DeviceError(f"arduino on {self.cfg.port}: not connected" + (f" ({self.error})" if self.error else ""))
        name = command.strip().decode("ascii", "replace")
        reason = f"no reply to {name!r} within {self.cfg.reply_timeout:g} s"
        for _ in range(attempts):
            async with link.lock:
                try:
                    link.discard_input()
                    link.write_nowait(command)
                    line = await link.readline(self.cfg.reply_timeout)
                except TimeoutError:
                    continue
                except DeviceError as err:
                    reason = str(err)
                    break
            try:
                return parse(line)
            except InvalidCommandReply:
                raise
            except ReplyError as err:
                reason = f"bad reply to {name!r}: {err}"
                break
        await self.fault(reason)
        raise DeviceError(f"arduino on {self.cfg.port}: {reason}")

    async def fault(self, reason: str) -> None:
        """Give up on the connection: zero the motors if the port still takes bytes, then tear down."""
        self.error = reason
        link = self._link
        if link is not None and link.is_open:
            try:
                link.write_nowait(encode_motor_speeds(0, 0))
            except DeviceError:
                pass
        await self._teardown()

    async def _teardown(self) -> None:
        link, self._link = self._link, None
        if link is not None:
            await link.close()

    async def close(self) -> None:
        """Close the port; safe to call more than once."""
        self._closed = True
        await self._teardown()
