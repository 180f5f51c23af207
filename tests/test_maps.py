"""Map and scenario files: the three Moving AI benchmarks, images, and malformed files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import BENCHMARKS
from hdplan import maps
from hdplan.errors import MapFormatError

BENCH = BENCHMARKS
needs_benchmarks = pytest.mark.skipif(
    not BENCH.is_dir(),
    reason=f"Moving AI benchmark folder not found at {BENCH} (set HDPLAN_BENCHMARKS)",
)


def _raw_rows(path: Path) -> list[str]:
    lines = path.read_text().splitlines()
    i = next(k for k, line in enumerate(lines) if line.strip() == "map")
    return lines[i + 1 :]


@needs_benchmarks
def test_arena_map_and_scenarios() -> None:
    occ = maps.load(BENCH / "arena.map")
    assert occ.shape == (49, 49) and occ.dtype == np.bool_
    rows = _raw_rows(BENCH / "arena.map")
    for y in (0, 11, 24, 48):
        expected = [ch in maps.BLOCKED for ch in rows[y]]
        assert occ[y].tolist() == expected
    scen = maps.load_scenarios(BENCH / "arena.map.scen")
    assert len(scen) == 160
    # First problem: "0 maps/dao/arena.map 49 49 1 11 1 12 1" -> (x, y) = (1, 11) -> (11, 1).
    assert scen[0].start == (11, 1) and scen[0].goal == (12, 1)
    assert scen[0].optimal == 1.0 and scen[0].bucket == 0
    assert scen[2].optimal == pytest.approx(3.41421, abs=1e-9)
    assert all(not occ[s.start] and not occ[s.goal] for s in scen)


@needs_benchmarks
def test_maze512_map_and_scenarios() -> None:
    occ = maps.load(BENCH / "maze512-1-1.map")
    assert occ.shape == (512, 512)
    scen = maps.load_scenarios(BENCH / "maze512-1-1.map.scen")
    assert len(scen) == 15570
    # Second problem: "... 471 335 469 339 6": start (x, y) = (471, 335).
    assert scen[1].start == (335, 471) and scen[1].goal == (339, 469)
    assert scen[1].optimal == 6.0 and scen[1].bucket == 1
    assert all(not occ[s.start] and not occ[s.goal] for s in scen)
    assert max(s.bucket for s in scen) == 1557
    # Index convention, checked on a raw row: row y is line y, column x its character.
    rows = _raw_rows(BENCH / "maze512-1-1.map")
    y, x = 335, 471
    assert (rows[y][x] in maps.BLOCKED) == bool(occ[y, x]) and rows[y][x] in maps.PASSABLE


@needs_benchmarks
def test_simple_3dmap_and_scenarios() -> None:
    occ = maps.load(BENCH / "Simple.3dmap")
    assert occ.shape == (105, 132, 105)
    assert int(occ.sum()) == 512
    first = (BENCH / "Simple.3dmap").read_text().splitlines()[1]
    assert occ[tuple(int(v) for v in first.split())]
    scen = maps.load_scenarios(BENCH / "Simple.3dmap.3dscen")
    assert len(scen) == 10000
    assert scen[0].start == (56, 76, 52) and scen[0].goal == (48, 85, 45)
    assert scen[0].optimal == pytest.approx(15.31710829, abs=1e-9)
    assert scen[0].bucket == -1
    assert all(not occ[s.start] and not occ[s.goal] for s in scen)


def test_png_map_reads_back(tmp_path: Path) -> None:
    from PIL import Image

    rng = np.random.default_rng(0)
    occ = rng.random((13, 21)) < 0.3
    grey = np.where(occ, 20, 235).astype(np.uint8)
    path = tmp_path / "map.png"
    Image.fromarray(grey).save(path)
    back = maps.load(path)
    assert back.shape == (13, 21) and back.dtype == np.bool_
    assert np.array_equal(back, occ)
    # Colour images are converted to grey; the threshold is a grey level.
    rgb = np.stack([grey, grey, grey], axis=-1)
    Image.fromarray(rgb).save(tmp_path / "rgb.png")
    assert np.array_equal(maps.load(tmp_path / "rgb.png"), occ)
    assert not maps.load(path, threshold=10).any()
    assert maps.load(path, threshold=250).all()
    assert maps.is_map_file(path) and not maps.is_map_file(tmp_path / "x.txt")


def test_small_map_text_round_trip(tmp_path: Path) -> None:
    text = "type octile\nheight 3\nwidth 4\nmap\n.@..\nT.GS\n..WO\n"
    (tmp_path / "t.map").write_text(text)
    occ = maps.load(tmp_path / "t.map")
    expected = [[0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 1]]
    assert occ.astype(int).tolist() == expected
    (tmp_path / "t.3dmap").write_text("voxel 3 4 5\n0 0 0\n2 3 4\n")
    vox = maps.load(tmp_path / "t.3dmap")
    assert vox.shape == (3, 4, 5) and vox.sum() == 2 and vox[2, 3, 4] and vox[0, 0, 0]
    (tmp_path / "t.scen").write_text("version 1\n3\tt.map\t4\t3\t0\t0\t3\t2\t4.41421\n")
    [s] = maps.load_scenarios(tmp_path / "t.scen")
    assert s.start == (0, 0) and s.goal == (2, 3) and s.bucket == 3


BAD_FILES = [
    ("nomap.map", "type octile\nheight 2\nwidth 2\n", "no 'map' line"),
    ("rowsnomap.map", "type octile\nheight 1\nwidth 2\n..\n", "4: expected a header line"),
    ("noheight.map", "type octile\nwidth 2\nmap\n..\n..\n", "integer 'height' and 'width'"),
    ("short.map", "type octile\nheight 3\nwidth 2\nmap\n..\n..\n", "found 2 rows"),
    ("narrow.map", "type octile\nheight 2\nwidth 3\nmap\n...\n..\n", "row has 2 characters"),
    ("terrain.map", "type octile\nheight 1\nwidth 2\nmap\n.x\n", "unknown terrain character"),
    ("header.map", "type octile extra\nheight 1\nwidth 1\nmap\n.\n", "expected a header line"),
    ("bad.3dmap", "voxels 2 2 2\n0 0 0\n", "starts with 'voxel X Y Z'"),
    ("outside.3dmap", "voxel 2 2 2\n0 0 2\n", "outside"),
    ("letters.3dmap", "voxel 2 2 2\n0 a 1\n", "'x y z' integers"),
    ("cols.3dmap", "voxel 2 2 2\n0 0\n", "'x y z'"),
    ("noversion.scen", "1\tm.map\t2\t2\t0\t0\t1\t1\t1.4\n", "'version' line"),
    ("fields.scen", "version 1\n1\tm.map\t2\t2\t0\t0\n", "expected 9 fields"),
    ("numbers.scen", "version 1\n1\tm.map\t2\t2\ta\t0\t1\t1\t1.4\n", "cannot read the numbers"),
    ("fields.3dscen", "version 1\nm.3dmap\n1 2 3\n", "expected 8 fields"),
    ("image.png", "this is not a png", "cannot read the image"),
    ("map.txt", "whatever", "unknown map format '.txt'"),
]


@pytest.mark.parametrize(("name", "text", "message"), BAD_FILES, ids=[b[0] for b in BAD_FILES])
def test_malformed_files_raise_with_the_path(
    tmp_path: Path, name: str, text: str, message: str
) -> None:
    path = tmp_path / name
    path.write_text(text)
    load = maps.load_scenarios if "scen" in name else maps.load
    with pytest.raises(MapFormatError, match=message) as info:
        load(path)
    assert str(path) in str(info.value)


def test_missing_files_raise_with_the_path(tmp_path: Path) -> None:
    for fn in (maps.load, maps.load_scenarios):
        missing = tmp_path / "missing.map"
        with pytest.raises(MapFormatError, match="not found") as info:
            fn(missing)
        assert str(missing) in str(info.value)
