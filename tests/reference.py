"""Independent reference implementations the tests compare hdplan against.

Nothing here imports hdplan's geometry or planners: the graphs, distances, digital
segments, connectivity and sensing rules are rebuilt from the design page
(docs/design.md) and the Moving AI rules
(/work/shared/benchmarks/README.md) with numpy and scipy only.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence

import numpy as np
import numpy.typing as npt
import scipy.ndimage as ndi
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

Cell = tuple[int, ...]
BoolArray = npt.NDArray[np.bool_]

# Path lengths are sums of 1, sqrt(2), sqrt(3)...: two computations agree to this.
TOL = 1e-6


# -- the 3^m - 1 neighbourhood, rebuilt ------------------------------------------------


def offsets(m: int) -> npt.NDArray[np.int64]:
    """(3^m - 1, m) int: every offset with entries in {-1, 0, 1}, zero excluded."""
    grid = np.stack(np.meshgrid(*([np.array([-1, 0, 1])] * m), indexing="ij"), -1)
    out = grid.reshape(-1, m)
    return out[np.abs(out).sum(axis=1) > 0]


def sub_offsets(o: Sequence[int]) -> list[tuple[int, ...]]:
    """The non-zero corners of the axis-aligned box spanned by 0 and o (o included)."""
    axes = [i for i, v in enumerate(o) if v != 0]
    out = []
    for bits in itertools.product((0, 1), repeat=len(axes)):
        if any(bits):
            c = [0] * len(o)
            for i, b in zip(axes, bits, strict=True):
                c[i] = o[i] * b
            out.append(tuple(c))
    return out


def step_cost(a: Sequence[int], b: Sequence[int]) -> float:
    """Euclidean length of the offset between neighbouring cells a and b."""
    return math.sqrt(sum((int(x) - int(y)) ** 2 for x, y in zip(a, b, strict=True)))


def is_neighbour(a: Sequence[int], b: Sequence[int]) -> bool:
    return max(abs(int(x) - int(y)) for x, y in zip(a, b, strict=True)) == 1


def grid_graph(occupancy: BoolArray, corner_cutting: bool) -> sp.csr_matrix:
    """The explicit move graph over the free cells of a map, built by array shifts.

    Nodes are flat (C-order) indices of all cells; an edge a -> b of weight
    |b - a|_2 exists when b is a neighbour of a, both are free and, with corner
    cutting off, every corner of the box spanned by a and b is free too. Cells
    outside the grid are Obs.
    """
    occ = np.asarray(occupancy, dtype=bool)
    m = occ.ndim
    padded = np.pad(occ, 1, constant_values=True)
    idx = np.arange(occ.size).reshape(occ.shape)
    rows, cols, vals = [], [], []
    for o in offsets(m):
        ok = ~occ
        corners = sub_offsets(o) if not corner_cutting else [tuple(o)]
        for s in corners:
            shifted = tuple(slice(1 + d, n + 1 + d) for d, n in zip(s, occ.shape, strict=True))
            ok = ok & ~padded[shifted]
        src = idx[ok]
        if src.size == 0:
            continue
        dst_cells = np.stack(np.unravel_index(src, occ.shape), -1) + o
        dst = np.ravel_multi_index(tuple(dst_cells.T), occ.shape)
        rows.append(src)
        cols.append(dst)
        vals.append(np.full(src.size, math.sqrt(float(np.abs(o).sum()))))
    if not rows:
        return sp.csr_matrix((occ.size, occ.size))
    return sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(occ.size, occ.size),
    )


def shortest_lengths(
    occupancy: BoolArray, start: Cell, corner_cutting: bool, graph: sp.csr_matrix | None = None
) -> npt.NDArray[np.float64]:
    """Shortest path lengths from start to every cell (np.inf where unreachable)."""
    occ = np.asarray(occupancy, dtype=bool)
    g = grid_graph(occ, corner_cutting) if graph is None else graph
    s = int(np.ravel_multi_index(start, occ.shape))
    return np.asarray(dijkstra(g, directed=True, indices=s)).reshape(occ.shape)


def connected(occupancy: BoolArray, a: Cell, b: Cell, corner_cutting: bool) -> bool:
    """Whether free cells a and b lie in one component of the free space.

    Corner cutting: full 3^m - 1 connectivity. Without it, face connectivity: a
    diagonal move needs its whole box free, so it splits into face moves.
    """
    occ = np.asarray(occupancy, dtype=bool)
    m = occ.ndim
    structure = ndi.generate_binary_structure(m, m if corner_cutting else 1)
    labels, _ = ndi.label(~occ, structure=structure)
    return bool(labels[a] != 0 and labels[a] == labels[b])


# -- the digital segment and sensing, rebuilt -----------------------------------------


def seg_step(p: Sequence[int], g: Sequence[int]) -> Cell:
    """p + round-half-away-from-zero((g - p) / max|g - p|), per axis."""
    d = np.asarray(g, dtype=np.int64) - np.asarray(p, dtype=np.int64)
    big = np.abs(d).max()
    if big == 0:
        return tuple(int(x) for x in p)
    r = np.sign(d) * np.floor(np.abs(d) / big + 0.5)
    return tuple(int(x) for x in np.asarray(p, dtype=np.int64) + r.astype(np.int64))


def neighbour_cells(c: Sequence[int], shape: Sequence[int]) -> list[Cell]:
    """The in-grid neighbours of c."""
    out = []
    for o in offsets(len(c)):
        n = tuple(int(x) + int(d) for x, d in zip(c, o, strict=True))
        if all(0 <= x < s for x, s in zip(n, shape, strict=True)):
            out.append(n)
    return out


def box_corners(a: Sequence[int], b: Sequence[int]) -> list[Cell]:
    """Cells of the box spanned by neighbours a and b, a and b excluded."""
    o = [int(y) - int(x) for x, y in zip(a, b, strict=True)]
    out = []
    for s in sub_offsets(o):
        if list(s) != o:
            out.append(tuple(int(x) + d for x, d in zip(a, s, strict=True)))
    return out


def allowed_sensing(
    motion: Iterable[Cell],
    start: Cell,
    goal: Cell,
    shape: Sequence[int],
    lookahead: int,
    corner_cutting: bool,
) -> set[Cell]:
    """The cells a sensor-based planner may sense (docs/design.md, 2).

    The 3^m - 1 neighbours of every cell the robot stood on; the next ``lookahead``
    cells of the digital segment toward the goal from any such cell or neighbour
    (without corner cutting, also the box corners of those segment moves, which the
    movement rule needs to call a step free); and start and goal themselves, which
    ``hdplan.plan`` checks before planning.
    """
    stood = set(motion)
    allowed: set[Cell] = {start, goal}
    bases: set[Cell] = set(stood)
    for c in stood:
        nb = neighbour_cells(c, shape)
        allowed.update(nb)
        bases.update(nb)
    if lookahead > 0:
        for c in bases:
            cur = c
            for _ in range(lookahead):
                if cur == goal:
                    break
                nxt = seg_step(cur, goal)
                allowed.add(nxt)
                if not corner_cutting:
                    allowed.update(box_corners(cur, nxt))
                cur = nxt
    return {c for c in allowed if all(0 <= x < s for x, s in zip(c, shape, strict=True))}


def move_is_legal(occupancy: BoolArray, a: Cell, b: Cell, corner_cutting: bool) -> bool:
    """Whether a -> b is one legal move on the true map."""
    occ = np.asarray(occupancy, dtype=bool)

    def free(c: Cell) -> bool:
        return all(0 <= x < n for x, n in zip(c, occ.shape, strict=True)) and not occ[c]

    if not is_neighbour(a, b) or not free(a) or not free(b):
        return False
    return corner_cutting or all(free(c) for c in box_corners(a, b))


def first_illegal_move(
    occupancy: BoolArray, cells: Sequence[Cell], corner_cutting: bool
) -> tuple[int, Cell, Cell] | None:
    """(index, a, b) of the first illegal move along cells, or None if all are legal."""
    for i, (a, b) in enumerate(itertools.pairwise(cells)):
        if not move_is_legal(occupancy, a, b, corner_cutting):
            return i, a, b
    return None


def length(cells: Sequence[Cell]) -> float:
    """Sum of step costs along a sequence of neighbouring cells."""
    return math.fsum(step_cost(a, b) for a, b in itertools.pairwise(cells))


# -- worlds ----------------------------------------------------------------------------


class RecordingWorld:
    """An array world that records every cell it is asked about.

    It has no ``occupancy`` attribute, so an eager sensor classifies it through
    ``is_obs_many`` as well.
    """

    def __init__(self, occupancy: BoolArray) -> None:
        self._occ = np.asarray(occupancy, dtype=bool)
        self.asked: list[Cell] = []
        self.calls = 0

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(int(n) for n in self._occ.shape)

    def is_obs_many(self, cells: npt.NDArray[np.intp]) -> BoolArray:
        cells = np.asarray(cells, dtype=np.intp).reshape(-1, self._occ.ndim)
        self.calls += 1
        self.asked.extend(tuple(int(x) for x in c) for c in cells)
        assert ((cells >= 0) & (cells < np.array(self._occ.shape))).all(), "out-of-grid query"
        return self._occ[tuple(cells.T)].copy()


class FormulaWorld:
    """A lazy m-D world: Obs inside a few hyper-spheres and boxes, computed per query.

    Nothing of size prod(shape) is ever allocated.

    Args:
      n: Cells per axis.
      m: Dimensions.
      spheres: (centre, radius) pairs, in cells.
      boxes: (low, high) corner pairs, inclusive, in cells.
    """

    def __init__(
        self,
        n: int,
        m: int,
        spheres: Sequence[tuple[Sequence[float], float]],
        boxes: Sequence[tuple[Sequence[int], Sequence[int]]] = (),
    ) -> None:
        self._shape = (n,) * m
        self.centres = np.array([c for c, _ in spheres], dtype=np.float64).reshape(-1, m)
        self.radii = np.array([r for _, r in spheres], dtype=np.float64)
        self.lows = np.array([lo for lo, _ in boxes], dtype=np.int64).reshape(-1, m)
        self.highs = np.array([hi for _, hi in boxes], dtype=np.int64).reshape(-1, m)
        self.queries = 0

    @property
    def shape(self) -> tuple[int, ...]:
        return self._shape

    def is_obs_many(self, cells: npt.NDArray[np.intp]) -> BoolArray:
        c = np.asarray(cells, dtype=np.float64).reshape(-1, len(self._shape))
        self.queries += len(c)
        d2 = ((c[:, None, :] - self.centres[None, :, :]) ** 2).sum(-1)
        obs = (d2 <= self.radii[None, :] ** 2).any(axis=1)
        if len(self.lows):
            ci = c.astype(np.int64)[:, None, :]
            inside = ((ci >= self.lows[None]) & (ci <= self.highs[None])).all(-1)
            obs |= inside.any(axis=1)
        return np.asarray(obs, dtype=bool)


# -- maps ------------------------------------------------------------------------------


def random_map(rng: np.random.Generator, shape: Sequence[int], density: float) -> BoolArray:
    """Each cell Obs with probability ``density``."""
    return rng.random(tuple(shape)) < density


def boxes_map(
    rng: np.random.Generator, shape: Sequence[int], n_boxes: int, max_side: int
) -> BoolArray:
    """A map of n random axis-aligned boxes with sides 1..max_side."""
    occ = np.zeros(tuple(shape), dtype=bool)
    for _ in range(n_boxes):
        lo = [int(rng.integers(0, s)) for s in shape]
        side = [int(rng.integers(1, max_side + 1)) for _ in shape]
        occ[tuple(slice(a, a + w) for a, w in zip(lo, side, strict=True))] = True
    return occ


def dfs_maze(rng: np.random.Generator, rows: int, cols: int, extra_openings: int = 0) -> BoolArray:
    """A 2-D perfect maze of rows x cols rooms: see :func:`dfs_maze_nd`."""
    return dfs_maze_nd(rng, (rows, cols), extra_openings)


def dfs_maze_nd(
    rng: np.random.Generator, rooms: Sequence[int], extra_openings: int = 0
) -> BoolArray:
    """A perfect maze of the given rooms per axis, by randomised depth-first search.

    The array has 2 n + 1 cells on an axis of n rooms: rooms at all-odd indices,
    walls between them, corridors one cell wide. ``extra_openings`` random walls
    between two rooms are removed afterwards (loops).
    """
    rooms = tuple(int(n) for n in rooms)
    m = len(rooms)
    occ = np.ones(tuple(2 * n + 1 for n in rooms), dtype=bool)
    seen = np.zeros(rooms, dtype=bool)
    axis_steps = [tuple(d if i == k else 0 for i in range(m)) for k in range(m) for d in (1, -1)]
    first = tuple(int(rng.integers(n)) for n in rooms)
    stack = [first]
    seen[first] = True
    occ[tuple(2 * x + 1 for x in first)] = False
    while stack:
        cur = stack[-1]
        options = []
        for st in axis_steps:
            nxt = tuple(x + d for x, d in zip(cur, st, strict=True))
            if all(0 <= x < n for x, n in zip(nxt, rooms, strict=True)) and not seen[nxt]:
                options.append(nxt)
        if not options:
            stack.pop()
            continue
        nxt = options[int(rng.integers(len(options)))]
        seen[nxt] = True
        occ[tuple(2 * x + 1 for x in nxt)] = False
        occ[tuple(x + y + 1 for x, y in zip(cur, nxt, strict=True))] = False  # the wall
        stack.append(nxt)
    opened = 0
    while opened < extra_openings:
        c = tuple(int(rng.integers(1, 2 * n)) for n in rooms)
        if sum(x % 2 == 0 for x in c) == 1:  # a wall between two rooms, not a pillar
            occ[c] = False
            opened += 1
    return occ


def free_cells(occupancy: BoolArray) -> npt.NDArray[np.int64]:
    """(n, m) int: the free cells."""
    return np.argwhere(~np.asarray(occupancy, dtype=bool))


def pick_free(rng: np.random.Generator, occupancy: BoolArray, k: int = 2) -> list[Cell]:
    """k distinct random free cells."""
    free = free_cells(occupancy)
    idx = rng.choice(len(free), size=k, replace=False)
    return [tuple(int(x) for x in free[i]) for i in idx]
