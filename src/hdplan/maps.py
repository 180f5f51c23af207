"""Plain 2-D and 3-D maps: Moving AI benchmark files and images.

Array conventions: 2-D maps are indexed [row, column] = [y, x]; 3-D voxel maps
[x, y, z]. True = Obs. Scenario start and goal come back as index tuples into the
array (so a 2-D problem's (x, y) becomes (y, x)).
"""

from __future__ import annotations

import dataclasses
import io
import os
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hdplan.errors import MapFormatError
from hdplan.files import check_regular_input
from hdplan.grid import Cell
from hdplan.numtext import parse_float, parse_int

# The largest map read [cells]: a bool array of this size takes 1 GiB.
MAX_CELLS = 1 << 30

PASSABLE = frozenset(".GS")
BLOCKED = frozenset("@OTW")
IMAGE_SUFFIXES = (".png", ".bmp", ".gif", ".jpg", ".jpeg", ".tif", ".tiff", ".pgm", ".pbm")
MAP_SUFFIXES = (".map", ".3dmap", *IMAGE_SUFFIXES)


@dataclasses.dataclass(frozen=True)
class Scenario:
    """One benchmark problem.

    Attributes:
      start, goal: Index tuples into the map array.
      optimal: The file's optimal path length [cells] (no corner cutting).
      bucket: The 2-D file's bucket number (-1 for 3-D files).
    """

    start: Cell
    goal: Cell
    optimal: float
    bucket: int = -1


def is_map_file(path: str | os.PathLike[str]) -> bool:
    """Whether a path names a map file this module reads (by its suffix)."""
    return Path(path).suffix.lower() in MAP_SUFFIXES


def load(path: str | os.PathLike[str], *, threshold: int = 128) -> npt.NDArray[np.bool_]:
    """Read a map file into a boolean occupancy array (True = Obs).

    Images: a pixel is Obs when its grey level, scaled by the image's bit depth to
    [0, 255] (16-bit greyscale too), is below ``threshold``; a pixel that is more
    than half transparent (alpha < 50 %) is Free whatever its colour.

    Args:
      path: A Moving AI ``.map`` or ``.3dmap`` file, or an image (dark = Obs).
      threshold: Image pixels darker than this grey level [0, 255] are Obs.

    Raises:
      MapFormatError: The file cannot be read, or has more than :data:`MAX_CELLS`
        cells (the message gives the size).
    """
    p = Path(path)
    check_regular_input(p, "map file", MapFormatError)
    suffix = p.suffix.lower()
    if suffix == ".map":
        return _load_map(p)
    if suffix == ".3dmap":
        return _load_3dmap(p)
    if suffix in IMAGE_SUFFIXES:
        return _load_image(p, threshold)
    raise MapFormatError(
        f"{p}: unknown map format {suffix!r}; expected one of {', '.join(MAP_SUFFIXES)}"
    )


def load_scenarios(path: str | os.PathLike[str]) -> list[Scenario]:
    """Read a Moving AI ``.scen`` (2-D) or ``.3dscen`` (3-D) scenario file."""
    p = Path(path)
    check_regular_input(p, "scenario file", MapFormatError)
    lines = _read_lines(p)
    if not lines or not lines[0].strip().lower().startswith("version"):
        raise MapFormatError(f"{p}: a scenario file starts with a 'version' line")
    if p.suffix.lower() == ".3dscen":
        return _parse_3dscen(p, lines)
    return _parse_scen(p, lines)


def _fail(p: Path, lineno: int, what: str) -> MapFormatError:
    return MapFormatError(f"{p}:{lineno}: {what}")


def _read_lines(p: Path) -> list[str]:
    """The file's lines; a map or scenario file is ASCII text (UTF-8 is accepted)."""
    try:
        return p.read_bytes().decode("utf-8").splitlines()
    except UnicodeDecodeError as e:
        line = p.read_bytes()[: e.start].count(b"\n") + 1
        raise _fail(
            p, line, f"byte 0x{e.object[e.start]:02x} is not text (UTF-8); is this a map file?"
        ) from None


def _load_map(p: Path) -> npt.NDArray[np.bool_]:
    lines = _read_lines(p)
    header: dict[str, str] = {}
    i = 0
    while i < len(lines) and lines[i].strip().lower() != "map":
        parts = lines[i].split()
        if len(parts) == 2:
            key = parts[0].lower()
            if key in header:
                raise _fail(p, i + 1, f"a second {parts[0]!r} line; the header gives it once")
            header[key] = parts[1]
        elif parts:
            raise _fail(p, i + 1, f"expected a header line 'key value' or 'map', got {lines[i]!r}")
        i += 1
    if i == len(lines):
        raise MapFormatError(f"{p}: no 'map' line; is this a Moving AI .map file?")
    try:
        height, width = parse_int(header["height"]), parse_int(header["width"])
    except (KeyError, ValueError):
        raise MapFormatError(f"{p}: the header needs integer 'height' and 'width'") from None
    _check_size(p, (height, width))
    rows = lines[i + 1 : i + 1 + height]
    if len(rows) != height:
        raise MapFormatError(f"{p}: header says height {height}, found {len(rows)} rows")
    after = enumerate(lines[i + 1 + height :], start=i + 2 + height)
    extra = [n for n, row in after if row.strip()]
    if extra:
        raise _fail(
            p, extra[0], f"more rows than the header's height {height}; fix the height or the rows"
        )
    occ = np.zeros((height, width), dtype=bool)
    for y, row in enumerate(rows):
        if len(row) != width:
            raise _fail(p, i + 2 + y, f"row has {len(row)} characters, header says width {width}")
        for x, ch in enumerate(row):
            if ch in BLOCKED:
                occ[y, x] = True
            elif ch not in PASSABLE:
                raise _fail(p, i + 2 + y, f"unknown terrain character {ch!r} at x={x}")
    return occ


