"""The 2-D map of Table 1: its generator, the shipped file, and its README text.

:func:`draw_paper_map` draws ``models/maps/paper512.png`` (resembling the paper's
Fig. 2-6) deterministically; ``scripts/make_paper_map.py`` calls it.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import numpy.typing as npt

from hdplan import maps
from hdplan.files import atomic_output
from hdplan.grid import Cell
from hdplan.reproduce._common import TIMES, BoolGrid, template
from hdplan.targets import models_dir

PAPER_MAP_NAME = "paper512.png"
PAPER_MAP_SHAPE = (512, 512)
#: Start and goal of Table 1 on the paper map, (row, col): lower left, upper right.
PAPER_MAP_START: Cell = (472, 40)
PAPER_MAP_GOAL: Cell = (40, 472)
PAPER_MAP_SEED = 1999
#: The paper's Obs cells (32368 of 262144, 12.35 %); random obstacles are added until reached.
PAPER_MAP_OBS = 32368
#: Random obstacles keep this far from every other obstacle [cells].
PAPER_MAP_CLEARANCE = 10.0
#: ... and this far from start and goal [cells].
PAPER_MAP_KEEP_OUT = 30.0

# The designed concave obstacles, in a frame (u, v) [cells]: u along the segment from
# start to goal, v across it (toward the lower right). Each is a list of bars
# ((u0, v0), (u1, v1), half width); a bar is the rectangle around its segment,
# extended by its half width at both ends (so bars meet in square corners).
_Bar = tuple[tuple[float, float], tuple[float, float], float]
PAPER_MAP_SHAPES: Mapping[str, tuple[_Bar, ...]] = {
    # A cup (U) across the straight line, its mouth toward the start: the robot
    # walks into it, and a greedy search floods it before it finds a way round.
    "cup": (
        ((150, -75), (150, 75), 9),
        ((150, -75), (70, -75), 9),
        ((150, 75), (70, 75), 9),
    ),
    # A long wall across the map with a pocket (two teeth) facing the start; it ends
    # 40-50 cells from the upper left border and far from the lower right corner.
    "wall with pocket": (
        ((330, -280), (330, 140), 10),
        ((330, -65), (265, -65), 10),
        ((330, 65), (265, 65), 10),
    ),
    # A chevron (V) pointing at the goal, open toward the start.
    "chevron": (
        ((525, 0), (470, -65), 9),
        ((525, 0), (470, 65), 9),
    ),
}


def _frame(start: Cell, goal: Cell) -> tuple[npt.NDArray[np.float64], ...]:
    """Origin and unit axes (u toward the goal, v across) in (x, y) = (col, row)."""
    s = np.array([start[1], start[0]], dtype=np.float64)
    g = np.array([goal[1], goal[0]], dtype=np.float64)
    u = (g - s) / np.linalg.norm(g - s)
    v = np.array([-u[1], u[0]])
    if v[0] + v[1] < 0:  # v toward the lower right (x and y growing)
        v = -v
    return s, u, v


def _bar_mask(
    xx: npt.NDArray[np.float64],
    yy: npt.NDArray[np.float64],
    p0: npt.NDArray[np.float64],
    p1: npt.NDArray[np.float64],
    half_width: float,
) -> BoolGrid:
    d = p1 - p0
    length = float(np.linalg.norm(d))
    t = d / length
    n = np.array([-t[1], t[0]])
    rx, ry = xx - p0[0], yy - p0[1]
    a = rx * t[0] + ry * t[1]
    b = rx * n[0] + ry * n[1]
    return np.asarray((a >= -half_width) & (a <= length + half_width) & (np.abs(b) <= half_width))


def _rotated(
    xx: npt.NDArray[np.float64], yy: npt.NDArray[np.float64], c: npt.NDArray[np.float64], ang: float
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    ca, sa = math.cos(ang), math.sin(ang)
    rx, ry = xx - c[0], yy - c[1]
    return rx * ca + ry * sa, -rx * sa + ry * ca


def _free_components(occ: BoolGrid) -> int:
    from scipy import ndimage

    _, k = ndimage.label(~occ, structure=np.ones((3, 3), dtype=bool))
    return int(k)


def draw_paper_map(seed: int = PAPER_MAP_SEED, *, designed: bool = True) -> BoolGrid:
    """The 2-D map of Table 1, drawn deterministically (no tuning to any result).

    512 x 512 cells, True = Obs, indexed [row, col]. First the designed concave
    obstacles of :data:`PAPER_MAP_SHAPES` (a cup, a long wall with a pocket, a
    chevron), placed across the line from :data:`PAPER_MAP_START` (lower left) to
    :data:`PAPER_MAP_GOAL` (upper right). Then seeded random convex obstacles
    (``numpy.random.default_rng(seed)``): ellipses with semi-axes of 16-48 cells or
    rectangles with half sides of 12-40 cells, any orientation, centres uniform
    over the map. A candidate is skipped when it comes within
    :data:`PAPER_MAP_CLEARANCE` cells of another obstacle or within
    :data:`PAPER_MAP_KEEP_OUT` cells of start or goal, or when it would split the
    Free cells into more than one 8-connected region. Obstacles are added until
    the map has at least the paper's :data:`PAPER_MAP_OBS` Obs cells (the last one
    overshoots a little).

    Pure numpy geometry on cell centres, so the picture does not depend on a
    drawing library's rasteriser.

    With ``designed=False`` the map has only the seeded random obstacles (the
    random maps of the Table-1 sweep), drawn by the same rules.
    """
    from scipy import ndimage

    h, w = PAPER_MAP_SHAPE
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
    origin, u, v = _frame(PAPER_MAP_START, PAPER_MAP_GOAL)

    def at(uv: tuple[float, float]) -> npt.NDArray[np.float64]:
        return np.asarray(origin + uv[0] * u + uv[1] * v, dtype=np.float64)

    occ = np.zeros((h, w), dtype=bool)
    for bars in PAPER_MAP_SHAPES.values() if designed else ():
        for p0, p1, half_width in bars:
            occ |= _bar_mask(xx, yy, at(p0), at(p1), half_width)

    keep_out = np.zeros((h, w), dtype=bool)
    for cell in (PAPER_MAP_START, PAPER_MAP_GOAL):
        keep_out |= (yy - cell[0]) ** 2 + (xx - cell[1]) ** 2 <= PAPER_MAP_KEEP_OUT**2
    if (occ & keep_out).any() or _free_components(occ) != 1:
        raise AssertionError("the designed obstacles must leave start and goal free and joined")

    rng = np.random.default_rng(seed)
    near = ndimage.distance_transform_edt(~occ) <= PAPER_MAP_CLEARANCE
    for _ in range(10000):
        if occ.sum() >= PAPER_MAP_OBS:
            break
        centre = rng.uniform(0, [w, h])
        ang = float(rng.uniform(0, math.pi))
        a, b = _rotated(xx, yy, centre, ang)
        if rng.random() < 0.5:
            ra, rb = rng.uniform(16, 48, 2)
            blob = (a / ra) ** 2 + (b / rb) ** 2 <= 1
        else:
            ha, hb = rng.uniform(12, 40, 2)
            blob = (np.abs(a) <= ha) & (np.abs(b) <= hb)
        if (blob & (near | keep_out)).any():
            continue
        candidate = occ | blob
        if _free_components(candidate) != 1:
            continue
        occ = candidate
        near = ndimage.distance_transform_edt(~occ) <= PAPER_MAP_CLEARANCE
    return occ


def paper_map_path() -> Path:
    """The shipped Table-1 map, ``models/maps/paper512.png``."""
    return models_dir() / "maps" / PAPER_MAP_NAME


def load_paper_map() -> BoolGrid:
    """The shipped Table-1 map, True = Obs, [row, col] (dark pixels are Obs)."""
    return maps.load(paper_map_path())


def map_png(occ: BoolGrid) -> npt.NDArray[np.uint8]:
    """The picture a map file holds: black Obs, white Free, one pixel a cell."""
    return np.where(np.asarray(occ, dtype=bool), 0, 255).astype(np.uint8)


def save_map_png(occ: BoolGrid, path: str | os.PathLike[str]) -> Path:
    """Write a map as a greyscale PNG that :func:`hdplan.maps.load` reads back."""
    from PIL import Image

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(out) as tmp:
        Image.fromarray(map_png(occ), mode="L").save(tmp, format="PNG")
    return out


def paper_map_readme(occ: BoolGrid) -> str:
    """``models/maps/README.md``: what the map is, its start and goal, how it was made."""
    n = occ.size
    obs = int(occ.sum())
    shapes = "\n".join(
        f"   - {name}: " + "; ".join(f"bar u,v {a} to {b}, half width {hw}" for a, b, hw in bars)
        for name, bars in PAPER_MAP_SHAPES.items()
    )
    return template("paper_map_readme.md").format(
        name=PAPER_MAP_NAME,
        rows=occ.shape[0],
        cols=occ.shape[1],
        times=TIMES,
        obs=obs,
        n=n,
        share=100 * obs / n,
        free=n - obs,
        start=PAPER_MAP_START,
        goal=PAPER_MAP_GOAL,
        start_arg=",".join(map(str, PAPER_MAP_START)),
        goal_arg=",".join(map(str, PAPER_MAP_GOAL)),
        seed=PAPER_MAP_SEED,
        shapes=shapes,
        clearance=PAPER_MAP_CLEARANCE,
        keep_out=PAPER_MAP_KEEP_OUT,
    )
