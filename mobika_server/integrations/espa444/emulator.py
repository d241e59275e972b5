"""A paging system (ESPA 4.4.4 slave) on a pty: answers polls, accepts calls when selected, refuses bad blocks."""

from __future__ import annotations

from pathlib import Path

from ...clock import Clock
from ...hardware.serial.pty import PtyEmulator
from .codec import (
    ACK,
    EOT,
    Block,
    Control,
    Decoder,
    Header,
    NakCode,
    add_parity,
    enq,
    nak,
    strip_parity,
)


class PagingSystemEmulator(PtyEmulator):
    """Station ``address`` of an ESPA 4.4.4 line whose control station is ``control``.

    ``<address> ENQ`` alone is a poll: EOT when it has nothing, else it selects the control station
    (``<control> ENQ``) to send the first block of :attr:`outbox`. ``<control> ENQ <address> ENQ`` selects it as
    slave: ACK (NAK while :attr:`busy`), then each block is answered ACK, or ``<code> NAK`` (BCC error, unknown
    header, no call address; also the next :attr:`nak_next` blocks as transmission errors) until EOT.
    """

    def __init__(
        self, clock: Clock, address: str = "2", control: str = "1", name: str = "mobika-pager",
        link_dir: str | Path | None = None,
    ) -> None:
        super().__init__(clock, name, link_dir)
        self.address, self.control = address, control
        self.calls: list[dict[int, str]] = []  # records of every accepted Call to Pager block
        self.outbox: list[bytes] = []  # blocks to send to the control station when polled
        self.sent: list[bytes] = []
        self.busy = False
        self.nak_next = 0
        self.polls = 0
        self.naks = 0
        self.parity_errors = 0
        self.boot()

    def boot(self) -> None:
        self.decoder = Decoder()
        self.state = "idle"

    def tick(self) -> None:
        """Nothing periodic: the paging system only ever answers."""

    def receive(self, data: bytes) -> None:
        chars, errors = strip_parity(data)
        self.parity_errors += errors
        for event in self.decoder.feed(chars):
            self._handle(event)

    def _reply(self, data: bytes) -> None:
        """Answer in 7E1: the parity bit rides as the eighth bit of each byte."""
        self.send(add_parity(data))

    def _handle(self, ev: Control | Block) -> None:
        if isinstance(ev, Control) and ev.kind == "eot":
            self.state = "idle"
            return
        handler = getattr(self, f"_{self.state}")
        handler(ev)

    def _idle(self, ev: Control | Block) -> None:
        if isinstance(ev, Control) and ev.kind == "enq" and ev.prefix == self.control:
            self.state = "master_selecting"  # the control station polled itself: it is the temporary master
        elif isinstance(ev, Control) and ev.kind == "enq" and ev.prefix == self.address:
            self.polls += 1
            if self.outbox:
                self._reply(enq(self.control))
                self.state = "offering"
            else:
                self._reply(bytes([EOT]))

    def _master_selecting(self, ev: Control | Block) -> None:
        if isinstance(ev, Control) and ev.kind == "enq" and ev.prefix == self.address:
            if self.busy:
                self._reply(nak())
                self.state = "idle"
            else:
                self._reply(bytes([ACK]))
                self.state = "slave"
        else:
            self.state = "idle"  # another station was selected

    def _slave(self, ev: Control | Block) -> None:
        if not isinstance(ev, Block):
            return
        code = ev.nak_code
        if code is None and self.nak_next > 0:
            self.nak_next -= 1
            code = NakCode.TRANSMISSION_ERROR
        if code is not None:
            self.naks += 1
            self._reply(nak(code))
            return
        if int(ev.header) == Header.CALL_TO_PAGER:
            self.calls.append(dict(ev.records))
        self._reply(bytes([ACK]))

    def _offering(self, ev: Control | Block) -> None:
        if isinstance(ev, Control) and ev.kind == "ack":
            self._reply(self.outbox[0])
            self.state = "sending"
        else:
            self.state = "idle"

    def _sending(self, ev: Control | Block) -> None:
        if isinstance(ev, Control) and ev.kind == "ack":
            self.sent.append(self.outbox.pop(0))
            self._reply(bytes([EOT]))
            self.state = "idle"
        elif isinstance(ev, Control) and ev.kind == "nak":
            self._reply(self.outbox[0])