def _load_3dmap(p: Path) -> npt.NDArray[np.bool_]:
    lines = _read_lines(p)
    first = lines[0].split() if lines else []
    if len(first) != 4 or first[0].lower() != "voxel":
        raise MapFormatError(f"{p}: a .3dmap starts with 'voxel X Y Z'")
    try:
        shape = tuple(parse_int(v) for v in first[1:])
    except ValueError:
        raise MapFormatError(f"{p}: a .3dmap starts with 'voxel X Y Z' (integers)") from None
    _check_size(p, shape)
    body = "\n".join(lines[1:])
    if not body.isascii():  # np.loadtxt would read Unicode digits as numbers
        n = next(k for k, line in enumerate(lines[1:], start=2) if not line.isascii())
        raise _fail(p, n, "expected 'x y z' integers in ASCII digits")
    try:
        coords = (
            np.loadtxt(io.StringIO(body), dtype=np.int64, ndmin=2)
            if body.strip()
            else np.zeros((0, 3), dtype=np.int64)
        )
    except ValueError as e:
        raise MapFormatError(f"{p}: expected lines of 'x y z' integers ({e})") from None
    occ = np.zeros(shape, dtype=bool)
    if coords.size:
        if coords.shape[1] != 3:
            raise MapFormatError(f"{p}: expected lines of 'x y z', got {coords.shape[1]} columns")
        if (coords < 0).any() or (coords >= np.array(shape)).any():
            raise MapFormatError(f"{p}: a blocked voxel lies outside {shape}")
        occ[tuple(coords.T)] = True
    return occ


def _load_image(p: Path, threshold: int) -> npt.NDArray[np.bool_]:
    import warnings

    from PIL import Image, UnidentifiedImageError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(p) as im:
                w, h = im.size
                _check_size(p, (h, w))
                grey, alpha = _grey_and_alpha(im)
    except (Image.DecompressionBombError, Image.DecompressionBombWarning):
        raise MapFormatError(
            f"{p}: the image is too large to read safely (more than "
            f"{Image.MAX_IMAGE_PIXELS:,} pixels, Pillow's limit); use a smaller image"
        ) from None
    except (UnidentifiedImageError, OSError) as e:
        raise MapFormatError(f"{p}: cannot read the image ({e})") from None
    obs = grey < threshold
    if alpha is not None:
        obs &= alpha >= 0.5  # transparent pixels are Free
    return np.asarray(obs, dtype=bool)


def _grey_and_alpha(im: Any) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64] | None]:
    """Grey level in [0, 255] scaled by the bit depth, and alpha in [0, 1] (or None)."""
    if im.mode in ("I;16", "I;16L", "I;16B", "I;16N", "I"):  # 16-bit greyscale
        raw = np.asarray(im, dtype=np.float64)
        return raw * (255.0 / 65535.0), None
    if im.mode == "F":
        raise MapFormatError("floating-point images are not maps; save it as 8 or 16 bit")
    has_alpha = im.mode in ("RGBA", "LA", "PA", "La", "RGBa") or "transparency" in im.info
    if has_alpha:
        la = np.asarray(im.convert("RGBA").convert("LA"), dtype=np.float64)
        return la[..., 0], la[..., 1] / 255.0
    return np.asarray(im.convert("L"), dtype=np.float64), None


def _check_size(p: Path, shape: tuple[int, ...]) -> None:
    if any(n < 1 for n in shape):
        raise MapFormatError(f"{p}: every size must be >= 1, got {' x '.join(map(str, shape))}")
    cells = 1
    for n in shape:
        cells *= n
    if cells > MAX_CELLS:
        raise MapFormatError(
            f"{p}: {' x '.join(map(str, shape))} = {cells:,} cells is more than the "
            f"{MAX_CELLS:,} a map may have"
        )


def _parse_scen(p: Path, lines: list[str]) -> list[Scenario]:
    out = []
    for n, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        f = line.split("\t") if "\t" in line else line.split()
        if len(f) < 9:
            raise _fail(p, n, f"expected 9 fields, got {len(f)}")
        try:
            sx, sy, gx, gy = (parse_int(v) for v in f[4:8])
            out.append(Scenario((sy, sx), (gy, gx), parse_float(f[8]), parse_int(f[0])))
        except ValueError:
            raise _fail(p, n, f"cannot read the numbers in {line!r}") from None
    return out


def _parse_3dscen(p: Path, lines: list[str]) -> list[Scenario]:
    out = []
    for n, line in enumerate(lines[2:], start=3):
        f = line.split()
        if not f:
            continue
        if len(f) < 7:
            raise _fail(p, n, f"expected 8 fields, got {len(f)}")
        try:
            v = [parse_int(x) for x in f[:6]]
            out.append(Scenario(tuple(v[:3]), tuple(v[3:6]), parse_float(f[6])))
        except ValueError:
            raise _fail(p, n, f"cannot read the numbers in {line!r}") from None
    return out
