"""The daemon's side of the drive watchdog process: heartbeats, supervision, stall accounting, a bounded stop."""

from __future__ import annotations

import asyncio
import logging
import mmap
import os
import subprocess
import sys
import time
from collections.abc import Callable
from typing import Any

from ..errors import MobikaError
from ..hardware.interfaces import PortStop
from . import drive_watchdog as shm
from .drive_watchdog import Args, argv

log = logging.getLogger(__name__)

STOP_TIMEOUT = 0.5  # [s] the watchdog process gets to exit after "q" before it is killed


class WatchdogDied(MobikaError):
    """The watchdog process exited while the daemon runs (the supervisor starts a new one)."""


def child_command(args: Args) -> list[str]:
    """The watchdog process's command line: the interpreter on the module's file, isolated, without site (fast)."""
    return [sys.executable, "-I", "-S", shm.__file__, *argv(args)]


async def _exit_of(proc: subprocess.Popen[bytes], poll: float) -> None:
    """Return once ``proc`` has exited (reaped): woken by its pidfd where the kernel has them, else polling every
    ``poll`` [s]."""
    try:
        fd = os.pidfd_open(proc.pid)
    except (AttributeError, OSError):  # no pidfd here (not Linux >= 5.3), or the process is gone already
        fd = None
    if fd is not None:
        loop = asyncio.get_running_loop()
        exited = loop.create_future()
        loop.add_reader(fd, lambda: exited.done() or exited.set_result(None))
        try:
            await exited
        finally:
            loop.remove_reader(fd)
            os.close(fd)
    while proc.poll() is None:
        await asyncio.sleep(poll)


