"""The read and slow lanes: bytes and requests below operator pass a few per loop turn; no e-stop waits behind them."""

from __future__ import annotations

import asyncio
from collections import OrderedDict, deque
from collections.abc import Callable
from typing import Protocol


class SlowLane:
    """At most ``per_turn`` requests pass per turn of the event loop; the rest wait their turn in arrival order.

    A request handler that does not await runs to its end in one go: 256 kept-alive low-privilege connections that
    ask at the same instant make one turn of ~256 handlers, and an e-stop that arrives meanwhile is read only after
    them. Through the lane each turn runs at most ``per_turn`` of them, and between turns the loop reads its sockets
    and runs whatever else is ready (the e-stop, the control loop's tick). Waiters are woken by one callback per
    turn, so a queue of n costs O(n), not a poll per waiter per turn.
    """

    def __init__(self, per_turn: int = 2) -> None:
        if per_turn < 1:
            raise ValueError("per_turn must be at least 1")
        self.per_turn = per_turn
        self._used = 0  # passes given in this turn
        self._waiters: deque[asyncio.Future[None]] = deque()
        self._armed = False
        self.waited = 0  # requests that had to wait a turn (diagnostics)

    def __len__(self) -> int:
        return len(self._waiters)

    async def enter(self) -> None:
        """Return when this request may run (at once while the turn has passes left and nobody waits)."""
        if self._used < self.per_turn and not self._waiters:
            self._used += 1
            self._arm()
            return
        future = asyncio.get_running_loop().create_future()
        self._waiters.append(future)
        self.waited += 1
        self._arm()
        await future

    def _arm(self) -> None:
        if not self._armed:
            self._armed = True
            asyncio.get_running_loop().call_soon(self._turn)

    def _turn(self) -> None:
        """A new turn of the loop: hand out its passes to the oldest waiters."""
        self._armed = False
        self._used = 0
        while self._waiters and self._used < self.per_turn:
            future = self._waiters.popleft()
            if not future.done():
                future.set_result(None)
                self._used += 1
        if self._waiters or self._used:
            self._arm()


class Deferred(Protocol):
    def read_deferred(self) -> None: ...  # parse the bytes that waited in the read lane


class ReadLane:
    """Connections whose bytes wait to be parsed: at most ``per_turn`` of them are parsed per turn of the event loop,
    oldest first.

    Reading and parsing a request and starting its handler's task costs the loop about as much as a light handler:
    256 kept-alive connections that ask at the same instant make one turn of 256 of those, however few of them the
    slow lane then lets into the app, and an e-stop read in that turn is answered only after them. A connection
    whose bytes are deferred (see ``connections.deferrable``) is paused (the kernel holds what it sends next) and
    queued here; each turn parses the oldest ``per_turn``, and between turns the loop reads its sockets and runs
    what is ready. ``schedule`` runs a callback in the next turn (the running loop's ``call_soon``).
    """

    def __init__(self, per_turn: int = 4, schedule: Callable[[Callable[[], None]], object] | None = None) -> None:
        if per_turn < 1:
            raise ValueError("per_turn must be at least 1")
        self.per_turn = per_turn
        self._schedule = schedule
        self._waiting: OrderedDict[Deferred, None] = OrderedDict()  # oldest first; O(1) removal of a closed one
        self._armed = False
        self.deferred = 0  # batches of bytes that waited a turn (diagnostics)
        self.most_waiting = 0

    def __len__(self) -> int:
        return len(self._waiting)

    def __contains__(self, conn: object) -> bool:
        return conn in self._waiting

    def defer(self, conn: Deferred) -> None:
        """Queue ``conn``: its ``read_deferred`` is called in a later turn (once, however often it is deferred)."""
        if conn in self._waiting:
            return
        self._waiting[conn] = None
        self.deferred += 1
        self.most_waiting = max(self.most_waiting, len(self._waiting))
        self._arm()

    def forget(self, conn: Deferred) -> None:
        """``conn`` closed: it no longer waits."""
        self._waiting.pop(conn, None)

    def turn(self) -> int:
        """One turn of the loop: parse the bytes of the oldest ``per_turn`` connections; returns how many."""
        self._armed = False
        done = 0
        while self._waiting and done < self.per_turn:
            conn, _ = self._waiting.popitem(last=False)
            conn.read_deferred()
            done += 1
        if self._waiting:
            self._arm()
        return done

    def _arm(self) -> None:
        if not self._armed:
            self._armed = True
            (self._schedule or asyncio.get_running_loop().call_soon)(self.turn)
