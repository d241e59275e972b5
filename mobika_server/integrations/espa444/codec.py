"""ESPA 4.4.4 (ISO 1745 basic mode) on the wire, pure: control sequences, data blocks with BCC, parity, a stream decoder.

A data block is ``SOH <header> STX <records> ETX <BCC>``; records are ``<id> US <data>`` separated by RS; the BCC
is the XOR of every byte after SOH up to and including ETX. Control sequences: ``<address> ENQ`` (poll / select),
``ACK``, ``[<code>] NAK``, ``EOT``. Characters are 7-bit (ISO 646), sent 7E1: on the wire that is an 8N1 frame
whose eighth bit is the even parity bit, so the parity is added and checked here and the port runs 8N1.
"""

from __future__ import annotations

import unicodedata
from dataclasses import dataclass, field
from enum import IntEnum

SOH, STX, ETX, EOT, ENQ, ACK, NAK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x15
US, RS = 0x1F, 0x1E
MAX_BLOCK = 512  # [bytes] between SOH and ETX; longer is line noise


class Header(IntEnum):
    CALL_TO_PAGER = 1
    STATUS_INFORMATION = 2
    STATUS_REQUEST = 3
    CALL_SUBSCRIBER_LINE = 4


class Record(IntEnum):
    CALL_ADDRESS = 1
    DISPLAY_MESSAGE = 2
    BEEP_CODING = 3
    CALL_TYPE = 4
    NUMBER_OF_TRANSMISSIONS = 5
    PRIORITY = 6
    CALL_STATUS = 7
    SUBSCRIBER_STATUS = 8


class NakCode(IntEnum):
    """Prefix of a NAK: why the receiver refused a block."""

    TRANSMISSION_ERROR = 1  # corrupt characters or BCC
    UNKNOWN_HEADER = 2
    INVALID_DATA = 3


class CodecError(ValueError):
    """A block or text that ESPA 4.4.4 cannot carry."""


_FOLD = {"ä": "ae", "ö": "oe", "ü": "ue", "Ä": "Ae", "Ö": "Oe", "Ü": "Ue", "ß": "ss"}


def to_iso646(text: str, limit: int) -> str:
    """Display text as the pagers show it: 7-bit printable, umlauts spelled out, accents dropped, at most ``limit``."""
    out = []
    for ch in text:
        ch = _FOLD.get(ch, ch)
        ch = unicodedata.normalize("NFKD", ch).encode("ascii", "ignore").decode()
        out.append("".join(c if 0x20 <= ord(c) <= 0x7E else " " for c in ch))
    return " ".join("".join(out).split())[:limit]


def add_parity(data: bytes) -> bytes:
    """7-bit characters with their even parity bit as bit 7 (7E1 sent through an 8N1 port)."""
    return bytes(b | 0x80 if (b & 0x7F).bit_count() % 2 else b & 0x7F for b in data)


def strip_parity(data: bytes) -> tuple[bytes, int]:
    """(7-bit characters, parity errors) of received 8N1 bytes; a character with bad parity becomes NUL, which
    fails the block it is in (BCC) or is dropped as noise."""
    out, errors = bytearray(), 0
    for b in data:
        if b.bit_count() % 2:
            out.append(0)
            errors += 1
        else:
            out.append(b & 0x7F)
    return bytes(out), errors


def bcc(data: bytes) -> int:
    """Block check character: XOR of ``data`` (everything after SOH through ETX)."""
    value = 0
    for b in data:
        value ^= b
    return value


def encode_block(header: int, records: list[tuple[int, str]]) -> bytes:
    """``SOH header STX 1 US .. RS 2 US .. ETX BCC``; record data must be 7-bit printable."""
    if not 1 <= header <= 9:
        raise CodecError(f"header {header} is not a digit 1..9")
    parts = []
    for rid, value in records:
        if not 1 <= rid <= 9:
            raise CodecError(f"record id {rid} is not a digit 1..9")
        if any(not 0x20 <= ord(c) <= 0x7E for c in value):
            raise CodecError(f"record {rid}: {value!r} has characters outside 7-bit printable ISO 646")
        parts.append(f"{rid}\x1f{value}")
    body = f"{header}\x02" + "\x1e".join(parts) + "\x03"
    raw = body.encode("ascii")
    if len(raw) > MAX_BLOCK:
        raise CodecError(f"block of {len(raw)} bytes is longer than {MAX_BLOCK}")
    return bytes([SOH]) + raw + bytes([bcc(raw)])