class ProcessWatchdog:
    """Stops the drive from another process once the control loop has not ticked for ``timeout`` [s].

    The control loop calls :meth:`tick` every period: a counter and a CLOCK_MONOTONIC time in a shared memory block
    (a memfd) that the watchdog process polls every ``timeout / 5`` with its own interpreter, so a worker thread
    that holds this process's GIL for seconds cannot hold it back. On a stall it writes ``stop.data`` to
    ``stop.port`` through a descriptor of its own (``stop`` None: the drive is in this process and stands still with
    it). It counts stalls in the block, read back by :meth:`diagnostics`. :meth:`run` is the supervised task: it
    starts the process and raises :class:`WatchdogDied` when it exits; :meth:`armed` is False until a watchdog
    process is polling, and the control loop commands zero meanwhile. The process exits on "q" from :meth:`stop`,
    and on EOF of its pipe or a new parent pid (the daemon died: it writes the stop first).
    """

    def __init__(self, timeout: float, stop: PortStop | None, clock: Callable[[], float] = time.monotonic) -> None:
        self.timeout, self.stop_cmd, self._clock = timeout, stop, clock
        self._fd = os.memfd_create("mobika-drive-watchdog")
        os.ftruncate(self._fd, shm.SIZE)
        self._buf = mmap.mmap(self._fd, shm.SIZE)
        self._proc: subprocess.Popen[bytes] | None = None
        self._pipe_w: int | None = None
        self._alive_seen = 0
        self._alive_at = -1e9
        self.starts = 0
        self.last_exit: int | None = None
        self._final: dict[str, Any] | None = None
        self._replies_final = 0
        self._stalls_logged = 0
        self.tick()

    def tick(self) -> None:
        """A heartbeat (time first: the watchdog reads it after seeing the counter change)."""
        if self._final is not None:
            return
        b = self._buf
        shm.write(b, "beat_time", self._clock())
        shm.add(b, "beat")
        stalls = shm.read(b, "stalls")
        if stalls != self._stalls_logged and not shm.read(b, "stalled_now"):
            self._stalls_logged = stalls
            done = "the watchdog process stopped the drive" if self.stop_cmd else "the drive in it stood still"
            log.error("control loop stalled for %.2f s: %s", shm.read(b, "last_duration"), done)

    def replies_drawn(self) -> int:
        """CRs the watchdog wrote to the port so far (each draws a reply line the serial driver must discard)."""
        if self._final is not None:
            return self._replies_final
        return int(shm.read(self._buf, "stop_crs"))

    def _spawn(self) -> None:
        pipe_r, self._pipe_w = os.pipe()
        stop = self.stop_cmd
        args = Args(self.timeout, self._fd, pipe_r, stop.port if stop else None, stop.data if stop else b"")
        self.tick()
        try:
            self._proc = subprocess.Popen(
                child_command(args), pass_fds=(self._fd, pipe_r), stdin=subprocess.DEVNULL, close_fds=True
            )
        finally:
            os.close(pipe_r)
        self.starts += 1

    def armed(self) -> bool:
        """True while a watchdog process runs and polled within the timeout (checked by the daemon's clock)."""
        proc = self._proc
        if proc is None or self._final is not None or proc.poll() is not None:
            return False
        alive = shm.read(self._buf, "alive")
        now = self._clock()
        if alive != self._alive_seen:
            self._alive_seen, self._alive_at = alive, now
        return now - self._alive_at <= self.timeout

    async def run(self) -> None:
        """Start the watchdog process and watch it; raises WatchdogDied when it exits (for the supervisor)."""
        self._spawn()
        proc = self._proc
        await _exit_of(proc, self.timeout / 5)
        self.last_exit = proc.returncode
        self._close_pipe()
        log.error("the drive watchdog process exited (code %s): the drive is held at zero until it runs again",
                  proc.returncode)
        raise WatchdogDied(f"the drive watchdog process exited with code {proc.returncode}")

    def _close_pipe(self) -> None:
        if self._pipe_w is not None:
            os.close(self._pipe_w)
            self._pipe_w = None

    async def stop(self) -> None:
        """Ask the process to exit (bounded: killed after STOP_TIMEOUT), then release the shared block."""
        proc = self._proc
        if proc is not None and proc.poll() is None:
            try:
                os.write(self._pipe_w, b"q")
            except OSError:
                proc.kill()
            try:
                await asyncio.to_thread(proc.wait, STOP_TIMEOUT)
            except subprocess.TimeoutExpired:
                proc.kill()
                await asyncio.to_thread(proc.wait, STOP_TIMEOUT)
        self._close_pipe()
        self._proc = None

    def close(self) -> None:
        """Release the shared block (after :meth:`stop`); :meth:`diagnostics` keeps answering with the last figures."""
        if self._final is None:
            self._replies_final = self.replies_drawn()
            self._final = self.diagnostics()
            self._buf.close()
            os.close(self._fd)

    @property
    def pid(self) -> int | None:
        return None if self._proc is None else self._proc.pid

    def diagnostics(self) -> dict[str, Any]:
        if self._final is not None:
            return {**self._final, "running": False, "pid": None}
        b = self._buf
        ended = shm.read(b, "last_ended")
        return {
            "timeout": self.timeout,
            "process": "ros_arduino_bridge port" if self.stop_cmd else "in-process drive (auto-stop on resume)",
            "port": self.stop_cmd.port if self.stop_cmd else None,
            "running": self.armed(),
            "pid": self.pid,
            "starts": self.starts,
            "restarts": max(0, self.starts - 1),
            "last_exit": self.last_exit,
            "stalled_now": bool(shm.read(b, "stalled_now")),
            "stalls": int(shm.read(b, "stalls")),
            "longest_stall": round(shm.read(b, "longest"), 3),
            "last_stall": None if not ended else {
                "detected_after": round(shm.read(b, "last_detected_after"), 3),
                "duration": round(shm.read(b, "last_duration"), 3),
                "ended": ended,
            },
            "zero_errors": int(shm.read(b, "zero_errors")),
            "scheduling": shm.SCHED_NAMES[int(shm.read(b, "sched"))],
        }
