"""Reading an MCAP file record by record up to the first damage: a killed recording yields its complete chunks."""

from __future__ import annotations

import io
import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import zstandard
from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, DataEnd, Footer, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from .recording_check import MAGIC, is_finished

__all__ = ["MAGIC", "ScanReport", "is_finished", "scan_file", "scan_messages"]

PREFIX = struct.Struct("<BQ")  # opcode, record length


@dataclass(slots=True)
class ScanReport:
    """How much of a file was read: complete (footer reached) or up to the first damage, and what was ignored."""

    path: str
    size: int = 0
    used_bytes: int = 0  # up to the end of the last complete record
    messages: int = 0
    counts: dict[str, int] = field(default_factory=dict)
    first_ns: int | None = None
    last_ns: int | None = None
    complete: bool = False
    damage: str | None = None  # why reading stopped before the footer

    @property
    def ignored_bytes(self) -> int:
        return self.size - self.used_bytes

    @property
    def seconds(self) -> float:
        return 0.0 if self.first_ns is None or self.last_ns is None else (self.last_ns - self.first_ns) / 1e9

    def as_dict(self) -> dict[str, Any]:
        return {
            "path": self.path, "complete": self.complete, "messages": self.messages, "counts": dict(self.counts),
            "seconds": round(self.seconds, 3), "bytes": self.size, "bytes_used": self.used_bytes,
            "bytes_ignored": self.ignored_bytes, "damage": self.damage,
        }

    def sentence(self) -> str:
        """One line for a person: what is usable and what is not."""
        if self.complete:
            return f"{self.path}: complete, {self.messages} messages over {self.seconds:.1f} s"
        return (
            f"{self.path}: interrupted recording ({self.damage}); usable: {self.messages} messages over "
            f"{self.seconds:.1f} s, {self.used_bytes} of {self.size} bytes ({self.ignored_bytes} bytes ignored)"
        )


class NotMcap(McapError):
    """The file does not start with the MCAP magic: nothing in it can be recovered."""


def scan_messages(path: str | os.PathLike[str], report: ScanReport) -> Iterator[tuple[str, Message]]:
    """Yield (topic, message) of every complete record in file order, filling ``report`` as it goes; stops at the
    footer or at the first record that is cut off, has opcode 0, fails to parse or fails its CRC. OSError and
    :class:`NotMcap` propagate; damage after the magic does not."""
    p = Path(path)
    with open(p, "rb") as fh:
        report.size = os.fstat(fh.fileno()).st_size
        if fh.read(len(MAGIC)) != MAGIC:
            raise NotMcap(f"{p} is not an MCAP file (no MCAP magic at its start)")
        offset = report.used_bytes = len(MAGIC)
        topics: dict[int, str] = {}
        while True:
            head = fh.read(PREFIX.size)
            if len(head) < PREFIX.size:
                report.damage = "ends without a footer" if not head else f"cut off in a record header at byte {offset}"
                return
            opcode, length = PREFIX.unpack(head)
            end = offset + PREFIX.size + length
            if opcode == 0 or end > report.size:
                report.damage = (f"record at byte {offset} (opcode {opcode}, {length} bytes) is "
                                 f"{'invalid' if opcode == 0 else 'cut off'}")
                return
            body = fh.read(length)
            try:
                records = _records(head + body)
            except (McapError, ValueError, struct.error, RuntimeError, zstandard.ZstdError) as err:
                report.damage = f"record at byte {offset} is damaged ({type(err).__name__}: {err})"
                return
            for record in records:
                if isinstance(record, Channel):
                    topics[record.id] = record.topic
                elif isinstance(record, Message) and record.channel_id in topics:
                    _count(report, topics[record.channel_id], record)
                    yield topics[record.channel_id], record
            offset = report.used_bytes = end
            if any(isinstance(r, (DataEnd, Footer)) for r in records):
                report.complete = True  # the summary after the data section is not needed to read the messages
                report.used_bytes = report.size
                return


def _records(raw: bytes) -> list[Any]:
    """The records of one complete top-level record (a chunk is opened and its CRC checked)."""
    reader = StreamReader(io.BytesIO(raw), skip_magic=True, emit_chunks=True, validate_crcs=True)
    record = next(iter(reader.records), None)
    if isinstance(record, Chunk):
        return breakup_chunk(record, validate_crc=True)
    return [] if record is None else [record]


def _count(report: ScanReport, topic: str, msg: Message) -> None:
    report.messages += 1
    report.counts[topic] = report.counts.get(topic, 0) + 1
    report.first_ns = msg.log_time if report.first_ns is None else min(report.first_ns, msg.log_time)
    report.last_ns = msg.log_time if report.last_ns is None else max(report.last_ns, msg.log_time)


def scan_file(path: str | os.PathLike[str]) -> ScanReport:
    """Count what a file holds without keeping the messages (the start-up check of interrupted recordings)."""
    report = ScanReport(str(path))
    for _ in scan_messages(path, report):
        pass
    return report
