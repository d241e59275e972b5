"""The ESPA 4.4.4 driver: this robot is the control station of a point-to-point line to a paging system."""

from __future__ import annotations

import asyncio
import time
from collections import deque

from ...errors import DeviceError
from ...hardware.serial.link import SerialLink
from .codec import ACK, EOT, Block, Control, Decoder, add_parity, enq, nak, strip_parity
from .config import EspaTarget


class EspaError(DeviceError):
    """The paging system did not take a call (no answer, NAK, busy) or the port failed."""


def _describe(reply: Control | Block | None) -> str:
    if reply is None:
        return "no answer"
    if isinstance(reply, Block):
        return f"a data block ({reply.error or 'header ' + reply.header}) out of turn"
    return f"{reply.prefix or ''}{reply.kind.upper()}"


class EspaDriver:
    """Owns the port. A call: ``<own> ENQ <pager> ENQ`` (take the master role, select the pager) → ACK → the block
    → ACK (a NAK or no answer: the block again, ``attempts`` times) → EOT. A poll: ``<pager> ENQ`` → EOT, or the
    pager selects us (``<own> ENQ``) → ACK → its block → ACK → EOT."""

    def __init__(self, cfg: EspaTarget, name: str = "espa444") -> None:
        self.cfg = cfg
        self.link = SerialLink(name)
        self._decoder = Decoder()
        self._events: deque[Control | Block] = deque()
        self._lock = asyncio.Lock()
        self.received: list[Block] = []  # blocks the paging system sent us (status information)
        self.calls = 0
        self.retransmissions = 0
        self.last_answer_s: float | None = None  # [s] wall time from the block to its ACK
        self.parity_errors = 0

    async def open(self) -> None:
        await self.link.open(self.cfg.port, self.cfg.baudrate)
        self._events.clear()
        self._decoder = Decoder()

    async def close(self) -> None:
        await self.link.close()

    async def _ensure_open(self) -> None:
        if not self.link.is_open:
            await self.open()

    async def _next(self, timeout: float) -> Control | Block | None:
        """The next control sequence or block from the pager within ``timeout`` [s], or None."""
        loop = asyncio.get_running_loop()
        end = loop.time() + timeout
        while not self._events:
            left = end - loop.time()
            if left <= 0:
                return None
            data, errors = strip_parity(await self.link.read(left))
            self.parity_errors += errors
            self._events.extend(self._decoder.feed(data))
        return self._events.popleft()

    async def _send(self, data: bytes) -> None:
        await self.link.write(add_parity(data))

    async def _start(self) -> None:
        """A fresh transaction: what arrived before is stale."""
        self._events.clear()
        self.link.discard_input()

    async def call(self, block: bytes) -> int:
        """Deliver one Call to Pager block; returns the transmissions it took, raises EspaError if refused."""
        c = self.cfg
        async with self._lock:
            await self._ensure_open()
            last = "no answer"
            for _ in range(c.attempts):
                await self._start()
                await self._send(enq(c.own_address) + enq(c.pager_address))
                reply = await self._next(c.answer_timeout)
                if not (isinstance(reply, Control) and reply.kind == "ack"):
                    last = f"select answered {_describe(reply)}"
                    await self._send(bytes([EOT]))
                    continue
                for n in range(1, c.attempts + 1):
                    t0 = time.perf_counter()
                    await self._send(block)
                    reply = await self._next(c.answer_timeout)
                    if isinstance(reply, Control) and reply.kind == "ack":
                        self.last_answer_s = time.perf_counter() - t0
                        await self._send(bytes([EOT]))
                        self.calls += 1
                        return n
                    self.retransmissions += 1
                    last = f"block answered {_describe(reply)}"
                await self._send(bytes([EOT]))
                break
            raise EspaError(f"{self.link.name} on {c.port}: the paging system did not take the call: {last}")

    async def poll(self) -> Block | None:
        """Poll the paging system (also the link check); returns the block it sent, if it had one."""
        c = self.cfg
        async with self._lock:
            await self._ensure_open()
            await self._start()
            await self._send(enq(c.pager_address))
            reply = await self._next(c.answer_timeout)
            if isinstance(reply, Control) and reply.kind == "eot":
                return None
            if not (isinstance(reply, Control) and reply.kind == "enq" and reply.prefix == c.own_address):
                raise EspaError(f"{self.link.name} on {c.port}: poll answered {_describe(reply)}")
            await self._send(bytes([ACK]))
            block = await self._next(c.answer_timeout)
            if not isinstance(block, Block):
                raise EspaError(f"{self.link.name} on {c.port}: expected a block, got {_describe(block)}")
            code = block.nak_code
            await self._send(nak(code) if code is not None else bytes([ACK]))
            end = await self._next(c.answer_timeout)
            if not (isinstance(end, Control) and end.kind == "eot"):
                await self._send(bytes([EOT]))
            if code is not None:
                return None
            self.received.append(block)
            return block
