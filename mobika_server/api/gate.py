"""Refusals at accept: a full table's surplus connections are held, then reset, before asyncio builds anything."""

from __future__ import annotations

import asyncio
import socket
import struct
from collections import deque
from typing import Protocol

# [s] a refused connection is held this long (no transport, no reads: one file) before it is reset: a flood
# whose clients reconnect as soon as they are closed then asks again at most once per hold, not as fast as it can
REFUSED_HOLD = 2.0
REFUSALS_PER_ACCEPT = 64  # [connections] refused in one accept() at most (the loop's turn goes on after them)
_RESET = struct.pack("ii", 1, 0)  # SO_LINGER on, 0 s: close() sends RST and frees the socket at once


class Admission(Protocol):
    def admissible(self, addr: str) -> bool: ...  # whether a new connection from addr may get a transport


def reset(sock: socket.socket) -> None:
    """Close ``sock`` with a reset: no FIN handshake, no TIME_WAIT, nothing left in the kernel."""
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, _RESET)
    except OSError:
        pass
    sock.close()


class AcceptGate:
    """What a listening socket does with the connections ``admission`` refuses: each is held without a transport
    for ``hold`` seconds (at most ``most_held`` at once, one open file each), then reset; beyond ``most_held`` it
    is reset at once. Its client learns nothing until then, so a flood that reconnects whatever is closed comes
    back once per hold instead of in a tight loop, and each refusal costs the loop an ``accept`` and a ``close``."""

    def __init__(self, admission: Admission, most_held: int, hold: float = REFUSED_HOLD) -> None:
        if most_held < 0 or hold < 0:
            raise ValueError("most_held and hold must not be negative")
        self.admission = admission
        self.most_held = most_held
        self.hold = hold
        self._held: deque[tuple[float, socket.socket]] = deque()  # oldest first
        self._timer: asyncio.TimerHandle | None = None
        self.refused = 0  # connections refused at accept (diagnostics)
        self.reset_at_once = 0  # of them, reset without being held (the hold was full)

    def __len__(self) -> int:
        return len(self._held)

    def refuse(self, sock: socket.socket) -> None:
        self.refused += 1
        if len(self._held) >= self.most_held or self.hold == 0:
            self.reset_at_once += 1
            reset(sock)
            return
        loop = asyncio.get_running_loop()
        self._held.append((loop.time() + self.hold, sock))
        if self._timer is None:
            self._timer = loop.call_at(self._held[0][0], self._expire)

    def _expire(self) -> None:
        self._timer = None
        loop = asyncio.get_running_loop()
        now = loop.time()
        while self._held and self._held[0][0] <= now:
            reset(self._held.popleft()[1])
        if self._held:
            self._timer = loop.call_at(self._held[0][0], self._expire)

    def close(self) -> None:
        """Reset every held connection (at shutdown)."""
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
        while self._held:
            reset(self._held.popleft()[1])

    def stats(self) -> dict[str, int]:
        return {"refused_at_accept": self.refused, "held": len(self._held), "reset_at_once": self.reset_at_once}


class GatedSocket(socket.socket):
    """A listening socket whose ``accept`` passes only connections the gate's admission allows: asyncio calls it
    in its accept loop and builds a transport and a protocol for what it returns; the others never reach asyncio."""

    gate: AcceptGate
    _kind: tuple[int, int, int]  # family, type, proto as plain numbers (the properties convert them each time)

    @classmethod
    def wrap(cls, listening: socket.socket, gate: AcceptGate) -> GatedSocket:
        """Take over ``listening`` (it must not be used afterwards)."""
        kind = (int(listening.family), int(listening.type), listening.proto)
        sock = cls(*kind, fileno=listening.detach())
        sock.gate = gate
        sock._kind = kind
        return sock

    def accept(self) -> tuple[socket.socket, object]:
        for _ in range(REFUSALS_PER_ACCEPT):
            fd, addr = self._accept()  # BlockingIOError when the kernel's queue is empty: asyncio's loop ends
            conn = socket.socket(*self._kind, fileno=fd)
            host = addr[0] if isinstance(addr, tuple) else "local"
            if self.gate.admission.admissible(host):
                return conn, addr
            self.gate.refuse(conn)
        raise BlockingIOError("refused a batch of connections at accept")
