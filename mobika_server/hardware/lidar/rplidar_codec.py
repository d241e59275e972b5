"""Slamtec RPLIDAR (A1/A2 legacy protocol) wire format: requests, response descriptors, payloads, scan nodes."""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

SYNC = 0xA5
DESCRIPTOR_SYNC = b"\xa5\x5a"
CMDFLAG_HAS_PAYLOAD = 0x80

CMD_STOP = 0x25
CMD_RESET = 0x40
CMD_SCAN = 0x20
CMD_FORCE_SCAN = 0x21
CMD_GET_INFO = 0x50
CMD_GET_HEALTH = 0x52
CMD_GET_SAMPLERATE = 0x59

TYPE_INFO = 0x04
TYPE_HEALTH = 0x06
TYPE_SAMPLERATE = 0x15
TYPE_MEASUREMENT = 0x81

MODE_SINGLE = 0
MODE_MULTI = 1

HEALTH_GOOD = 0
HEALTH_WARNING = 1
HEALTH_ERROR = 2
HEALTH_NAMES = {HEALTH_GOOD: "good", HEALTH_WARNING: "warning", HEALTH_ERROR: "error"}

NODE_SIZE = 5
DESCRIPTOR_SIZE = 7
ANGLE_Q6_FULL = 360 * 64  # angle_q6 of a full turn; valid angles are below it
_LENGTH_MASK = 0x3FFFFFFF


def encode_request(cmd: int, payload: bytes = b"") -> bytes:
    """A request: ``A5 cmd`` or, with a payload, ``A5 cmd|0x80 size payload checksum`` (XOR of all bytes)."""
    if not payload:
        return bytes((SYNC, cmd))
    if len(payload) > 255:
        raise ValueError("payload longer than 255 bytes")
    head = bytes((SYNC, cmd | CMDFLAG_HAS_PAYLOAD, len(payload))) + payload
    checksum = 0
    for b in head:
        checksum ^= b
    return head + bytes((checksum,))


@dataclass(frozen=True, slots=True)
class Request:
    """A decoded request (emulator side): command byte and payload."""

    cmd: int
    payload: bytes = b""


class RequestParser:
    """Host-to-device byte stream to requests; bytes before a sync byte and bad checksums are counted and dropped."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self.errors = 0

    def feed(self, data: bytes) -> list[Request]:
        self._buf += data
        out: list[Request] = []
        buf = self._buf
        while buf:
            start = buf.find(SYNC)
            if start < 0:
                self.errors += 1
                buf.clear()
                break
            if start:
                self.errors += 1
                del buf[:start]
            if len(buf) < 2:
                break
            cmd = buf[1]
            if not cmd & CMDFLAG_HAS_PAYLOAD:
                out.append(Request(cmd))
                del buf[:2]
                continue
            if len(buf) < 3 or len(buf) < 4 + buf[2]:
                break
            size = buf[2]
            frame = bytes(buf[: 4 + size])
            checksum = 0
            for b in frame[:-1]:
                checksum ^= b
            if checksum == frame[-1]:
                out.append(Request(cmd, frame[3:-1]))
                del buf[: 4 + size]
            else:
                self.errors += 1
                del buf[:1]
        return out


@dataclass(frozen=True, slots=True)
class Descriptor:
    """A response descriptor: data response length [bytes], send mode (0 single, 1 multiple) and data type."""

    length: int
    mode: int
    dtype: int


DESC_INFO = Descriptor(20, MODE_SINGLE, TYPE_INFO)
DESC_HEALTH = Descriptor(3, MODE_SINGLE, TYPE_HEALTH)
DESC_SAMPLERATE = Descriptor(4, MODE_SINGLE, TYPE_SAMPLERATE)
DESC_SCAN = Descriptor(5, MODE_MULTI, TYPE_MEASUREMENT)


def encode_descriptor(desc: Descriptor) -> bytes:
    """``A5 5A`` + 30-bit length | 2-bit send mode (u32 LE) + data type."""
    word = (desc.length & _LENGTH_MASK) | ((desc.mode & 0x3) << 30)
    return DESCRIPTOR_SYNC + struct.pack("<IB", word, desc.dtype)


def parse_descriptor(data: bytes) -> Descriptor:
    """Decode 7 descriptor bytes; ValueError if they are not one."""
    if len(data) != DESCRIPTOR_SIZE or data[:2] != DESCRIPTOR_SYNC:
        raise ValueError(f"not a response descriptor: {data.hex(' ')}")
    word, dtype = struct.unpack_from("<IB", data, 2)
    return Descriptor(word & _LENGTH_MASK, word >> 30, dtype)


@dataclass(frozen=True, slots=True)
class DeviceInfo:
    """GET_INFO: model id, firmware (major, minor), hardware revision, 16-byte serial number."""

    model: int
    firmware: tuple[int, int]
    hardware: int
    serial: bytes

    @property
    def serial_hex(self) -> str:
        return self.serial.hex().upper()

    @property
    def firmware_str(self) -> str:
        return f"{self.firmware[0]}.{self.firmware[1]:02d}"


def encode_info(info: DeviceInfo) -> bytes:
    """The 20-byte GET_INFO payload: model, firmware minor, firmware major, hardware, serial[16]."""
    if len(info.serial) != 16:
        raise ValueError("serial must be 16 bytes")
    major, minor = info.firmware
    return bytes((info.model, minor, major, info.hardware)) + info.serial


def parse_info(data: bytes) -> DeviceInfo:
    if len(data) != 20:
        raise ValueError(f"device info needs 20 bytes, got {len(data)}")
    return DeviceInfo(data[0], (data[2], data[1]), data[3], bytes(data[4:20]))


@dataclass(frozen=True, slots=True)
class Health:
    """GET_HEALTH: status (0 good, 1 warning, 2 error = protection stop) and the device's error code."""

    status: int
    error_code: int = 0

    @property
    def name(self) -> str:
        return HEALTH_NAMES.get(self.status, f"unknown({self.status})")


