"""ESPA 4.4.4: the codec byte for byte, the driver against a paging-system emulator on a pty (select, NAK and
retransmission, busy, silence, polls with and without data), and alerts paged through the ladder.

The pty runs in real time (the kernel hands bytes across a pty asynchronously, which virtual time would outrun)."""

from __future__ import annotations

import asyncio
import contextlib

import pytest
from alerts_receivers import light_config
from conftest import TOKEN_ENV
from test_hil import wait_for

from mobika_server.clock import Clock
from mobika_server.config import load_config
from mobika_server.errors import DeviceError
from mobika_server.integrations.espa444.codec import (
    Block,
    Control,
    Decoder,
    NakCode,
    add_parity,
    call_to_pager,
    encode_block,
    enq,
    nak,
    strip_parity,
    to_iso646,
)
from mobika_server.integrations.espa444.config import EspaTarget
from mobika_server.integrations.espa444.driver import EspaDriver, EspaError
from mobika_server.integrations.espa444.emulator import PagingSystemEmulator
from mobika_server.runtime import Robot

# a Call to Pager block as a nurse-call vendor documents it: pager 550, "CALL ME 101", records 3-6 = 3
CALL_550 = bytes.fromhex(
    "01 31 02 31 1F 35 35 30 1E 32 1F 43 41 4C 4C 20 4D 45 20 31 30 31 1E 33 1F 33 1E 34 1F 33 1E 35 1F 33 1E 36 1F 33 03 23"
)


def test_call_to_pager_block_byte_for_byte():
    assert call_to_pager("550", "CALL ME 101", beep=3, call_type=3, transmissions=3, priority=3) == CALL_550
    assert call_to_pager("12", "FALL") == b"\x011\x021\x1f12\x1e2\x1fFALL\x03" + bytes([0x31 ^ 0x02 ^ 0x31 ^ 0x1F ^ 0x31 ^ 0x32 ^ 0x1E ^ 0x32 ^ 0x1F ^ 0x46 ^ 0x41 ^ 0x4C ^ 0x4C ^ 0x03])
    assert enq("2") == b"2\x05" and nak() == b"\x15" and nak(NakCode.TRANSMISSION_ERROR) == b"1\x15"
    with pytest.raises(ValueError, match="7-bit"):
        encode_block(1, [(1, "12"), (2, "Müller")])
    with pytest.raises(ValueError):
        enq("12")
    assert to_iso646("Frau Müller ist gestürzt – Zimmer 3, Straße", 40) == "Frau Mueller ist gestuerzt Zimmer 3, Str"


def test_7e1_parity_rides_as_the_eighth_bit():
    # 'A' = 0x41 has two ones: parity 0; 'C' = 0x43 three: parity bit set; ENQ = 0x05 two; SOH = 0x01 one
    assert add_parity(b"AC\x05\x01") == bytes([0x41, 0xC3, 0x05, 0x81])
    assert strip_parity(bytes([0x41, 0xC3, 0x05, 0x81])) == (b"AC\x05\x01", 0)
    assert strip_parity(bytes([0xC1, 0x43])) == (b"\x00\x00", 2)
    assert strip_parity(add_parity(CALL_550)) == (CALL_550, 0)


def test_decoder_splits_controls_and_blocks_at_any_chunking_and_flags_bad_blocks():
    stream = b"1\x052\x05" + CALL_550 + b"\x04\x06" + b"3\x15"
    expected = [Control("enq", "1"), Control("enq", "2"), Block("1", {1: "550", 2: "CALL ME 101", 3: "3", 4: "3", 5: "3", 6: "3"}),
                Control("eot"), Control("ack"), Control("nak", "3")]
    for cut in range(1, len(stream)):
        d = Decoder()
        assert d.feed(stream[:cut]) + d.feed(stream[cut:]) == expected
    d = Decoder()
    bad = d.feed(CALL_550[:-1] + bytes([CALL_550[-1] ^ 0x01]))
    assert bad[0].error == "BCC 0x22 does not match 0x23" and bad[0].nak_code is NakCode.TRANSMISSION_ERROR
    unknown = encode_block(7, [(1, "5")])
    assert d.feed(unknown)[0].nak_code is NakCode.UNKNOWN_HEADER
    assert d.feed(encode_block(1, [(2, "no address")]))[0].nak_code is NakCode.INVALID_DATA
    assert d.feed(b"\x00\x7f\x06") == [Control("ack")] and d.noise == 2


