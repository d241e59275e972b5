"""Lidar stream parsers and driver stack: throughput against the devices' real sample rates, and CPU share.

1. Parsers: samples decoded per second by the RPLIDAR node parser and the LD06 frame parser, fed 1024-byte chunks
   (the serial transport's read size) of a clean stream, against the fastest device rates (RPLIDAR A1 8000/s,
   A2/A3 16000/s, LD06 4500/s): the headroom ratio should be >= 100. Each beside a peer in the same run: a
   straightforward byte-at-a-time state machine in Python (the shape of the vendors' SDK parsers).
2. Decode stack: the same through the driver's whole decode path (parser, revolution assembly, binning into a
   360-beam LaserScan), still without I/O.
3. CPU share: the real driver reads the emulator over a pseudo-terminal for --seconds at the device rate; the
   emulator runs in a subprocess so that only the driver's process CPU time (time.process_time) is counted.

Every wait is bounded: a driver that gets no scan within FIRST_SCAN_TIMEOUT, or an emulator process that does not
answer, is reported as such and the run goes on.

Usage: .venv/bin/python bench/lidar_codec_bench.py [--seconds 5] [--repeats 3]
"""

from __future__ import annotations

import argparse
import asyncio
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mobika_server.clock import Clock
from mobika_server.hardware.lidar import (
    Ld06Config,
    Ld06Device,
    RplidarConfig,
    RplidarDevice,
)
from mobika_server.hardware.lidar import ld06_codec as ld
from mobika_server.hardware.lidar import rplidar_codec as rp

CHUNK = 1024  # [bytes] pyserial-asyncio-fast reads at most this much per callback
FIRST_SCAN_TIMEOUT = 10.0  # [s] for the driver's first scan (the handshake takes well under a second)
CHILD_TIMEOUT = 10.0  # [s] for the emulator process to print its port, and to exit after its run
RATES = {"rplidar": (("A1 max", 8000.0), ("A2/A3", 16000.0)), "ld06": (("LD06/LD19", 4500.0),)}


def rplidar_stream(turns: int, per_turn: int = 400) -> bytes:
    rng = np.random.default_rng(1)
    n = turns * per_turn
    k = np.arange(n)
    q6 = (k % per_turn) * rp.ANGLE_Q6_FULL // per_turn
    return rp.encode_nodes(k % per_turn == 0, np.full(n, 15), q6, rng.integers(600, 40000, n))


def ld06_stream(frames: int) -> bytes:
    rng = np.random.default_rng(1)
    f = np.arange(frames)
    start = (f * 960) % 36000
    return ld.encode_frames(
        np.full(frames, 3600), start, (start + 880) % 36000, f % 30000,
        rng.integers(20, 12000, (frames, 12)), np.full((frames, 12), 200),
    )


def naive_rplidar(data: bytes) -> int:
    """Peer: the SDK's byte-at-a-time node state machine, in Python."""
    nodes, pos, node = 0, 0, bytearray(5)
    for b in data:
        if pos == 0 and not (b ^ (b >> 1)) & 1:
            continue
        if pos == 1 and not b & 1:
            pos = 0
            continue
        node[pos] = b
        pos += 1
        if pos == 5:
            rp.ScanNode(bool(node[0] & 1), node[0] >> 2, ((node[2] << 7) | (node[1] >> 1)) / 64.0,
                        ((node[4] << 8) | node[3]) / 4.0)
            nodes, pos = nodes + 1, 0
    return nodes


def naive_ld06(data: bytes) -> int:
    """Peer: LDRobot's per-byte header/length/data state machine with the table CRC, in Python."""
    points, state, buf = 0, 0, bytearray()
    for b in data:
        if state == 0:
            if b == ld.HEADER:
                buf, state = bytearray((b,)), 1
        elif state == 1:
            if b == ld.VER_LEN:
                buf.append(b)
                state = 2
            else:
                state = 0
        else:
            buf.append(b)
            if len(buf) == ld.FRAME_SIZE:
                state = 0
                if ld.crc8(bytes(buf[:-1])) == buf[-1]:
                    ld.parse_frame(bytes(buf))
                    points += ld.POINTS
    return points


def chunked(fn: Callable[[bytes], int], data: bytes) -> Callable[[], int]:
    def run() -> int:
        return sum(fn(data[i : i + CHUNK]) for i in range(0, len(data), CHUNK))

    return run


def best_rate(fn: Callable[[], int], repeats: int) -> float:
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        n = fn()
        best = max(best, n / (time.perf_counter() - t0))
    return best


