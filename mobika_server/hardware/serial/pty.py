"""Device emulators on pseudo-terminals: a stable symlinked port, byte I/O on the master, fault injection."""

from __future__ import annotations

import asyncio
import contextlib
import os
import shutil
import tempfile
import termios
import tty
from abc import ABC, abstractmethod
from collections.abc import Callable
from pathlib import Path

from ...clock import Clock

OnData = Callable[[bytes], None]


SPEEDS = {
    getattr(termios, f"B{b}"): b
    for b in (9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600)
    if hasattr(termios, f"B{b}")
}


def garble(data: bytes) -> bytes:
    """What a UART reads when the two ends disagree on the baud rate: framing errors, other bytes (deterministic)."""
    return bytes(((b * 167) ^ 0xA5) & 0xFF for b in data)


class PtyPort:
    """A pseudo-terminal posing as a serial device; :attr:`port` is a symlink that always names the current slave.

    Like a udev symlink (``/dev/mobika-base``), the name disappears on :meth:`vanish` and comes back, pointing at a
    fresh pty, on :meth:`reappear`. The master end keeps the slave open itself, so the device stays readable while
    no driver is attached. Writes never block: bytes the slave has no room for are dropped and counted, as a UART
    with nobody reading would lose them. The link lives in ``link_dir``, else in a directory of its own.
    """

    def __init__(self, name: str, on_data: OnData, link_dir: str | Path | None = None) -> None:
        self._own_dir = link_dir is None
        self._dir = Path(link_dir) if link_dir is not None else Path(tempfile.mkdtemp(prefix="mobika-pty-"))
        self.port = str(self._dir / name)
        self.bytes_out = 0
        self.dropped = 0
        self._on_data = on_data
        self._master: int | None = None
        self._slave: int | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._closed = False
        self._open()

    @property
    def present(self) -> bool:
        return self._master is not None

    def line_speed(self) -> int | None:
        """The baud rate the driver set on its end [bit/s], or None if unknown (pty speeds are only settings)."""
        if self._slave is None:
            return None
        try:
            ispeed = termios.tcgetattr(self._slave)[4]
        except termios.error:
            return None
        return SPEEDS.get(ispeed)

    def _open(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)
        os.set_blocking(master, False)
        self._master, self._slave = master, slave
        tmp = f"{self.port}.new"
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        os.symlink(os.ttyname(slave), tmp)
        os.replace(tmp, self.port)
        if self._loop is not None:
            self._loop.add_reader(master, self._readable)

    def attach(self, loop: asyncio.AbstractEventLoop) -> None:
        """Start delivering received bytes to ``on_data`` from ``loop`` (earlier bytes wait in the pty)."""
        if self._loop is None:
            self._loop = loop
            if self._master is not None:
                loop.add_reader(self._master, self._readable)

    def _readable(self) -> None:
        if self._master is None:
            return
        try:
            data = os.read(self._master, 4096)
        except BlockingIOError:
            return
        except OSError:  # the pty broke: as good as unplugged
            self.vanish()
            return
        if data:
            self._on_data(data)

    def write(self, data: bytes) -> int:
        """Send bytes to whoever reads the slave; returns how many fit (nothing while unplugged)."""
        view = memoryview(data)
        while view and self._master is not None:
            try:
                n = os.write(self._master, view)
            except BlockingIOError:
                self.dropped += len(view)
                break
            except OSError:
                self.vanish()
                break
            self.bytes_out += n
            view = view[n:]
        return len(data) - len(view)

    def vanish(self) -> None:
        """Unplug: stop reading, close both ends (an attached driver's reads fail) and remove the name."""
        master, slave = self._master, self._slave
        self._master = self._slave = None
        if master is not None:
            if self._loop is not None and not self._loop.is_closed():
                self._loop.remove_reader(master)
            os.close(master)
        if slave is not None:
            os.close(slave)
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.port)

    def reappear(self) -> bool:
        """Plug in again: a new pty under the same name; False if it was present already or is closed."""
        if self._master is not None or self._closed:
            return False
        self._open()
        return True

    def close(self) -> None:
        """Remove the pty for good (and the directory it made); safe to call more than once."""
        self._closed = True
        self.vanish()
        if self._own_dir:
            shutil.rmtree(self._dir, ignore_errors=True)


class PtyEmulator(ABC):
    """A device's firmware on a pty: bytes in via :meth:`receive`, periodic work in :meth:`tick`, faults on demand.

    The port exists from construction on; :meth:`run` boots the firmware and serves it until cancelled.
    """

    tick_period = 0.01  # [s] of robot time

    def __init__(self, clock: Clock, name: str, link_dir: str | Path | None = None) -> None:
        self.clock, self.name = clock, name
        self.pty = PtyPort(name, self._on_bytes, link_dir)
        self.silent = False

    @property
    def port(self) -> str:
        """The stable path a driver opens."""
        return self.pty.port

    @property
    def present(self) -> bool:
        """False between :meth:`vanish` and :meth:`reappear`."""
        return self.pty.present

    baudrate: int | None = None  # [bit/s] the device's own line speed; None = any

    def mismatched(self) -> bool:
        """True when the driver set a line speed other than the device's: each side then reads garbage."""
        speed = self.pty.line_speed()
        return self.baudrate is not None and speed is not None and speed != self.baudrate

    def _on_bytes(self, data: bytes) -> None:
        if not self.silent:
            self.receive(garble(data) if self.mismatched() else data)

    @abstractmethod
    def receive(self, data: bytes) -> None:
        """Bytes from the driver."""

    @abstractmethod
    def tick(self) -> None:
        """The firmware's periodic work, every ``tick_period`` whether plugged in or not."""

    @abstractmethod
    def boot(self) -> None:
        """Power-up or reset: the firmware starts from scratch."""

    def send(self, data: bytes) -> None:
        """A reply from the firmware (swallowed while silent, garbled at a wrong line speed)."""
        if not self.silent:
            self.pty.write(garble(data) if self.mismatched() else data)

    def inject(self, data: bytes) -> None:
        """Put raw bytes on the line towards the driver now (noise, a truncated frame, a forged reply)."""
        self.pty.write(data)

    def set_silent(self, silent: bool) -> None:
        """A dead link: nothing in, nothing out; the firmware itself keeps running."""
        self.silent = silent

    def vanish(self) -> None:
        """Unplug the device: the pty closes and the port name disappears."""
        self.pty.vanish()

    def reappear(self) -> None:
        """Plug it in again: a new pty under the same name, the firmware freshly booted (nothing once closed)."""
        if self.pty.reappear():
            self.boot()

    async def run(self) -> None:
        """Boot, then serve the pty until cancelled."""
        self.pty.attach(asyncio.get_running_loop())
        self.boot()
        while True:
            self.tick()
            await self.clock.sleep(self.tick_period)

    def close(self) -> None:
        """Remove the port for good; safe to call more than once."""
        self.pty.close()
