"""The tablet axis on GRBL 1.1: status polling, homing, jog moves in metres, halt; faults never crash it.

Safety choices: ``$X`` (unlock without homing) is never sent; an alarm (or a reset of the board, which
every reconnect of an Arduino-based GRBL is) means the position is unknown (height None) and only ``$H`` makes
the axis usable again. Moves are jogs (``$J=``), so a halt is a jog cancel (0x85) that keeps the position; homing
is halted by a soft reset (GRBL then raises ALARM:6).

An alarm keeps its cause as the fault: after ALARM:3 and the homing alarms 6-9 GRBL resets itself and greets
again (that greeting is expected, not "reset unexpectedly"); after ALARM:1/2 (hard/soft limit, a critical event)
it is silent until a soft reset, so status reports are not expected then and the link is not declared lost.
"""

from __future__ import annotations

import asyncio
import logging
from collections import deque
from typing import Any

from ...clock import Clock
from ...errors import DeviceError, MobikaError
from ...messages import AxisState
from ..interfaces import TOPIC_AXIS, AxisDevice, Publish
from ..serial.link import SerialLink
from .config import DEFAULT_HOMING_TIMEOUT, GrblConfig, homing_time_bound
from .grbl_codec import (
    FEED_HOLD,
    JOG_CANCEL,
    SOFT_RESET,
    STATUS_QUERY,
    Banner,
    Feedback,
    GrblAlarm,
    GrblError,
    GrblMessage,
    GrblParseError,
    Ok,
    Other,
    Status,
    encode_home,
    encode_jog_absolute,
    encode_view_settings,
    height_from_z,
    parse_line,
    parse_setting,
    z_from_height,
)
from .grbl_messages import alarm_text, error_text

log = logging.getLogger(__name__)
Reply = Ok | GrblError
CRITICAL_ALARMS = frozenset({1, 2})  # hard and soft limit: GRBL blocks everything until a soft reset
RESETTING_ALARMS = frozenset({3, 6, 7, 8, 9})  # GRBL resets itself after these and prints its welcome


class AxisRefused(MobikaError):
    """The axis cannot carry out a request now: not homed, or GRBL refused it (``error:N``, with its meaning)."""


