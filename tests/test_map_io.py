"""Tests of ROS map_server YAML+PGM I/O and PNG rendering."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from conftest import TURTLEBOT3

from mobika_server.errors import MapError
from mobika_server.mapping.grid import OccupancyGrid
from mobika_server.mapping.map_io import (
    MapMeta,
    load_map,
    load_map_with_meta,
    map_info,
    save_map,
)
from mobika_server.mapping.png import encode_png_gray, encode_png_rgba, render_map_png

TB3_YAML = TURTLEBOT3
YAML = (
    "image: {image}\nresolution: 0.1\norigin: [1.0, 2.0, 0.5]\nnegate: {negate}\n"
    "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
)


def tb3_pixels() -> np.ndarray:
    """The raw turtlebot3 PGM pixels (row 0 at the top), read without map_io."""
    raw = (TB3_YAML.parent / "turtlebot3_world.pgm").read_bytes()
    assert raw.startswith(b"P5\n# CREATOR") and b"\n384 384\n255\n" in raw
    return np.frombuffer(raw[-384 * 384 :], np.uint8).reshape(384, 384)


def write_map(tmp_path: Path, image: bytes, negate: int = 0, name: str = "m.pgm", extra: str = "") -> Path:
    (tmp_path / name).write_bytes(image)
    yaml = tmp_path / "m.yaml"
    yaml.write_text(YAML.format(image=name, negate=negate) + extra)
    return yaml


def decode_png(blob: bytes) -> tuple[int, int, int, np.ndarray]:
    """(width, height, colour type, filter-byte-prefixed scanlines), checking the signature and every CRC."""
    assert blob[:8] == b"\x89PNG\r\n\x1a\n"
    pos, chunks = 8, []
    while pos < len(blob):
        (length,) = struct.unpack(">I", blob[pos : pos + 4])
        kind, payload = blob[pos + 4 : pos + 8], blob[pos + 8 : pos + 8 + length]
        (crc,) = struct.unpack(">I", blob[pos + 8 + length : pos + 12 + length])
        assert crc == zlib.crc32(kind + payload) & 0xFFFFFFFF
        chunks.append((kind, payload))
        pos += 12 + length
    assert [k for k, _ in chunks][0] == b"IHDR" and chunks[-1] == (b"IEND", b"")
    width, height, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", chunks[0][1])
    assert depth == 8 and interlace == 0
    raw = zlib.decompress(b"".join(p for k, p in chunks if k == b"IDAT"))
    return width, height, ctype, np.frombuffer(raw, np.uint8).reshape(height, -1)


def test_turtlebot3_map_loads_with_ros_values_and_row_flip() -> None:
    grid, meta = load_map_with_meta(TB3_YAML)
    px = tb3_pixels()
    assert (grid.width, grid.height, grid.resolution, grid.origin) == (384, 384, 0.05, (-10.0, -10.0, 0.0))
    assert grid.data.dtype == np.int8 and meta.mode == "trinary" and meta.free_thresh == 0.196
    # 254 -> occ 1/255 < 0.196 free; 0 -> occ 1 > 0.65 occupied; 205 -> occ 0.19608 > 0.196 unknown.
    expected = np.select([px == 254, px == 0], [0, 100], -1)[::-1]
    assert np.array_equal(grid.data, expected)
    n = 384 * 384
    assert grid.fractions() == pytest.approx({"free": 7939 / n, "occupied": 795 / n, "unknown": 138722 / n})
    rows, cols = np.nonzero((px == 0) & (px[::-1] != 0))  # walls whose mirror row is not a wall
    assert rows.size and (grid.data[383 - rows, cols] == 100).all() and (grid.data[rows, cols] != 100).all()
    r, c = np.argwhere(px == 254)[0]
    assert grid.data[383 - r, c] == 0 and grid.world_to_cell(*grid.cell_to_world(383 - r, c)) == (383 - r, c)


def test_map_info_reports_geometry_and_fractions() -> None:
    info = map_info(load_map(TB3_YAML))
    assert info["width"] == info["height"] == 384 and info["resolution"] == 0.05
    assert info["origin"] == [-10.0, -10.0, 0.0]
    assert info["extent"] == pytest.approx([-10.0, -10.0, 9.2, 9.2])
    assert sum(info["fractions"].values()) == pytest.approx(1.0) and info["fractions"]["occupied"] > 0


@pytest.mark.parametrize(
    ("mode", "values"),
    [("trinary", [0, 100, -1]), ("scale", list(range(101))), ("raw", [-1, *range(101)])],
)
def test_round_trip_is_bit_exact(tmp_path: Path, mode: str, values: list[int]) -> None:
    rng = np.random.default_rng(7)
    data = rng.choice(np.array(values, np.int8), size=(23, 31))
    data[0, :] = values[0]
    grid = OccupancyGrid(data, 0.025, (-3.25, 1.125, 0.3))
    meta = save_map(grid, tmp_path / "out.yaml", mode=mode)
    back, back_meta = load_map_with_meta(tmp_path / "out.yaml")
    assert back.data.dtype == np.int8 and np.array_equal(back.data, data)
    assert (back.resolution, back.origin) == (0.025, (-3.25, 1.125, 0.3))
    assert back_meta == meta and meta.image == tmp_path / "out.pgm"


def test_saved_files_match_map_saver_layout(tmp_path: Path) -> None:
    data = np.array([[0, 100], [-1, 50]], np.int8)  # row 0 is the bottom of the map
    save_map(OccupancyGrid(data, 0.05, (-10.0, -10.0, 0.0)), tmp_path / "map.yaml", image_name="img.pgm")
    pgm = (tmp_path / "img.pgm").read_bytes()
    assert pgm.startswith(b"P5\n# CREATOR: ") and pgm.endswith(b"\n2 2\n255\n" + bytes([205, 205, 254, 0]))
    assert (tmp_path / "map.yaml").read_text().splitlines() == [
        "image: img.pgm", "mode: trinary", "resolution: 0.05", "origin: [-10.0, -10.0, 0.0]",
        "negate: 0", "occupied_thresh: 0.65", "free_thresh: 0.196",
    ]


def test_scale_and_raw_pixels_follow_nav2_saver(tmp_path: Path) -> None:
    grid = OccupancyGrid(np.array([[0, 30, 50, 100]], np.int8), 1.0)
    save_map(grid, tmp_path / "s.yaml", mode="scale")
    assert (tmp_path / "s.pgm").read_bytes()[-4:] == bytes([255, 179, 128, 0])
    save_map(OccupancyGrid(np.array([[0, 42, 100, -1]], np.int8), 1.0), tmp_path / "r.yaml", mode="raw")
    assert (tmp_path / "r.pgm").read_bytes()[-4:] == bytes([0, 42, 100, 255])


def test_scale_load_interpolates_between_thresholds(tmp_path: Path) -> None:
    yaml = write_map(tmp_path, b"P5 4 1 255\n" + bytes([255, 0, 127, 153]), extra="mode: scale\n")
    # 255 -> occ 0 -> free, 0 -> occ 1 -> occupied, in between rint((occ - free) / (occ - free span) * 100).
    occ = 1 - np.array([127, 153]) / 255
    expected = [0, 100, *np.rint((occ - 0.196) / (0.65 - 0.196) * 100).astype(int).tolist()]
    assert load_map(yaml).data.tolist() == [expected]


def test_save_rejects_lossy_settings(tmp_path: Path) -> None:
    grid = OccupancyGrid(np.array([[0, -1]], np.int8), 0.05)
    with pytest.raises(MapError, match="205"):
        save_map(grid, tmp_path / "a.yaml", free_thresh=0.25)  # nav2's default would reload unknown as free
    with pytest.raises(MapError, match="unknown cells"):
        save_map(grid, tmp_path / "b.yaml", mode="scale")
    with pytest.raises(MapError, match="mode"):
        save_map(grid, tmp_path / "c.yaml", mode="bogus")
    assert not list(tmp_path.iterdir())


def test_negate_inverts_shades(tmp_path: Path) -> None:
    yaml = write_map(tmp_path, b"P5\n3 1\n255\n" + bytes([0, 255, 205]), negate=1)
    assert load_map(yaml).data.tolist() == [[0, 100, 100]]
    assert load_map_with_meta(yaml)[1].negate is True


def test_ascii_pgm_with_comments(tmp_path: Path) -> None:
    pgm = b"P2\n# made by hand\n3 # width\n2\n# max\n255\n0 254 205\n# row 2\n254 254 0\n"
    grid = load_map(write_map(tmp_path, pgm))
    assert grid.data.tolist() == [[0, 0, 100], [100, 0, -1]]


def test_sixteen_bit_big_endian_pgm(tmp_path: Path) -> None:
    raw = np.array([65535, 0, 205 * 257, 65534], ">u2").tobytes()
    grid = load_map(write_map(tmp_path, b"P5\n4 1\n65535\n" + raw))
    assert grid.data.tolist() == [[0, 100, -1, 0]]


def test_ppm_channels_are_averaged(tmp_path: Path) -> None:
    rgb = bytes([255, 255, 255, 0, 0, 0, 255, 0, 0, 205, 205, 205])  # red averages to 85 -> occ 0.667
    grid = load_map(write_map(tmp_path, b"P6\n4 1\n255\n" + rgb, name="m.ppm"))
    assert grid.data.tolist() == [[0, 100, 100, -1]]


def test_relative_and_absolute_image_paths(tmp_path: Path) -> None:
    (tmp_path / "img").mkdir()
    yaml = write_map(tmp_path, b"P5\n1 1\n255\n\x00", name="img/a.pgm")
    assert load_map(yaml).data.tolist() == [[100]]
    yaml.write_text(YAML.format(image=tmp_path / "img" / "a.pgm", negate=0))
    grid, meta = load_map_with_meta(yaml)
    assert meta.image == tmp_path / "img" / "a.pgm" and grid.data.tolist() == [[100]]


def test_yaml_subset_quotes_comments_unknown_keys(tmp_path: Path) -> None:
    (tmp_path / "a b#1.pgm").write_bytes(b"P5\n1 1\n255\n\xfe")
    (tmp_path / "m.yaml").write_text(
        "---\n# a map\nimage: 'a b#1.pgm'  # quoted\nmode: \"raw\"\nresolution: 5e-2\n"
        "origin: [-1, 2.5,\n  0]\nnegate: false\noccupied_thresh: 1\nfree_thresh: 0\n"
        "elevation_image: e.pgm\nextra:\n  nested: [1, 2]\n"
    )
    grid, meta = load_map_with_meta(tmp_path / "m.yaml")
    assert meta == MapMeta(tmp_path / "a b#1.pgm", 0.05, (-1.0, 2.5, 0.0), False, 1.0, 0.0, "raw")
    assert grid.data.tolist() == [[-1]]  # raw 254 > 100 -> unknown, as nav2


@pytest.mark.parametrize(
    ("yaml_text", "message"),
    [
        (YAML.replace("resolution: 0.1", "resolution: -0.1"), "'resolution'"),
        (YAML.replace("resolution: 0.1\n", ""), "missing required key 'resolution'"),
        (YAML.replace("free_thresh: 0.196", "free_thresh: 0.7"), "'free_thresh'"),
        (YAML.replace("occupied_thresh: 0.65", "occupied_thresh: 1.5"), "'occupied_thresh'"),
        (YAML.replace("[1.0, 2.0, 0.5]", "[1.0, 2.0]"), "'origin'"),
        (YAML.replace("resolution: 0.1", "resolution: fine"), "'resolution'"),
        (YAML.replace("negate: {negate}", "negate: maybe"), "'negate'"),
        (YAML + "mode: fuzzy\n", "'mode'"),
        (YAML + "just text\n", "expected 'key: value'"),
        (YAML + "resolution: 0.2\n", "duplicate key 'resolution'"),
    ],
)
def test_bad_yaml_names_file_and_key(tmp_path: Path, yaml_text: str, message: str) -> None:
    (tmp_path / "m.pgm").write_bytes(b"P5\n1 1\n255\n\x00")
    yaml = tmp_path / "m.yaml"
    yaml.write_text(yaml_text.format(image="m.pgm", negate=0))
    with pytest.raises(MapError, match=message) as info:
        load_map(yaml)
    assert str(yaml) in str(info.value)


@pytest.mark.parametrize(
    ("image", "message"),
    [
        (b"P5\n4 4\n255\n" + bytes(10), "truncated image: 4x4 needs 16 bytes"),
        (b"P5\n4 4\n", "truncated"),
        (b"P5\n1 1\n255", "no pixel data"),
        (b"P7\n1 1\n255\n\x00", "not a PGM/PPM"),
        (b"P5\n4 x\n255\n", "height"),
        (b"P2\n2 1\n255\n7 300\n", "outside 0..maxval"),
        (b"P2\n2 1\n255\n7 a\n", "corrupt ASCII"),
        (b"P5\n1 1\n0\n\x00", "maxval 0"),
    ],
)
def test_corrupt_images_raise(tmp_path: Path, image: bytes, message: str) -> None:
    with pytest.raises(MapError, match=message) as info:
        load_map(write_map(tmp_path, image))
    assert "m.pgm" in str(info.value)


def test_missing_files_raise(tmp_path: Path) -> None:
    with pytest.raises(MapError, match="map YAML not found"):
        load_map(tmp_path / "nope.yaml")
    (tmp_path / "m.yaml").write_text(YAML.format(image="gone.pgm", negate=0))
    with pytest.raises(MapError, match=r"m\.yaml: key .image.: the map image .gone\.pgm.*does not exist"):
        load_map(tmp_path / "m.yaml")


def test_png_encoders_produce_decodable_images() -> None:
    gray = np.arange(12, dtype=np.uint8).reshape(3, 4)
    width, height, ctype, lines = decode_png(encode_png_gray(gray))
    assert (width, height, ctype) == (4, 3, 0) and not lines[:, 0].any()
    assert np.array_equal(lines[:, 1:], gray)
    rgba = np.arange(2 * 3 * 4, dtype=np.uint8).reshape(2, 3, 4)
    width, height, ctype, lines = decode_png(encode_png_rgba(rgba))
    assert (width, height, ctype) == (3, 2, 6) and np.array_equal(lines[:, 1:].reshape(2, 3, 4), rgba)
    with pytest.raises(ValueError):
        encode_png_gray(gray.astype(np.int16))


def test_render_map_png_is_north_up_with_map_saver_shades() -> None:
    data = np.array([[0, 100, -1], [50, 0, 0]], np.int8)  # grid row 0 is the south edge
    width, height, ctype, lines = decode_png(render_map_png(OccupancyGrid(data, 0.05)))
    assert (width, height, ctype) == (3, 2, 0)
    assert lines[:, 1:].tolist() == [[127, 254, 254], [254, 0, 205]]


def test_render_turtlebot3_matches_pgm() -> None:
    _, _, _, lines = decode_png(render_map_png(load_map(TB3_YAML)))
    assert np.array_equal(lines[:, 1:], tb3_pixels())


def test_a_missing_image_names_the_yaml_the_key_the_path_and_the_fix(tmp_path: Path) -> None:
    yaml = tmp_path / "home.yaml"
    yaml.write_text(YAML.format(image="/home/alice/maps/home.pgm", negate=0))
    with pytest.raises(MapError) as err:
        load_map(yaml)
    msg = str(err.value)
    assert str(yaml) in msg and "key 'image'" in msg and "/home/alice/maps/home.pgm" in msg
    assert "next to the YAML" in msg and "relative path" in msg and "image: home.pgm" in msg
    yaml.write_text(YAML.format(image="sub/gone.pgm", negate=0))
    with pytest.raises(MapError, match=r"relative to the YAML.*sub/gone\.pgm does not exist"):
        load_map(yaml)