def encode_health(health: Health) -> bytes:
    return struct.pack("<BH", health.status, health.error_code)


def parse_health(data: bytes) -> Health:
    if len(data) != 3:
        raise ValueError(f"health needs 3 bytes, got {len(data)}")
    return Health(*struct.unpack("<BH", data))


@dataclass(frozen=True, slots=True)
class SampleRate:
    """GET_SAMPLERATE: time per sample [us] in standard SCAN and in EXPRESS_SCAN mode."""

    standard_us: int
    express_us: int


def encode_samplerate(rate: SampleRate) -> bytes:
    return struct.pack("<HH", rate.standard_us, rate.express_us)


def parse_samplerate(data: bytes) -> SampleRate:
    if len(data) != 4:
        raise ValueError(f"sample rate needs 4 bytes, got {len(data)}")
    return SampleRate(*struct.unpack("<HH", data))


class ScanNode(NamedTuple):
    """One measurement: start of a new revolution, quality (0..63), angle [deg, clockwise], distance [mm, 0 = invalid]."""

    start: bool
    quality: int
    angle_deg: float
    distance_mm: float


def encode_node(start: bool, quality: int, angle_deg: float, distance_mm: float) -> bytes:
    """One 5-byte node; angle quantised to 1/64 deg, distance to 1/4 mm (clipped to the 16-bit field)."""
    q6 = round(angle_deg * 64.0) % ANGLE_Q6_FULL
    q2 = min(0xFFFF, max(0, round(distance_mm * 4.0)))
    s = 1 if start else 0
    return bytes(
        ((quality & 0x3F) << 2 | (s ^ 1) << 1 | s, (q6 & 0x7F) << 1 | 1, q6 >> 7, q2 & 0xFF, q2 >> 8)
    )