def call_to_pager(address: str, message: str, beep: int | None = None, call_type: int | None = None,
                  transmissions: int | None = None, priority: int | None = None) -> bytes:
    """A Call to Pager block (header 1): records 1 (call address), 2 (display message), 3-6 if given."""
    records = [(Record.CALL_ADDRESS, address), (Record.DISPLAY_MESSAGE, message)]
    for rid, value in ((Record.BEEP_CODING, beep), (Record.CALL_TYPE, call_type),
                       (Record.NUMBER_OF_TRANSMISSIONS, transmissions), (Record.PRIORITY, priority)):
        if value is not None:
            records.append((rid, str(value)))
    return encode_block(Header.CALL_TO_PAGER, records)


def enq(address: str) -> bytes:
    """``<address> ENQ``: a poll (to a slave) or a select (by the temporary master)."""
    if len(address) != 1 or not address.isalnum() or not address.isascii():
        raise CodecError(f"station address {address!r} is not one character")
    return address.encode() + bytes([ENQ])


def nak(code: NakCode | None = None) -> bytes:
    return (b"" if code is None else str(int(code)).encode()) + bytes([NAK])


@dataclass(frozen=True)
class Control:
    """A control sequence: kind 'enq' (with the address), 'ack', 'nak' (with the code, if any) or 'eot'."""

    kind: str
    prefix: str | None = None


@dataclass(frozen=True)
class Block:
    """A received data block; ``error`` says why it is unusable (bad BCC, malformed), else records by id."""

    header: str
    records: dict[int, str] = field(default_factory=dict)
    error: str | None = None

    @property
    def nak_code(self) -> NakCode | None:
        """How a receiver answers this block (None: ACK)."""
        if self.error is not None:
            return NakCode.TRANSMISSION_ERROR
        if not self.header.isdigit() or int(self.header) not in set(Header):
            return NakCode.UNKNOWN_HEADER
        if int(self.header) == Header.CALL_TO_PAGER and Record.CALL_ADDRESS not in self.records:
            return NakCode.INVALID_DATA
        return None


def parse_block(body: bytes, check: int) -> Block:
    """A block from the bytes between SOH and ETX (inclusive of ETX) and the BCC that followed."""
    if bcc(body) != check:
        return Block("", error=f"BCC {check:#04x} does not match {bcc(body):#04x}")
    text = body[:-1].decode("ascii", "replace")
    if "\x02" not in text:
        return Block("", error="no STX in block")
    header, data = text.split("\x02", 1)
    records: dict[int, str] = {}
    for part in data.split("\x1e") if data else []:
        rid, sep, value = part.partition("\x1f")
        if not sep or not rid.isdigit():
            return Block(header, error=f"malformed record {part[:20]!r}")
        records[int(rid)] = value
    return Block(header, records)


class Decoder:
    """Splits received bytes into control sequences and data blocks; noise between them is counted and dropped."""

    def __init__(self) -> None:
        self._prefix: str | None = None
        self._block: bytearray | None = None
        self._await_bcc = False
        self.noise = 0  # [bytes] dropped

    def feed(self, data: bytes) -> list[Control | Block]:
        out: list[Control | Block] = []
        for b in data:
            if self._await_bcc:
                out.append(parse_block(bytes(self._block), b))
                self._block, self._await_bcc = None, False
            elif self._block is not None:
                self._block.append(b)
                if b == ETX:
                    self._await_bcc = True
                elif len(self._block) > MAX_BLOCK:
                    self.noise += len(self._block)
                    self._block = None
                    out.append(Block("", error="block too long"))
            elif b == SOH:
                self._block, self._prefix = bytearray(), None
            elif b in (ENQ, ACK, NAK, EOT):
                kind = {ENQ: "enq", ACK: "ack", NAK: "nak", EOT: "eot"}[b]
                out.append(Control(kind, self._prefix))
                self._prefix = None
            elif 0x20 < b <= 0x7E:
                if self._prefix is not None:
                    self.noise += 1
                self._prefix = chr(b)
            else:
                self.noise += 1
                self._prefix = None
        return out
