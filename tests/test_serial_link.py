"""SerialLink on a real pseudo-terminal: the port opens off the event loop, unread input is capped and counted."""

from __future__ import annotations

import asyncio
import threading

import serial

from mobika_server.hardware.serial import link as link_mod
from mobika_server.hardware.serial.link import MAX_BUFFER, MAX_LINES, SerialLink
from mobika_server.hardware.serial.pty import PtyPort


async def feed(pty: PtyPort, link: SerialLink, data: bytes, timeout: float = 5.0) -> None:
    """Write ``data`` to the device end in pty-sized pieces, letting the link take each in; bounded wait."""
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    target = link.bytes_in + len(data)
    for i in range(0, len(data), 1024):
        piece = data[i : i + 1024]
        while pty.write(piece) < len(piece):
            raise AssertionError("the pty refused bytes: the link does not read")
        await asyncio.sleep(0)
    while link.bytes_in < target:
        assert loop.time() < end, f"only {link.bytes_in} of {target} bytes arrived"
        await asyncio.sleep(0.005)


def test_the_port_is_opened_in_a_worker_thread(monkeypatch) -> None:
    opened_in: list[int] = []
    real = serial.serial_for_url

    def recording(*args, **kwargs):
        opened_in.append(threading.get_ident())
        return real(*args, **kwargs)

    monkeypatch.setattr(serial, "serial_for_url", recording)
    pty = PtyPort("dev", lambda data: None)

    async def main() -> None:
        link = SerialLink("test")
        await link.open(pty.port, 115200)
        assert link.is_open
        await link.close()

    try:
        asyncio.run(main())
    finally:
        pty.close()
    assert opened_in and opened_in[0] != threading.get_ident()


def test_unread_raw_input_is_capped_keeping_the_newest_bytes() -> None:
    pty = PtyPort("dev", lambda data: None)
    data = bytes(i % 251 for i in range(3 * MAX_BUFFER + 777))

    async def main() -> tuple[bytes, int]:
        link = SerialLink("test")
        await link.open(pty.port, 115200)
        try:
            await feed(pty, link, data)
            return await link.read(0.1), link.dropped
        finally:
            await link.close()

    try:
        got, dropped = asyncio.run(main())
    finally:
        pty.close()
    assert got == data[-MAX_BUFFER:] and dropped == len(data) - MAX_BUFFER


def test_unread_lines_are_capped_and_counted() -> None:
    pty = PtyPort("dev", lambda data: None)
    lines = [f"<Idle|MPos:0.000,0.000,{i}.000|FS:0,0>\r\n".encode() for i in range(3 * MAX_LINES)]
    overlong = b"x" * (link_mod.MAX_LINE + 10) + b"\r\n"

    async def main() -> tuple[list[bytes], int]:
        link = SerialLink("test", lines=True)
        await link.open(pty.port, 115200)
        try:
            await feed(pty, link, b"".join(lines) + overlong)
            got = []
            while True:
                try:
                    got.append(await link.readline(0.05))
                except TimeoutError:
                    return got, link.dropped
        finally:
            await link.close()

    try:
        got, dropped = asyncio.run(main())
    finally:
        pty.close()
    assert got == [line.rstrip(b"\r\n") for line in lines[-MAX_LINES:]]
    assert dropped == sum(len(line) for line in lines[:-MAX_LINES]) + len(overlong)


def test_a_reply_that_arrived_during_a_stalled_loop_is_not_a_timeout() -> None:
    """The loop blocks past the reply timeout while the reply comes in: readline hands it out, no TimeoutError."""
    import time

    pty = PtyPort("dev", lambda data: None)

    async def main() -> bytes:
        link = SerialLink("test", lines=True)
        await link.open(pty.port, 115200)
        try:
            loop = asyncio.get_running_loop()

            def stall() -> None:
                pty.write(b"OK\r\n")
                time.sleep(0.3)  # a blocking computation on the event loop, longer than the timeout

            loop.call_later(0.01, stall)
            return await link.readline(0.1)
        finally:
            await link.close()

    try:
        assert asyncio.run(main()) == b"OK"
    finally:
        pty.close()