def encode_nodes(start: np.ndarray, quality: np.ndarray, angle_q6: np.ndarray, distance_q2: np.ndarray) -> bytes:
    """Vectorised :func:`encode_node` on raw fields (angle_q6 < 23040, distance_q2 < 65536)."""
    s = np.asarray(start, dtype=np.uint8) & 1
    q6 = np.asarray(angle_q6, dtype=np.uint16)
    q2 = np.asarray(distance_q2, dtype=np.uint16)
    out = np.empty((len(s), NODE_SIZE), dtype=np.uint8)
    out[:, 0] = (np.asarray(quality, dtype=np.uint8) & 0x3F) << 2 | (s ^ 1) << 1 | s
    out[:, 1] = (q6 & 0x7F) << 1 | 1
    out[:, 2] = q6 >> 7
    out[:, 3] = q2 & 0xFF
    out[:, 4] = q2 >> 8
    return out.tobytes()


def node_ok(b0: int, b1: int, b2: int) -> bool:
    """The framing checks of a node's first three bytes: S = !S inverted, check bit set, angle below 360 deg."""
    return bool((b0 ^ (b0 >> 1)) & 1) and bool(b1 & 1) and ((b2 << 7) | (b1 >> 1)) < ANGLE_Q6_FULL


def parse_node(data: bytes) -> ScanNode:
    """Decode one 5-byte node; ValueError if the framing checks fail."""
    if len(data) != NODE_SIZE or not node_ok(data[0], data[1], data[2]):
        raise ValueError(f"not a scan node: {data.hex(' ')}")
    q6 = (data[2] << 7) | (data[1] >> 1)
    return ScanNode(bool(data[0] & 1), data[0] >> 2, q6 / 64.0, ((data[4] << 8) | data[3]) / 4.0)


@dataclass(frozen=True, slots=True)
class NodeBatch:
    """Nodes decoded from one chunk, as arrays: start flag, quality, angle_q6 [1/64 deg], distance_q2 [1/4 mm]."""

    start: np.ndarray
    quality: np.ndarray
    angle_q6: np.ndarray
    distance_q2: np.ndarray

    def __len__(self) -> int:
        return len(self.start)

    @property
    def angle_deg(self) -> np.ndarray:
        return self.angle_q6 / 64.0

    @property
    def distance_mm(self) -> np.ndarray:
        return self.distance_q2 / 4.0

    def ranges_m(self) -> np.ndarray:
        """Ranges [m]: distance 0 (the device's 'invalid', i.e. no echo) is +inf, quality 0 with a distance is nan."""
        r = self.distance_q2 / 4000.0
        r = np.where(self.quality == 0, np.nan, r)
        return np.where(self.distance_q2 == 0, np.inf, r)

    def nodes(self) -> Iterator[ScanNode]:
        for s, q, a, d in zip(self.start, self.quality, self.angle_q6, self.distance_q2):
            yield ScanNode(bool(s), int(q), int(a) / 64.0, int(d) / 4.0)


def _decode(a: np.ndarray, starts: np.ndarray) -> NodeBatch:
    n = a[starts[:, None] + np.arange(NODE_SIZE)]
    return NodeBatch(
        start=(n[:, 0] & 1).astype(bool),
        quality=n[:, 0] >> 2,
        angle_q6=(n[:, 2].astype(np.uint16) << 7) | (n[:, 1] >> 1),
        distance_q2=(n[:, 4].astype(np.uint16) << 8) | n[:, 3],
    )


MAX_STEP_Q6 = 15 * 64  # [1/64 deg] largest angle step between two nodes (A1-A3 in SCAN mode: < 2 deg)
MAX_BACK_Q6 = 64  # [1/64 deg] largest step back (angle jitter of consecutive samples)
LOCK_NODES = 3  # consecutive consistent nodes needed to (re)gain sync


