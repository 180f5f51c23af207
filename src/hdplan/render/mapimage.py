"""Pictures of 2-D digital maps and results, like Figs. 2-6 of the paper.

Obs cells black, Free cells white, visited cells light gray, the path coloured,
start and goal marked with discs. With ``motion_heat`` the robot's motion is drawn
by how often it passed each cell (its S, cell by cell), light to dark on a log
scale, with a legend strip below the map. Built with numpy (one pixel block per cell) and
pillow (the markers), so a 512 x 512 map takes milliseconds.

The map is drawn as stored: ``occupancy[row, col]`` is the cell (row, col), row 0
at the top (``origin="upper"``); ``origin="lower"`` puts row 0 at the bottom, for
maps whose first index is y pointing up.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from hdplan.render._files import save_png

__all__ = ["MapColors", "heat_width", "map_picture", "save_map_picture"]

RGB = tuple[int, int, int]


@dataclasses.dataclass(frozen=True)
class MapColors:
    """Colours of a map picture, 8-bit RGB."""

    free: RGB = (255, 255, 255)
    obs: RGB = (0, 0, 0)
    visited: RGB = (185, 185, 185)
    motion: RGB = (120, 120, 120)
    path: RGB = (215, 35, 35)
    start: RGB = (20, 160, 40)
    goal: RGB = (30, 80, 230)
    #: ``motion_heat``: the colours of one pass and of the most passes.
    heat_low: RGB = (175, 215, 240)
    heat_high: RGB = (10, 25, 100)


#: Height of the legend strip of ``motion_heat`` pictures [pixels].
LEGEND_HEIGHT = 22


def _cells(
    cells: Sequence[Sequence[int]] | npt.ArrayLike, shape: tuple[int, int], what: str
) -> npt.NDArray[np.intp]:
    arr = np.asarray(cells)
    if arr.size == 0:
        return np.zeros((0, 2), dtype=np.intp)
    if arr.ndim != 2 or arr.shape[1] != 2 or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"{what} must be (n, 2) int cells (row, col), got {arr.dtype} {arr.shape}")
    if np.any(arr < 0) or np.any(arr >= np.asarray(shape)):
        raise ValueError(f"{what} has cells outside the {shape[0]}x{shape[1]} map")
    return arr.astype(np.intp)


def map_picture(
    occupancy_2d: npt.ArrayLike,
    path_cells: Sequence[Sequence[int]] | npt.ArrayLike = (),
    visited_cells: Sequence[Sequence[int]] | npt.ArrayLike = (),
    *,
    motion_cells: Sequence[Sequence[int]] | npt.ArrayLike = (),
    motion_heat: bool = False,
    heat_width: int = 1,
    scale: int = 1,
    marker_radius: int | None = None,
    origin: Literal["upper", "lower"] = "upper",
    colors: MapColors = MapColors(),
    periodic: Sequence[bool] = (False, False),
    axis_labels: tuple[str, str] | None = None,
) -> npt.NDArray[np.uint8]:
    """The picture of a 2-D map and a result, as an array.

    Args:
      occupancy_2d: (rows, cols) bool, True = Obs, indexed [row, col] = [y, x].
      path_cells: (n, 2) int, the path (row, col), start to goal.
      visited_cells: (n, 2) int, cells the planner visited.
      motion_cells: (n, 2) int, the robot's whole motion, drawn under the path
        (optional).
      motion_heat: Colour each motion cell by how many times the robot passed it
        (log scale, :attr:`MapColors.heat_low` to ``heat_high``) and add a legend
        strip of :data:`LEGEND_HEIGHT` pixels below the map.
      heat_width: With ``motion_heat``, draw the motion this many cells wide (odd,
        >= 1): a Free cell the robot did not pass takes the most passes within
        (heat_width - 1) / 2 cells, so a one-cell-wide motion shows on a large map.
        The legend says so.
      scale: Pixels per cell side, >= 1.
      marker_radius: Radius of the start and goal discs [pixels]; default
        max(3, 1.5 * scale, 1% of the picture's size).
      origin: "upper": row 0 at the top; "lower": row 0 at the bottom.
      colors: The colours.
      periodic: (rows, cols): True where the axis is circular (a continuous joint).
        Where the path crosses such an axis's seam (its two edges are one line),
        the crossing is drawn as one: the path runs out to the edge on one side and
        in from the other, each end marked with a triangle on the edge.
      axis_labels: (rows axis, columns axis) labels, written in a margin left of
        and below the picture (None: no margin).

    Returns:
      (rows * scale, cols * scale, 3) uint8 RGB (``motion_heat``: LEGEND_HEIGHT
      more rows; ``axis_labels``: :data:`LABEL_MARGIN` more rows and columns).
    """
    from PIL import Image, ImageDraw

    occ = np.asarray(occupancy_2d)
    if occ.ndim != 2 or occ.dtype != np.bool_:
        raise ValueError(f"occupancy_2d must be a 2-D bool array, got {occ.dtype} {occ.shape}")
    if int(scale) != scale or scale < 1:
        raise ValueError(f"scale must be an integer >= 1, got {scale}")
    if origin not in ("upper", "lower"):
        raise ValueError(f"origin must be 'upper' or 'lower', got {origin!r}")
    shape = (int(occ.shape[0]), int(occ.shape[1]))
    path = _cells(path_cells, shape, "path_cells")
    visited = _cells(visited_cells, shape, "visited_cells")
    motion = _cells(motion_cells, shape, "motion_cells")

    cells = np.empty((*shape, 3), dtype=np.uint8)
    cells[:] = colors.free
    cells[occ] = colors.obs
    if int(heat_width) != heat_width or heat_width < 1 or heat_width % 2 == 0:
        raise ValueError(f"heat_width must be an odd integer >= 1, got {heat_width}")
    passes = np.zeros(shape, dtype=np.int64)
    if motion_heat and len(motion):
        np.add.at(passes, (motion[:, 0], motion[:, 1]), 1)
        wide = _widened(passes, int(heat_width) // 2)
        passes = np.where((passes == 0) & ~occ, wide, passes)
    layers = ((visited, colors.visited), (motion, colors.motion), (path, colors.path))
    for layer, colour in layers:
        if not len(layer):
            continue
        if layer is motion and motion_heat:
            cells[passes > 0] = _heat(passes[passes > 0], int(passes.max()), colors)
        else:
            cells[layer[:, 0], layer[:, 1]] = colour
    if origin == "lower":
        cells = cells[::-1]
    s = int(scale)
    image = np.repeat(np.repeat(cells, s, axis=0), s, axis=1)
    if motion_heat:
        legend = _legend(image.shape[1], int(passes.max()), int(heat_width), colors)
        image = np.concatenate([image, legend])
    if len(path):
        h, w = image.shape[:2]
        radius = (
            marker_radius
            if marker_radius is not None
            else max(3, round(1.5 * s), round(0.01 * max(h, w)))
        )
        pil = Image.fromarray(image)
        draw = ImageDraw.Draw(pil)

        def centre(cell: npt.NDArray[np.intp]) -> tuple[float, float]:
            row = cell[0] if origin == "upper" else shape[0] - 1 - cell[0]
            return (cell[1] + 0.5) * s - 0.5, (row + 0.5) * s - 0.5

        for a, b, axis in seam_crossings(path, shape, periodic):
            _draw_crossing(draw, centre(a), centre(b), axis, a, shape, s, origin, colors.path)
        for cell, colour in ((path[0], colors.start), (path[-1], colors.goal)):
            cx, cy = centre(cell)
            draw.ellipse(
                (cx - radius, cy - radius, cx + radius, cy + radius), fill=colour,
                outline=(0, 0, 0),
            )  # fmt: skip
        image = np.asarray(pil, dtype=np.uint8)
    if axis_labels is not None:
        image = _with_axis_labels(image, axis_labels, map_height=shape[0] * s, origin=origin)
    return image


#: Width of the margins that hold the axis labels [pixels].
LABEL_MARGIN = 18


def seam_crossings(
    path: npt.NDArray[np.intp], shape: tuple[int, int], periodic: Sequence[bool]
) -> list[tuple[npt.NDArray[np.intp], npt.NDArray[np.intp], int]]:
    """(cell before, cell after, axis) for each step of the path across a circular
    axis's seam (from one edge of the map to the other)."""
    out = []
    for k in range(1, len(path)):
        a, b = path[k - 1], path[k]
        for axis in (0, 1):
            if periodic[axis] and abs(int(b[axis]) - int(a[axis])) > 1:
                out.append((a, b, axis))
    return out


def _draw_crossing(
    draw: Any,
    ca: tuple[float, float],
    cb: tuple[float, float],
    axis: int,
    a: npt.NDArray[np.intp],
    shape: tuple[int, int],
    s: int,
    origin: str,
    colour: RGB,
) -> None:
    """The path out of cell a to its edge and in from the opposite edge to cell b, with
    a triangle on each edge where it crosses."""
    width = max(1, s // 2)
    size = max(3, s)
    w, h = shape[1] * s - 1, shape[0] * s - 1
    if axis == 1:  # across the left/right seam
        out_x, in_x = (0.0, float(w)) if a[1] == 0 else (float(w), 0.0)
        ends = (((out_x, ca[1]), ca), ((in_x, cb[1]), cb))
    else:  # across the top/bottom seam (rows, drawn as stored or flipped)
        top = a[0] == 0 if origin == "upper" else a[0] == shape[0] - 1
        out_y, in_y = (0.0, float(h)) if top else (float(h), 0.0)
        ends = (((ca[0], out_y), ca), ((cb[0], in_y), cb))
    for (ex, ey), (cx, cy) in ends:
        draw.line((cx, cy, ex, ey), fill=colour, width=width)
        if axis == 1:
            tip = (ex, ey)
            inward = 1.0 if ex == 0.0 else -1.0
            poly = [tip, (ex + inward * size, ey - size), (ex + inward * size, ey + size)]
        else:
            tip = (ex, ey)
            inward = 1.0 if ey == 0.0 else -1.0
            poly = [tip, (ex - size, ey + inward * size), (ex + size, ey + inward * size)]
        draw.polygon(poly, fill=colour, outline=(0, 0, 0))


def _with_axis_labels(
    image: npt.NDArray[np.uint8], labels: tuple[str, str], *, map_height: int, origin: str
) -> npt.NDArray[np.uint8]:
    """The picture with a margin on the left (the rows' label, written upwards) and one
    below the map (the columns' label); a heat legend stays at the bottom."""
    from PIL import Image, ImageDraw

    rows_label, cols_label = labels
    h, w = image.shape[:2]
    m = LABEL_MARGIN
    out = np.full((h + m, w + m, 3), 255, dtype=np.uint8)
    out[:map_height, m:] = image[:map_height]
    out[map_height + m :, m:] = image[map_height:]  # the legend, if any, under the label
    pil = Image.fromarray(out)
    draw = ImageDraw.Draw(pil)
    arrow = "->"
    draw.text((m + 4, map_height + 3), f"{cols_label} {arrow}", fill=(0, 0, 0))
    side = Image.new("RGB", (map_height, m), (255, 255, 255))
    # Turned a quarter left, the text reads upwards: "->" points up, "<-" down.
    text = f"{rows_label} {arrow}" if origin == "lower" else f"<- {rows_label}"
    ImageDraw.Draw(side).text((4, 3), text, fill=(0, 0, 0))
    pil.paste(side.rotate(90, expand=True), (0, 0))
    return np.asarray(pil, dtype=np.uint8)


def heat_width(shape: Sequence[int]) -> int:
    """A ``heat_width`` that shows a one-cell-wide motion: 5 cells on maps of 256
    cells a side or more (a cell is then at most 2 pixels of a ~512-pixel picture)."""
    return 5 if max(shape) >= 256 else 1


def _heat(n: npt.NDArray[np.int64], most: int, colors: MapColors) -> npt.NDArray[np.uint8]:
    """Colours of pass counts n >= 1: heat_low at 1, heat_high at ``most``, log scale."""
    t = np.log(n) / np.log(most) if most > 1 else np.zeros(n.shape)
    lo, hi = np.asarray(colors.heat_low, float), np.asarray(colors.heat_high, float)
    return np.rint(lo + t[:, None] * (hi - lo)).astype(np.uint8)


def _widened(passes: npt.NDArray[np.int64], r: int) -> npt.NDArray[np.int64]:
    """The most passes within Chebyshev distance r of each cell."""
    if r == 0:
        return passes
    rows, cols = passes.shape
    padded = np.pad(passes, r)
    out = np.zeros_like(passes)
    for dr in range(2 * r + 1):
        for dc in range(2 * r + 1):
            np.maximum(out, padded[dr : dr + rows, dc : dc + cols], out=out)
    return out


def _legend(width: int, most: int, heat_width: int, colors: MapColors) -> npt.NDArray[np.uint8]:
    """The strip under a heat picture: the ramp, labelled 1 and ``most`` passes."""
    from PIL import Image, ImageDraw

    strip = np.full((LEGEND_HEIGHT, width, 3), 255, dtype=np.uint8)
    x0, x1 = width // 6, width // 2
    if x1 - x0 >= 2:
        n = np.rint(np.exp(np.linspace(0.0, np.log(max(most, 1)), x1 - x0))).astype(np.int64)
        strip[4 : LEGEND_HEIGHT - 8, x0:x1] = _heat(np.maximum(n, 1), most, colors)[None]
    pil = Image.fromarray(strip)
    draw = ImageDraw.Draw(pil)
    draw.text((max(0, x0 - 40), 3), "1 pass", fill=(0, 0, 0))
    wide = f" (motion drawn {heat_width} cells wide)" if heat_width > 1 else ""
    most_label = passes(most) if most > 1 else "(every cell passed once)"
    draw.text((x1 + 4, 3), f"{most_label}{wide}", fill=(0, 0, 0))
    return np.asarray(pil, dtype=np.uint8)


def passes(n: int) -> str:
    """'1 pass', '2 passes'."""
    return f"{n} pass" if n == 1 else f"{n} passes"


def save_map_picture(
    occupancy_2d: npt.ArrayLike,
    path_cells: Sequence[Sequence[int]] | npt.ArrayLike,
    visited_cells: Sequence[Sequence[int]] | npt.ArrayLike,
    out_path: str | os.PathLike[str],
    **options: Any,
) -> npt.NDArray[np.uint8]:
    """Write the picture of a 2-D map and a result as a PNG (atomically); see :func:`map_picture`.

    Args:
      occupancy_2d, path_cells, visited_cells: As for :func:`map_picture`.
      out_path: The PNG to write.
      options: :func:`map_picture`'s keyword options (``motion_cells``, ``scale``,
        ``origin``, ``colors``, ...), passed on as they are.

    Returns:
      The picture, (rows * scale, cols * scale, 3) uint8.
    """
    image = map_picture(occupancy_2d, path_cells, visited_cells, **options)
    save_png(image, out_path)
    return image