def parsers(repeats: int) -> None:
    rpl = rplidar_stream(250)  # 100 000 nodes
    ldf = ld06_stream(8000)  # 96 000 points

    def rp_product() -> int:
        p = rp.NodeStreamParser()
        return sum(len(p.feed(rpl[i : i + CHUNK])) for i in range(0, len(rpl), CHUNK))

    def ld_product() -> int:
        p = ld.FrameStreamParser()
        return sum(len(p.feed(ldf[i : i + CHUNK])) * ld.POINTS for i in range(0, len(ldf), CHUNK))

    def stack(dev_cls, cfg, data: bytes) -> Callable[[], int]:
        def run() -> int:
            dev = dev_cls(lambda topic, msg: None, cfg)
            return sum(dev.feed(data[i : i + CHUNK], i * 1e-5) for i in range(0, len(data), CHUNK))

        return run

    rows = [
        ("rplidar", "NodeStreamParser", rp_product, chunked(naive_rplidar, rpl[: len(rpl) // 10])),
        ("rplidar", "driver decode stack", stack(RplidarDevice, RplidarConfig(), rpl), None),
        ("ld06", "FrameStreamParser", ld_product, chunked(naive_ld06, ldf[: len(ldf) // 4])),
        ("ld06", "driver decode stack", stack(Ld06Device, Ld06Config(), ldf), None),
    ]
    print(f"{'device':8} {'path':22} {'samples/s':>12}  headroom vs device rate          peer (byte-wise Python)")
    for kind, what, product, peer in rows:
        rate = best_rate(product, repeats)
        heads = "  ".join(f"{name} {rate / dev_rate:7.0f}x" for name, dev_rate in RATES[kind])
        peer_txt = ""
        if peer is not None:
            peer_rate = best_rate(peer, repeats)
            peer_txt = f"{peer_rate:10.0f}/s, product {rate / peer_rate:5.1f}x faster"
        print(f"{kind:8} {what:22} {rate:12.0f}  {heads:32} {peer_txt}")


def serve(kind: str, seconds: float, sample_rate: float, baudrate: int) -> None:
    """Child process: run an emulator for ``seconds``, print its port, then its own CPU time."""
    from mobika_server.config import load_config
    from mobika_server.hardware.lidar.ld06_emulator import Ld06Emulator
    from mobika_server.hardware.lidar.rplidar_emulator import RplidarEmulator
    from mobika_server.sim.simulator import Simulator

    sim = Simulator.from_config(load_config())

    async def main() -> None:
        clock = Clock()
        if kind == "rplidar":
            rpm = 330.0 if sample_rate <= 2000.0 else 600.0
            emu = RplidarEmulator(sim, clock, rpm=rpm, sample_rate=sample_rate, baudrate=baudrate)
        else:
            emu = Ld06Emulator(sim, clock, sample_rate=sample_rate, baudrate=baudrate)
        print(emu.port, flush=True)
        task = asyncio.create_task(emu.run())
        await asyncio.sleep(seconds)
        task.cancel()
        emu.close()

    t0 = time.process_time()
    asyncio.run(main())
    print(f"cpu {time.process_time() - t0:.4f}", flush=True)


def cpu_share(kind: str, seconds: float, sample_rate: float, baudrate: int) -> None:
    child = subprocess.Popen(
        [sys.executable, __file__, "--serve", kind, "--seconds", str(seconds + 3.0), "--rate", str(sample_rate),
         "--baud", str(baudrate)],
        stdout=subprocess.PIPE, text=True,
    )
    assert child.stdout is not None
    label = f"{kind:8} {sample_rate:7.0f} samples/s at {baudrate:6d} bit/s:"
    try:
        port = asyncio.run(_line(child, CHILD_TIMEOUT))
    except TimeoutError:
        child.kill()
        child.wait(CHILD_TIMEOUT)
        print(f"{label} the emulator process printed no port within {CHILD_TIMEOUT:.0f} s")
        return
    scans: list[object] = []

    async def main() -> tuple[float, float, dict] | str:
        pub = lambda topic, msg: scans.append(msg)
        if kind == "rplidar":  # the driver at the emulator's line speed (a mismatch would only read garbage)
            dev = RplidarDevice(pub, RplidarConfig(port=port, baudrate=baudrate, spin_up=0.0, reset_wait=0.05))
        else:
            dev = Ld06Device(pub, Ld06Config(port=port, baudrate=baudrate))
        task = asyncio.create_task(dev.run())
        try:
            async with asyncio.timeout(FIRST_SCAN_TIMEOUT):
                while not scans:
                    if task.done():
                        return f"the driver stopped before its first scan: {task.exception()!r}"
                    await asyncio.sleep(0.05)
            c0, w0, s0 = time.process_time(), time.perf_counter(), len(scans)
            await asyncio.sleep(seconds)
            cpu, wall, n = time.process_time() - c0, time.perf_counter() - w0, len(scans) - s0
            return cpu / wall, n / wall, dev.health()
        except TimeoutError:
            return f"no scan within {FIRST_SCAN_TIMEOUT:.0f} s ({dev.health().get('error')})"
        finally:
            task.cancel()
            await asyncio.gather(task, return_exceptions=True)
            await dev.close()

    result = asyncio.run(main())
    try:
        emu_cpu = asyncio.run(_line(child, CHILD_TIMEOUT + seconds)).removeprefix("cpu ")
        child.wait(CHILD_TIMEOUT)
    except (TimeoutError, subprocess.TimeoutExpired):
        child.kill()
        child.wait(CHILD_TIMEOUT)
        emu_cpu = "?"
    if isinstance(result, str):
        print(f"{label} {result}")
        return
    share, scan_rate, health = result
    errors = health.get("parse_errors")
    print(f"{label} driver CPU {100 * share:5.2f} % of one core, "
          f"{scan_rate:5.2f} scans/s, parse errors {errors} (emulator process: {emu_cpu} s CPU in {seconds + 3.0:.0f} s)")


async def _line(child: subprocess.Popen, timeout: float) -> str:
    """The child's next stdout line, waiting at most ``timeout`` [s] (TimeoutError)."""
    async with asyncio.timeout(timeout):
        return (await asyncio.to_thread(child.stdout.readline)).strip()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="[s] of driver + emulator per CPU measurement")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--serve", choices=("rplidar", "ld06"), help=argparse.SUPPRESS)
    ap.add_argument("--rate", type=float, default=2000.0, help=argparse.SUPPRESS)
    ap.add_argument("--baud", type=int, default=115200, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.serve:
        serve(args.serve, args.seconds, args.rate, args.baud)
        return
    parsers(args.repeats)
    print()
    cpu_share("rplidar", args.seconds, 2000.0, 115200)  # A1 standard SCAN
    cpu_share("rplidar", args.seconds, 8000.0, 460800)  # legacy nodes at the A1's top rate (a faster UART)
    cpu_share("ld06", args.seconds, 4500.0, 230400)


if __name__ == "__main__":
    main()