class NodeStreamParser:
    """Scan-node stream to NodeBatch: arbitrary chunks in, resync that drops only the bytes it skips.

    A node is taken when it passes the framing checks and its angle follows the previous node's by less than
    ``MAX_STEP_Q6`` forward or ``MAX_BACK_Q6`` back (the device turns one way at a steady rate, so noise that
    passes the framing checks almost never also continues the angles). Out of sync, the parser locks onto the
    first offset where ``LOCK_NODES`` consecutive nodes pass both checks; bytes that cannot be decided yet wait
    for the next chunk.

    ``errors`` counts corrupt regions (each run of skipped bytes), ``skipped`` the bytes dropped, ``nodes`` the
    nodes decoded. Vectorised: the checks run on every offset at once, consistent runs are taken whole.
    """

    def __init__(self) -> None:
        self._tail = b""
        self._synced = False
        self._skipping = False  # inside a run of skipped bytes (it may span chunks)
        self._last_q6: int | None = None
        self.nodes = 0
        self.errors = 0
        self.skipped = 0

    def reset(self) -> None:
        """Forget a partial node (after the stream was interrupted by a request)."""
        self._tail = b""
        self._synced = self._skipping = False
        self._last_q6 = None

    def feed(self, chunk: bytes) -> NodeBatch:
        buf = self._tail + chunk
        a = np.frombuffer(buf, dtype=np.uint8)
        m = len(a) - (NODE_SIZE - 1)  # offsets where a whole node is available
        if m <= 0:
            self._tail = buf
            return _decode(a, np.zeros(0, dtype=np.int64))
        b0, b1, b2 = a[:m], a[1 : m + 1], a[2 : m + 2]
        q6 = (b2.astype(np.int32) << 7) | (b1 >> 1)
        ok = (((b0 ^ (b0 >> 1)) & 1) == 1) & ((b1 & 1) == 1) & (q6 < ANGLE_Q6_FULL)
        m5 = max(m - NODE_SIZE, 0)  # offsets whose successor node is available
        step = np.mod(q6[NODE_SIZE:m] - q6[:m5] + MAX_BACK_Q6, ANGLE_Q6_FULL)  # [1/64 deg] forward, + MAX_BACK
        link = ok[:m5] & ok[NODE_SIZE:m] & (step < MAX_STEP_Q6 + MAX_BACK_Q6)
        locks: np.ndarray | None = None  # offsets where sync can be (re)gained, computed once needed
        runs: list[np.ndarray] = []
        p = 0
        while p < m:
            if not self._synced:
                if locks is None:
                    locks, decided = _lock_offsets(ok, link, m)
                j = int(np.searchsorted(locks, p))
                q = int(locks[j]) if j < len(locks) else max(p, decided)
                self._count_skip(q - p)
                p = q
                if j >= len(locks):
                    break  # the rest cannot be decided before more bytes arrive
                self._synced, self._last_q6, self._skipping = True, None, False
            last = self._last_q6
            if not ok[p] or (
                last is not None and (int(q6[p]) - last + MAX_BACK_Q6) % ANGLE_Q6_FULL >= MAX_STEP_Q6 + MAX_BACK_Q6
            ):
                self._synced = False
                continue
            k = 1 + _run_length(link, p, m5)
            runs.append(np.arange(p, p + NODE_SIZE * k, NODE_SIZE))
            p += NODE_SIZE * k
            self._last_q6 = int(q6[p - NODE_SIZE])
        self._tail = buf[p:]
        starts = np.concatenate(runs) if runs else np.zeros(0, dtype=np.int64)
        self.nodes += len(starts)
        return _decode(a, starts)

    def _count_skip(self, n: int) -> None:
        if n > 0:
            self.errors += not self._skipping
            self._skipping = True
            self.skipped += n


def _lock_offsets(ok: np.ndarray, link: np.ndarray, m: int) -> tuple[np.ndarray, int]:
    """Offsets where LOCK_NODES consistent nodes begin, and the first offset that cannot be decided yet."""
    span = NODE_SIZE * (LOCK_NODES - 1)
    lock = ok[: max(m - span, 0)].copy()
    for j in range(0, span, NODE_SIZE):
        lock &= link[j : j + len(lock)]
    return np.flatnonzero(lock), len(lock)


def _run_length(ok: np.ndarray, p: int, m: int) -> int:
    """Number of consecutive True entries of ``ok`` at stride 5 from offset p (offsets below m only)."""
    total, width = 0, 16
    while p < m:
        sub = ok[p : min(m, p + NODE_SIZE * width) : NODE_SIZE]
        if sub.all():
            total += len(sub)
            p += NODE_SIZE * len(sub)
            width *= 8
            continue
        return total + int(np.argmin(sub))
    return total