class GrblAxis(AxisDevice):
    """Publishes AxisState on ``axis``; ``min_height``/``max_height`` [m] come from ``[axis]``."""

    def __init__(self, publish: Publish, cfg: GrblConfig, min_height: float, max_height: float, clock: Clock) -> None:
        super().__init__(publish)
        self.cfg, self.clock = cfg, clock
        self.min_height, self.max_height = min_height, max_height
        self.grbl_state: Status | None = None
        self.fault: str | None = None
        self.homed = False
        self.homing = False
        self.target: float | None = None
        self._link: SerialLink | None = None
        self._pending: deque[tuple[str, asyncio.Future[Reply]]] = deque()
        self._wco: tuple[float, ...] | None = None
        self._status_at = 0.0  # [s] robot time of the last status report
        self._moved_at = 0.0  # [s] when the last jog was acknowledged
        self._homing_since = 0.0
        self._home_requested = False
        self._banner = asyncio.Event()
        self._status_event = asyncio.Event()
        self._expect_reset = False
        self._needs_reset = False  # a critical alarm: GRBL ignores everything until a soft reset
        self._flush_on_hold = False
        self._abort_reason: str | None = None
        self._ready = False
        self.settings: dict[int, float] = {}  # GRBL's $N settings as read with '$$' at connect
        self._dropped_before = 0  # [bytes] dropped unread by the links of earlier connections

    # ---- state -------------------------------------------------------------------------------

    @property
    def connected(self) -> bool:
        """The port is open and GRBL has said hello."""
        return self._ready and self._link is not None and self._link.is_open

    @property
    def homing_timeout(self) -> float:
        """[s] ``[grbl] homing_timeout``, else derived from the board's settings, else the default."""
        if self.cfg.homing_timeout is not None:
            return self.cfg.homing_timeout
        bound = homing_time_bound(self.settings)
        return DEFAULT_HOMING_TIMEOUT if bound is None else bound

    @property
    def height(self) -> float | None:
        """Carriage height [m] from the last status report; None while not homed (machine Z means nothing then)."""
        st = self.grbl_state
        z = st.machine_z(self._wco) if st is not None and self.homed else None
        return None if z is None else height_from_z(z, self.cfg.z_at_min, self.min_height)

    def state(self) -> AxisState:
        st, h = self.grbl_state, self.height
        limit = st is not None and "Z" in st.pins
        mid = 0.5 * (self.min_height + self.max_height)
        here = h if h is not None else self.min_height
        return AxisState(
            stamp=self.clock.now(),
            height=h,
            target=self.target,
            homed=self.homed,
            moving=self.homing or (st is not None and st.moving) or self.target is not None or self._stale(),
            lower_limit=limit and here <= mid,
            upper_limit=limit and here > mid,
            fault=self.fault,
        )

    def _stale(self) -> bool:
        """No status report since the last motion event (the report on hand predates it)."""
        return self.connected and self._status_at <= self._moved_at

    def _publish(self) -> None:
        self.error = self.fault
        self.publish(TOPIC_AXIS, self.state())

    def _set_fault(self, fault: str | None) -> None:
        if fault is not None and fault != self.fault:
            log.warning("axis on %s: %s", self.cfg.port, fault)
        self.fault = fault
        self._publish()

    def health(self) -> dict[str, Any]:
        st = self.grbl_state
        return {
            "status": self.status,
            "error": self.error,
            "port": self.cfg.port,
            "connected": self.connected,
            "grbl_state": None if st is None else st.state,
            "homed": self.homed,
            "homing_timeout_s": round(self.homing_timeout, 1),
            "awaiting_reset": self._needs_reset,
            "dropped_bytes": self._dropped_before + (self._link.dropped if self._link is not None else 0),
        }

    # ---- connection --------------------------------------------------------------------------

    async def run(self) -> None:
        """Connect (welcome or soft reset), then poll status and dispatch replies until cancelled."""
        try:
            await self._connect()
            await self._serve()
        except DeviceError as err:
            self.homed = False
            self._set_fault(str(err))
            self.status, self.error = "error", f"{type(err).__name__}: {err}"
            raise
        finally:
            await self._teardown()

    async def _connect(self) -> None:
        self.status = "connecting"
        self.homed = self.homing = False
        self.grbl_state, self._wco, self.target = None, None, None
        link = SerialLink("grbl", lines=True)
        await link.open(self.cfg.port, self.cfg.baudrate)
        self._link = link
        self._banner.clear()
        if not await self._await_banner():
            link.write_nowait(SOFT_RESET)
            if not await self._await_banner():
                raise DeviceError(
                    f"grbl on {self.cfg.port}: no welcome message (is it GRBL 1.1 at {self.cfg.baudrate} baud?)"
                )
        self.status, self._ready = "ok", True
        self._status_at = self.clock.now()
        await self._read_settings()
        link.write_nowait(STATUS_QUERY)
        if self._home_requested:
            await self.home()

    async def _await_banner(self) -> bool:
        """Dispatch lines until a welcome message arrives; False after ``banner_timeout``."""
        assert self._link is not None
        deadline = self.clock.now() + self.cfg.banner_timeout
        while not self._banner.is_set():
            left = deadline - self.clock.now()
            if left <= 0:
                return False
            try:
                line = await self._link.readline(left / self.clock.scale)
            except TimeoutError:
                return False
            self._handle(line)
        self._banner.clear()
        return True

    async def _read_settings(self) -> None:
        """``$$`` → :attr:`settings` (for the homing timeout); a board that refuses or stays silent keeps none."""
        assert self._link is not None
        fut = await self._send_line(encode_view_settings(), "settings")
        deadline = self.clock.now() + self.cfg.reply_timeout
        while not fut.done() and (left := deadline - self.clock.now()) > 0:
            try:
                self._handle(await self._link.readline(left / self.clock.scale))
            except TimeoutError:
                break
        if not fut.done() or isinstance(fut.result(), GrblError):
            log.warning("axis on %s: no settings from '$$'; homing timeout %g s", self.cfg.port, self.homing_timeout)

    async def _serve(self) -> None:
        assert self._link is not None
        link, cfg = self._link, self.cfg
        period = 1.0 / cfg.status_rate
        next_poll = self.clock.now()
        while True:
            now = self.clock.now()
            if now >= next_poll:
                link.write_nowait(STATUS_QUERY)
                next_poll = now + period
            if self.homing and now - self._homing_since > self.homing_timeout:
                self._abort_homing(f"homing did not finish within {self.homing_timeout:g} s")
            if not self.homing and not self._needs_reset and now - self._status_at > cfg.status_timeout:
                raise DeviceError(f"grbl on {cfg.port}: no status report for {cfg.status_timeout:g} s")
            try:
                line = await link.readline(max(next_poll - now, 0.001) / self.clock.scale)
            except TimeoutError:
                continue
            self._handle(line)

    async def _teardown(self) -> None:
        link, self._link = self._link, None
        if link is not None and link.is_open and self._ready:
            try:
                link.write_nowait(JOG_CANCEL)  # leave no jog running behind us
            except DeviceError:
                pass
        self._ready = False
        self._fail_pending("link closed")
        self.homing = False
        self.target = None
        if link is not None:
            self._dropped_before += link.dropped
            await link.close()

    def _fail_pending(self, reason: str) -> None:
        while self._pending:
            _, fut = self._pending.popleft()
            if not fut.done():
                fut.set_exception(DeviceError(f"grbl on {self.cfg.port}: {reason}"))

    # ---- received lines ----------------------------------------------------------------------

    def _handle(self, line: bytes) -> None:
        try:
            msg = parse_line(line)
        except GrblParseError as err:
            log.debug("axis: ignoring a garbled line: %s", err)
            return
        self._dispatch(msg)

    def _dispatch(self, msg: GrblMessage) -> None:
        if isinstance(msg, Status):
            self._on_status(msg)
        elif isinstance(msg, (Ok, GrblError)):
            self._on_reply(msg)
        elif isinstance(msg, GrblAlarm):
            self.homed = self.homing = False
            self.target = None
            self.status = "alarm"
            if msg.code in CRITICAL_ALARMS:
                self._needs_reset = True
            elif msg.code in RESETTING_ALARMS:
                self._expect_reset = True  # its welcome follows: the alarm stays the cause
            reason, self._abort_reason = self._abort_reason, None
            self._set_fault(f"{reason}: {alarm_text(msg.code)}" if reason else alarm_text(msg.code))
        elif isinstance(msg, Other):
            setting = parse_setting(msg.text)
            if setting is not None:
                self.settings[setting[0]] = setting[1]
        elif isinstance(msg, Banner):
            self._on_banner(msg)
        elif isinstance(msg, Feedback) and msg.kind == "MSG":
            log.info("axis: GRBL says %s", msg.text)
            if msg.text.startswith("Reset to continue"):
                self._needs_reset = True

    def _on_status(self, st: Status) -> None:
        if st.wco is not None:
            self._wco = st.wco
        self.grbl_state, self._status_at = st, self.clock.now()
        self._status_event.set()
        if st.state == "Alarm" and self.homed:
            self.homed = False
            self._set_fault(self.fault or "GRBL is in alarm: home again")
        if not st.moving and self.target is not None and self._status_at > self._moved_at:
            self.target = None
        if self._flush_on_hold and st.state == "Hold" and st.substate == 0 and self._link is not None:
            self._flush_on_hold = False
            self._expect_reset = True
            self._link.write_nowait(SOFT_RESET)
        self._publish()

    def _on_reply(self, msg: Reply) -> None:
        if not self._pending:
            if isinstance(msg, GrblError):
                self._set_fault(f"unsolicited {error_text(msg.code)}")
            return
        tag, fut = self._pending.popleft()
        if tag == "home":
            self._resolve_home(msg)
        if not fut.done():
            fut.set_result(msg)

    def _resolve_home(self, msg: Reply) -> None:
        if not self.homing:
            return
        self.homing = False
        self._status_at = self.clock.now()
        if isinstance(msg, Ok):
            self.homed, self.status = True, "ok"
            self._moved_at = self._status_at
            if self._link is not None and self._link.is_open:
                self._link.write_nowait(STATUS_QUERY)
            self._set_fault(None)
        else:
            self._set_fault(f"homing refused: {error_text(msg.code)}")

    def _on_banner(self, msg: Banner) -> None:
        log.info("axis: GRBL %s (re)started on %s", msg.version, self.cfg.port)
        self._needs_reset = False
        self._status_at = self.clock.now()  # a fresh start: status reports are due from now
        self._fail_pending("GRBL was reset")
        self.homing = False
        self.target = None
        if self._expect_reset:
            self._expect_reset = False
        elif self._ready:
            self.homed = False
            self._set_fault("GRBL reset unexpectedly (power or USB glitch): home again")
        self._banner.set()

    # ---- commands ----------------------------------------------------------------------------

    def _require_link(self) -> SerialLink:
        if not self.connected:
            raise DeviceError(f"grbl on {self.cfg.port}: not connected")
        return self._link

    async def _send_line(self, line: bytes, tag: str) -> asyncio.Future[Reply]:
        link = self._require_link()
        fut: asyncio.Future[Reply] = asyncio.get_running_loop().create_future()
        fut.add_done_callback(lambda f: f.cancelled() or f.exception())  # a reply nobody waits for is fine
        async with link.lock:
            self._pending.append((tag, fut))
            link.write_nowait(line)
        return fut

    async def _soft_reset(self) -> None:
        """Reset GRBL and wait for its welcome (clears a critical alarm; the position stays if it was stopped)."""
        link = self._require_link()
        self._expect_reset = True
        self._banner.clear()
        link.write_nowait(SOFT_RESET)
        try:
            await asyncio.wait_for(self._banner.wait(), self.cfg.banner_timeout / self.clock.scale)
        except TimeoutError as err:
            raise DeviceError(f"grbl on {self.cfg.port}: no welcome after a soft reset") from err

    async def home(self, wait: bool = False) -> None:
        """Start ``$H`` (queued until connected); with ``wait`` also await its ``ok`` (DeviceError on failure)."""
        if not self.connected:
            self._home_requested = True
            if wait:
                raise DeviceError(f"grbl on {self.cfg.port}: not connected")
            return
        self._home_requested = False
        if not self.homing:
            if self._needs_reset:
                await self._soft_reset()
            self.target = None
            self.homing, self._homing_since = True, self.clock.now()
            self._set_fault(None)
            await self._send_line(encode_home(), "home")
        if wait:
            await self._wait_homed()

    async def _wait_homed(self) -> None:
        deadline = self.clock.now() + self.homing_timeout
        while self.homing and self.clock.now() < deadline:
            self._status_event.clear()
            try:
                await asyncio.wait_for(self._status_event.wait(), 0.05)
            except TimeoutError:
                pass
        if not self.homed:
            raise DeviceError(f"grbl on {self.cfg.port}: homing failed: {self.fault or 'timed out'}")

    def _abort_homing(self, reason: str) -> None:
        """Stop a homing cycle with a soft reset; GRBL answers ALARM:6 and its welcome."""
        self.homing = False
        self._abort_reason = reason
        self._status_at = self.clock.now()  # GRBL was silent while homing: status reports are due from now
        self._set_fault(reason)
        if self._link is not None and self._link.is_open:
            self._expect_reset = True
            self._link.write_nowait(SOFT_RESET)

    async def move_to(self, height: float) -> None:
        """Jog to ``height`` [m] (clamped); AxisRefused if not homed or GRBL refuses, DeviceError if unreachable."""
        self._require_link()
        if self.homing:
            raise AxisRefused("the tablet axis is homing: wait until it finished")
        if not self.homed:
            cause = f" ({self.fault})" if self.fault and self.fault != "not homed" else ""
            self._set_fault(self.fault or "not homed")
            raise AxisRefused(f"the tablet axis is not homed{cause}: home it first")
        h = min(max(height, self.min_height), self.max_height)
        st = self.grbl_state
        if self.target is not None or (st is not None and st.moving):
            await self._cancel_jog()
        z = z_from_height(h, self.cfg.z_at_min, self.min_height)
        fut = await self._send_line(encode_jog_absolute(z, self.cfg.max_feed), "jog")
        try:
            reply = await asyncio.wait_for(asyncio.shield(fut), self.cfg.reply_timeout / self.clock.scale)
        except TimeoutError as err:
            raise DeviceError(f"grbl on {self.cfg.port}: no reply to a jog in {self.cfg.reply_timeout:g} s") from err
        if isinstance(reply, GrblError):
            self.target = None
            self._set_fault(f"move refused: {error_text(reply.code)}")
            raise AxisRefused(f"GRBL refused the move to {h:.3f} m: {error_text(reply.code)}")
        self.target, self._moved_at = h, self.clock.now()
        self._set_fault(None)

    async def _cancel_jog(self) -> None:
        link = self._require_link()
        link.write_nowait(JOG_CANCEL)
        self.target = None
        deadline = self.clock.now() + self.cfg.cancel_timeout
        sent = self.clock.now()
        while self.clock.now() < deadline:
            self._status_event.clear()
            link.write_nowait(STATUS_QUERY)
            try:
                await asyncio.wait_for(self._status_event.wait(), 0.05 / self.clock.scale)
            except TimeoutError:
                continue
            st = self.grbl_state
            if st is not None and not st.moving and self._status_at > sent:
                return
        raise DeviceError(f"grbl on {self.cfg.port}: the axis did not stop within {self.cfg.cancel_timeout:g} s")

    async def halt(self) -> None:
        """Stop where it is: jog cancel; feed hold (then reset) for a G1 move; soft reset while homing."""
        link = self._link
        if link is None or not link.is_open:
            return
        st = self.grbl_state
        if self.homing or (st is not None and st.state == "Home"):
            self._abort_homing("homing interrupted by halt: home again")
        elif st is not None and st.state == "Run":
            self._flush_on_hold = True
            link.write_nowait(FEED_HOLD)
        else:
            link.write_nowait(JOG_CANCEL)
        self.target = None
        self._publish()

    async def close(self) -> None:
        """Cancel any jog and close the port; safe to call more than once."""
        await self._teardown()
        await super().close()
