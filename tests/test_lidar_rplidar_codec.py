"""RPLIDAR wire format byte for byte (vectors from the Slamtec protocol document / SDK), stream parser fuzzing."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mobika_server.hardware.lidar import rplidar_codec as rp
from mobika_server.hardware.lidar.revolution import RevolutionAssembler
from mobika_server.hardware.lidar.scan_builder import bin_scan, ranges_at
from mobika_server.messages import MountPose

FUZZ = settings(max_examples=150, derandomize=True, deadline=None)


def revolution_bytes(n: int = 360, seed: int = 0, quality: int = 15) -> tuple[bytes, np.ndarray]:
    """A realistic turn: S on the first node, angles rising ~1 deg, varied distances; returns (bytes, q2)."""
    rng = np.random.default_rng(seed)
    q6 = (np.arange(n) * rp.ANGLE_Q6_FULL // n + rng.integers(0, 20, n)) % rp.ANGLE_Q6_FULL
    q2 = rng.integers(600, 40000, n)
    start = np.zeros(n, bool)
    start[0] = True
    return rp.encode_nodes(start, np.full(n, quality), q6, q2), q2


@pytest.mark.parametrize(
    "cmd, wire",
    [
        (rp.CMD_STOP, "a5 25"),
        (rp.CMD_RESET, "a5 40"),
        (rp.CMD_SCAN, "a5 20"),
        (rp.CMD_FORCE_SCAN, "a5 21"),
        (rp.CMD_GET_INFO, "a5 50"),
        (rp.CMD_GET_HEALTH, "a5 52"),
        (rp.CMD_GET_SAMPLERATE, "a5 59"),
    ],
)
def test_requests_without_payload(cmd, wire):
    assert rp.encode_request(cmd) == bytes.fromhex(wire)


def test_requests_with_payload_carry_size_and_xor_checksum():
    assert rp.encode_request(0x82, bytes(5)) == bytes.fromhex("a5 82 05 00 00 00 00 00 22")  # EXPRESS_SCAN
    assert rp.encode_request(0xF0, (660).to_bytes(2, "little")) == bytes.fromhex("a5 f0 02 94 02 c1")  # motor PWM


@pytest.mark.parametrize(
    "desc, wire",
    [
        (rp.DESC_SCAN, "a5 5a 05 00 00 40 81"),
        (rp.DESC_HEALTH, "a5 5a 03 00 00 00 06"),
        (rp.DESC_INFO, "a5 5a 14 00 00 00 04"),
        (rp.DESC_SAMPLERATE, "a5 5a 04 00 00 00 15"),
    ],
)
def test_descriptors_byte_for_byte(desc, wire):
    assert rp.encode_descriptor(desc) == bytes.fromhex(wire)
    assert rp.parse_descriptor(bytes.fromhex(wire)) == desc


def test_descriptor_fields_and_errors():
    d = rp.parse_descriptor(bytes.fromhex("a5 5a 84 00 00 40 82"))  # the EXPRESS_SCAN answer: 132 bytes, multiple
    assert (d.length, d.mode, d.dtype) == (132, rp.MODE_MULTI, 0x82)
    with pytest.raises(ValueError):
        rp.parse_descriptor(bytes.fromhex("a5 5b 05 00 00 40 81"))
    with pytest.raises(ValueError):
        rp.parse_descriptor(bytes.fromhex("a5 5a 05 00 00"))


def test_payloads_byte_for_byte():
    info = rp.DeviceInfo(0x18, (1, 29), 7, bytes(range(16)))
    wire = bytes.fromhex("18 1d 01 07") + bytes(range(16))
    assert rp.encode_info(info) == wire and rp.parse_info(wire) == info
    assert info.firmware_str == "1.29" and info.serial_hex == "000102030405060708090A0B0C0D0E0F"
    assert rp.encode_health(rp.Health(2, 0x1234)) == bytes.fromhex("02 34 12")
    assert rp.parse_health(bytes.fromhex("01 00 80")) == rp.Health(rp.HEALTH_WARNING, 0x8000)
    assert rp.parse_health(bytes.fromhex("01 00 80")).name == "warning"
    assert rp.encode_samplerate(rp.SampleRate(500, 250)) == bytes.fromhex("f4 01 fa 00")
    assert rp.parse_samplerate(bytes.fromhex("f4 01 fa 00")) == rp.SampleRate(500, 250)


def test_known_nodes():
    assert rp.encode_node(True, 15, 90.0, 1000.0) == bytes.fromhex("3d 01 2d a0 0f")
    assert rp.parse_node(bytes.fromhex("3d 01 2d a0 0f")) == rp.ScanNode(True, 15, 90.0, 1000.0)
    wire = bytes.fromhex("be bb 3d a7 24")  # quality 47, not a start, angle_q6 7901, distance_q2 9383
    assert rp.encode_node(False, 47, 7901 / 64, 9383 / 4) == wire
    assert rp.parse_node(wire) == rp.ScanNode(False, 47, 123.453125, 2345.75)
    for bad in ("3f 01 2d a0 0f", "3c 01 2d a0 0f", "3d 00 2d a0 0f", "3d 01 b4 a0 0f"):  # S=!S twice, C=0, 360 deg
        with pytest.raises(ValueError):
            rp.parse_node(bytes.fromhex(bad))


def test_vectorised_encoder_matches_scalar():
    wire, _ = revolution_bytes(50, seed=3)
    batch = rp.NodeStreamParser().feed(wire)
    again = b"".join(rp.encode_node(n.start, n.quality, n.angle_deg, n.distance_mm) for n in batch.nodes())
    assert again == wire


def test_ranges_semantics():
    wire = rp.encode_node(True, 10, 0.0, 1500.0) + rp.encode_node(False, 0, 1.0, 0.0) + rp.encode_node(
        False, 0, 2.0, 800.0
    )
    r = rp.NodeStreamParser().feed(wire).ranges_m()
    assert r[0] == 1.5 and np.isposinf(r[1]) and np.isnan(r[2])


def test_request_parser_resyncs_and_checks_checksums():
    p = rp.RequestParser()
    stream = b"\x00\x13" + rp.encode_request(rp.CMD_STOP) + rp.encode_request(0x82, bytes(5))
    stream += bytes.fromhex("a5 82 05 00 00 00 00 00 23") + rp.encode_request(rp.CMD_GET_HEALTH)
    reqs = [r for i in range(len(stream)) for r in p.feed(stream[i : i + 1])]
    assert reqs == [rp.Request(rp.CMD_STOP), rp.Request(0x82, bytes(5)), rp.Request(rp.CMD_GET_HEALTH)]
    assert p.errors >= 2


def test_parser_counts_a_corrupt_region_and_keeps_every_node():
    wire, q2 = revolution_bytes(40)
    p = rp.NodeStreamParser()
    batch = p.feed(wire[:100] + b"\x00\x00\x00" + wire[100:])
    assert np.array_equal(batch.distance_q2, q2) and (p.errors, p.skipped, p.nodes) == (1, 3, 40)


def test_parser_recovers_after_a_truncated_node():
    wire, q2 = revolution_bytes(120, seed=5)
    p = rp.NodeStreamParser()
    got = p.feed(wire[:50] + wire[50:53] + wire[50:])  # three bytes of node 10, then node 10 again whole
    assert p.errors >= 1
    assert np.array_equal(got.distance_q2[-100:], q2[-100:])


@FUZZ
@given(st.binary(max_size=600), st.lists(st.integers(1, 64), max_size=20))
def test_parser_never_raises_and_emits_only_well_formed_nodes(data, cuts):
    p = rp.NodeStreamParser()
    pos, batches = 0, []
    for c in cuts:
        batches.append(p.feed(data[pos : pos + c]))
        pos += c
    batches.append(p.feed(data[pos:]))
    n = sum(len(b) for b in batches)
    assert n * rp.NODE_SIZE + p.skipped <= len(data)
    for b in batches:
        assert np.all(b.angle_q6 < rp.ANGLE_Q6_FULL) and np.all(b.quality < 64)
        for node in b.nodes():
            assert rp.parse_node(rp.encode_node(*node)) == node


@FUZZ
@given(st.integers(0, 2**16), st.lists(st.integers(1, 97), max_size=30))
def test_parser_output_does_not_depend_on_chunking(seed, cuts):
    wire, q2 = revolution_bytes(200, seed=seed)
    p = rp.NodeStreamParser()
    pos, got = 0, []
    for c in cuts:
        got.append(p.feed(wire[pos : pos + c]).distance_q2)
        pos += c
    got.append(p.feed(wire[pos:]).distance_q2)
    assert np.array_equal(np.concatenate(got), q2) and p.errors == 0


@settings(max_examples=80, derandomize=True, deadline=None)
@given(st.binary(max_size=300), st.integers(0, 2**16), st.integers(5, 300))
def test_parser_resyncs_to_nodes_after_garbage(garbage, seed, chunk):
    wire, q2 = revolution_bytes(360, seed=seed)
    stream = garbage + wire
    p = rp.NodeStreamParser()
    got = np.concatenate([p.feed(stream[i : i + chunk]).distance_q2 for i in range(0, len(stream), chunk)])
    assert np.array_equal(got[-340:], q2[-340:])  # locked onto the real nodes within 20 of them


def test_revolutions_split_on_the_start_flag_and_drop_the_partial_first():
    turns = [rp.encode_nodes([i == 0 for i in range(100)], [9] * 100, np.arange(100) * 230, [4000] * 100)]
    wire = turns[0][250:] + turns[0] * 3  # begins mid-turn
    p, asm = rp.NodeStreamParser(), RevolutionAssembler(sample_period=0.0005)
    revs = []
    for t, i in enumerate(range(0, len(wire), 128)):
        b = p.feed(wire[i : i + 128])
        revs += asm.feed(0.01 * t, b.angle_deg, b.ranges_m(), b.start)
    assert len(revs) == 2 and all(len(r.angles_cw_deg) == 100 for r in revs)
    assert revs[1].stamp > revs[0].stamp and revs[0].duration > 0


def test_clockwise_device_angles_become_rep103():
    angles = np.arange(0.0, 360.0, 1.0)
    ranges = 1.0 + angles / 1000.0  # range encodes the device angle
    scan = bin_scan(angles, ranges, 360, 0.15, 12.0, 0.0, 0.1, MountPose())
    at = {round(math.degrees(a)): r for a, r in zip(scan.angles(), scan.ranges)}
    assert at[90] == pytest.approx(1.270)  # the robot's left is the device's 270 deg (clockwise)
    assert at[-90] == pytest.approx(1.090) and at[0] == pytest.approx(1.0) and at[-180] == pytest.approx(1.180)
    assert np.allclose(ranges_at(scan, angles), ranges)


def test_binning_semantics():
    angles = np.array([0.0, 0.2, 10.0, 10.1, 20.0, 30.0, 40.0])
    ranges = np.array([2.0, 1.5, np.inf, np.nan, 0.05, 30.0, np.nan])
    scan = bin_scan(angles, ranges, 36, 0.15, 12.0, 1.0, 0.1, MountPose())
    by_deg = {round(-math.degrees(a)) % 360: r for a, r in zip(scan.angles(), scan.ranges)}
    assert by_deg[0] == 1.5  # the nearest return in a beam wins
    assert np.isposinf(by_deg[10])  # no return beats invalid
    assert np.isnan(by_deg[20]) and np.isposinf(by_deg[30]) and np.isnan(by_deg[40])  # too close, too far, invalid
    assert np.isnan(by_deg[50])  # not measured


def test_samples_at_half_degrees_leave_no_empty_beams():
    """360 samples a turn at k + 0.5 deg (+- quantisation jitter): nearest-beam binning aliases into holes."""
    rng = np.random.default_rng(3)
    angles = (np.arange(360) + 0.5 + rng.uniform(-0.02, 0.02, 360)) % 360.0
    ranges = 2.0 + 0.3 * np.sin(np.radians(angles))  # a smooth room
    scan = bin_scan(angles, ranges, 360, 0.15, 12.0, 0.0, 0.18, MountPose())
    assert not np.isnan(scan.ranges).any()
    device_deg = np.mod(-np.degrees(scan.angles()), 360.0)  # each beam's direction in device angles
    assert np.abs(scan.ranges - (2.0 + 0.3 * np.sin(np.radians(device_deg)))).max() < 0.01


def test_an_empty_beam_between_disagreeing_samples_stays_unmeasured():
    angles = np.array([0.0, 1.9, 3.0])  # the beam at 1 deg has no sample; its neighbours see 1 m and 4 m
    ranges = np.array([1.0, 4.0, 4.0])
    scan = bin_scan(angles, ranges, 360, 0.15, 12.0, 0.0, 0.18, MountPose())
    by_deg = {round(-math.degrees(a)) % 360: r for a, r in zip(scan.angles(), scan.ranges)}
    assert np.isnan(by_deg[1]) and by_deg[0] == 1.0 and by_deg[2] == 4.0


def test_angle_jitter_backwards_costs_no_node():
    """Consecutive samples may step back a little (angle jitter): every node is kept, nothing counts as noise."""
    n = 400
    q6 = (np.arange(n) * rp.ANGLE_Q6_FULL // n) % rp.ANGLE_Q6_FULL
    q6[::7] = np.maximum(q6[::7] - 80, 0)  # every 7th sample 1.25 deg early: a step back from its predecessor
    wire = rp.encode_nodes(np.arange(n) == 0, np.full(n, 20), q6, np.full(n, 4000))
    p = rp.NodeStreamParser()
    got = np.concatenate([p.feed(wire[i : i + 97]).angle_q6 for i in range(0, len(wire), 97)])
    assert np.array_equal(got, q6) and (p.errors, p.skipped) == (0, 0)