def _cfg(port: str, **kw) -> EspaTarget:
    return EspaTarget(type="espa444", port=port, call_address="550", answer_timeout=0.5, **kw)


def _with_pager(body):
    """Run ``body(pager, driver)`` with the emulator serving its pty."""

    async def main():
        pager = PagingSystemEmulator(Clock())
        serve = asyncio.ensure_future(pager.run())
        driver = EspaDriver(_cfg(pager.port))
        try:
            await driver.open()
            return await body(pager, driver)
        finally:
            await driver.close()
            serve.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await serve
            pager.close()

    return asyncio.run(main())


def test_a_call_is_selected_sent_acknowledged_and_retransmitted_after_a_nak():
    async def body(pager, driver):
        first = await driver.call(CALL_550)
        pager.nak_next = 2
        second = await driver.call(call_to_pager("77", "HELP room 2"))
        ended = await wait_for(lambda: pager.state == "idle", 2.0)  # every transaction ends with EOT
        return first, second, pager.calls, pager.naks, ended

    first, second, calls, naks, ended = _with_pager(body)
    assert (first, second, naks) == (1, 3, 2)
    assert calls == [{1: "550", 2: "CALL ME 101", 3: "3", 4: "3", 5: "3", 6: "3"}, {1: "77", 2: "HELP room 2"}]
    assert ended


def test_a_busy_or_silent_paging_system_fails_the_call_with_the_reason():
    async def body(pager, driver):
        pager.busy = True
        with pytest.raises(EspaError, match="select answered NAK"):
            await driver.call(CALL_550)
        pager.busy = False
        pager.set_silent(True)
        with pytest.raises(EspaError, match="select answered no answer"):
            await driver.call(CALL_550)
        pager.set_silent(False)
        ok = await driver.call(CALL_550)
        pager.vanish()
        with pytest.raises(DeviceError, match="espa444"):
            await driver.call(CALL_550)
        return ok, pager.calls

    ok, calls = _with_pager(body)
    assert ok == 1 and len(calls) == 1


def test_polls_check_the_link_and_receive_what_the_paging_system_has_to_send():
    status = encode_block(2, [(1, "550"), (7, "1")])

    async def body(pager, driver):
        idle = await driver.poll()
        pager.outbox.append(status)
        got = await driver.poll()
        return idle, got, pager.sent, pager.polls

    idle, got, sent, polls = _with_pager(body)
    assert idle is None and polls == 2
    assert got == Block("2", {1: "550", 7: "1"}) and sent == [status]


def test_an_alert_step_pages_the_nurse_call_system(tmp_path):
    pager = PagingSystemEmulator(Clock())
    extra = (
        '[alerts]\nladder = [{after = 0, targets = ["dashboard", "pager"]}]\n'
        f'[alerts.targets.pager]\ntype = "espa444"\nport = "{pager.port}"\ncall_address = "4711"\npriority = 1\n'
        "max_message = 32\npoll_interval = 0.2\nanswer_timeout = 1.0\n"
    )
    cfg = load_config(light_config(tmp_path, extra))

    async def main():
        serve = asyncio.ensure_future(pager.run())
        robot = Robot(cfg, environ=TOKEN_ENV)
        await robot.start()
        try:
            alerts = robot.components["alerts"]
            a = await alerts.raise_alert("fall", "critical", "Frau Müller ist gestürzt", place={"location": "room_3"})

            async def delivery():
                return next((d for d in (await alerts.get(a["id"]))["deliveries"] if d["target"] == "pager"), None)

            for _ in range(100):
                d = await delivery()
                if d is not None and d["state"] != "pending":
                    break
                await asyncio.sleep(0.05)
            assert await wait_for(lambda: pager.polls >= 2, 5.0)
            return await delivery(), alerts.diagnostics()
        finally:
            await robot.stop()
            serve.cancel()

    try:
        espa, diag = asyncio.run(main())
    finally:
        pager.close()
    assert pager.calls == [{1: "4711", 2: "FALL: Frau Mueller ist gestuerzt", 6: "1"}]
    assert espa["state"] == "delivered" and espa["detail"].startswith("paging system acknowledged the call to 4711")
    assert diag["targets"]["pager"]["link"] == "ok" and pager.parity_errors == 0
