"""Geometry of the digital map: neighbourhoods, move costs, the piecewise L2 metric,
the digital segment toward a goal, and the two movement rules.

Cells are tuples of ints, one per axis. Everything here works for any dimension
m >= 2 and any number of cells per axis.

Circular axes (continuous joints)
---------------------------------
An axis may be circular: its last cell's neighbour is its first (a continuous
joint, whose range is one full turn). Every function whose answer depends on it
takes ``periods``, one entry per axis: the axis's number of cells when it is
circular, 0 when it is a line; the empty tuple ``()`` (the default) means "no
circular axis" and runs exactly the code of a plain grid, so that results on maps
without circular axes are unchanged bit for bit. Build it with :func:`make_periods`
(``Problem.periods`` does). With circular axes:

- :func:`wrap` brings a cell's index back into [0, n) on each circular axis; every
  cell a planner meets is wrapped, so cells stay in the grid and are hashable keys.
- :func:`neighbours` / :func:`neighbour_steps` wrap the 3^m - 1 neighbours (across
  the seam); a circular axis needs n >= 3 cells so that they are distinct.
- :func:`distance` / :func:`distances` take each circular axis's difference the
  short way round, min(|d|, n - |d|): the metric (and the heuristic) on the torus.
- :func:`segment_step` heads the short way round (half-way round: toward higher
  indices), and wraps its result; :func:`difference` is b - a the short way round.
- :func:`move_cost`, :func:`path_length` and :func:`box_cells` need nothing: they
  read which axes differ, which is the same on either side of the seam.

A planner adopts circular axes by reading ``per = problem.periods`` once and
passing it to every call of :func:`neighbours`, :func:`neighbour_steps`,
:func:`distance`, :func:`distances`, :func:`segment_step`, :func:`segment_cells`
and :func:`difference` (a cell's offset to a neighbour, e.g. for a direction
table). The neighbour relation stays symmetric, so predecessors are neighbours
(incremental searches such as D* Lite need nothing else). :class:`hdplan.Sensor`
gets the same flags from :func:`hdplan.plan` and wraps any cell it is asked about.
"""

from __future__ import annotations

import itertools
import math
import operator
from collections.abc import Iterator, Sequence
from functools import cache

import numpy as np
import numpy.typing as npt

# A cell of the grid: one index per axis (the one definition; others import it).
Cell = tuple[int, ...]

# Per axis: the number of cells of a circular axis, 0 for a line; () for none circular.
Periods = tuple[int, ...]

# Two path lengths closer than this are equal (sums of 1, sqrt(2), sqrt(3)).
LENGTH_TOL = 1e-6

# A new route length improves on a node's old one only by more than this, so that
# round-off between two equally long routes never re-opens the node.
IMPROVEMENT_TOL = LENGTH_TOL * 1e-3


@cache
def neighbour_offsets(m: int) -> tuple[Cell, ...]:
    """The 3^m - 1 index offsets of a cell's neighbours, in lexicographic order.

    Args:
      m: Number of dimensions (>= 1).
    """
    return tuple(o for o in itertools.product((-1, 0, 1), repeat=m) if any(o))


@cache
def neighbour_offsets_array(m: int) -> npt.NDArray[np.intp]:
    """(3^m - 1, m) int: :func:`neighbour_offsets` as an array."""
    return np.array(neighbour_offsets(m), dtype=np.intp)


@cache
def offset_costs(m: int) -> npt.NDArray[np.float64]:
    """(3^m - 1,) float: the Euclidean length of each neighbour offset (1, sqrt 2, ...)."""
    return np.sqrt(np.abs(neighbour_offsets_array(m)).sum(axis=1).astype(np.float64))


_SQRT = tuple(math.sqrt(k) for k in range(0, 65))


def make_periods(shape: Sequence[int], periodic: Sequence[bool]) -> Periods:
    """The ``periods`` argument of this module from a grid's shape and circular axes.

    Args:
      shape: Cells per axis.
      periodic: One bool per axis (True: circular), or empty for none.

    Returns:
      () when no axis is circular, else per axis n (circular) or 0 (a line).

    Raises:
      InvalidProblem: periodic has the wrong length, or a circular axis has fewer
        than 3 cells (its two neighbours would be the same cell).
    """
    from hdplan.errors import InvalidProblem

    flags = tuple(bool(p) for p in periodic)
    if not any(flags):
        return ()
    if len(flags) != len(shape):
        raise InvalidProblem(
            f"periodic has {len(flags)} entries but the map has {len(shape)} axes "
            f"(shape {tuple(shape)}); give one bool per axis"
        )
    small = [i for i, (f, n) in enumerate(zip(flags, shape, strict=True)) if f and n < 3]
    if small:
        raise InvalidProblem(
            f"circular axes need at least 3 cells; axis {small[0]} has {shape[small[0]]}"
        )
    return tuple(int(n) if f else 0 for f, n in zip(flags, shape, strict=True))


def wrap(c: Sequence[int], periods: Periods) -> Cell:
    """A cell with each circular axis's index brought into [0, n); c itself if none."""
    if not periods:
        return tuple(c)
    return tuple(x % p if p else x for x, p in zip(c, periods, strict=True))


def neighbours(c: Cell, periods: Periods = ()) -> list[Cell]:
    """The 3^m - 1 neighbour cells of c (some may lie outside the grid on its lines).

    On circular axes the neighbours are wrapped (across the seam).
    """
    out = [tuple(map(operator.add, c, off)) for off in neighbour_offsets(len(c))]
    if periods:
        return [wrap(n, periods) for n in out]
    return out


def neighbour_steps(c: Cell, periods: Periods = ()) -> list[tuple[Cell, float]]:
    """The 3^m - 1 neighbours of c (as :func:`neighbours`) with the cost of the move to each."""
    return list(zip(neighbours(c, periods), _offset_costs(len(c)), strict=True))


@cache
def _offset_costs(m: int) -> tuple[float, ...]:
    return tuple(offset_costs(m).tolist())


def move_cost(a: Cell, b: Cell) -> float:
    """Cost of a move between neighbouring cells: sqrt(number of axes that change)."""
    return _SQRT[sum(1 for x, y in zip(a, b, strict=True) if x != y)]


def distance(a: Sequence[int], b: Sequence[int], periods: Periods = ()) -> float:
    """The piecewise L2 metric: the length of a shortest path from a to b on the empty grid.

    With |a - b| sorted so that d1 >= d2 >= ... >= dm and d(m+1) = 0,
    d = sum_k sqrt(k) * (dk - d(k+1)). On a circular axis of n cells the
    difference is taken the short way round, min(|d|, n - |d|).
    """
    if periods:
        return _sorted_metric(
            sorted(
                (_circ(abs(x - y), p) for x, y, p in zip(a, b, periods, strict=True)),
                reverse=True,
            )
        )
    if len(a) == 2:  # the common cases, without sorting
        dx, dy = abs(a[0] - b[0]), abs(a[1] - b[1])
        lo, hi = (dx, dy) if dx < dy else (dy, dx)
        return (hi - lo) + _SQRT[2] * lo
    return _sorted_metric(sorted((abs(x - y) for x, y in zip(a, b, strict=True)), reverse=True))


def _circ(d: int, p: int) -> int:
    """|difference| d on an axis of period p (0: a line), the short way round."""
    return min(d, p - d) if p else d


def _sorted_metric(ds: list[int]) -> float:
    total = 0.0
    for k in range(len(ds)):
        nxt = ds[k + 1] if k + 1 < len(ds) else 0
        total += _SQRT[k + 1] * (ds[k] - nxt)
    return total


def distances(
    cells: npt.ArrayLike, goal: Sequence[int], periods: Periods = ()
) -> npt.NDArray[np.float64]:
    """Vectorised :func:`distance` from many cells to one goal.

    Args:
      cells: (n, m) int.
      goal: (m,) int.
      periods: As for :func:`distance`.

    Returns:
      (n,) float.
    """
    arr = np.asarray(cells, dtype=np.int64)
    ad = np.abs(arr - np.asarray(goal, dtype=np.int64))
    if periods:
        per = np.asarray(periods, dtype=np.int64)
        ad = np.where(per > 0, np.minimum(ad, per - ad), ad)
    d = np.sort(ad, axis=1)[:, ::-1]
    m = d.shape[1]
    nxt = np.concatenate([d[:, 1:], np.zeros((d.shape[0], 1), dtype=d.dtype)], axis=1)
    return ((d - nxt) * np.sqrt(np.arange(1, m + 1, dtype=np.float64))).sum(axis=1)


def path_length(cells: Sequence[Cell]) -> float:
    """Sum of move costs along a sequence of neighbouring cells."""
    return math.fsum(move_cost(a, b) for a, b in itertools.pairwise(cells))


def segment_step(p: Cell, g: Cell, periods: Periods = ()) -> Cell:
    """The next cell of the digital segment from p toward g (p itself when p == g).

    p + round(delta / max|delta|) per axis, delta = g - p. The step lowers
    distance(., g) by exactly its own cost. On a circular axis delta is the short
    way round (+n/2 when both ways are as long), and the step is wrapped.
    """
    if periods:
        delta = [_signed_circ(y - x, n) for x, y, n in zip(p, g, periods, strict=True)]
    else:
        delta = [y - x for x, y in zip(p, g, strict=True)]
    big = max(abs(d) for d in delta)
    if big == 0:
        return p
    # Round half away from zero so that the step is symmetric in the axes' signs.
    step = tuple(x + _round_half_away(d / big) for x, d in zip(p, delta, strict=True))
    return wrap(step, periods) if periods else step


def difference(a: Sequence[int], b: Sequence[int], periods: Periods = ()) -> Cell:
    """b - a per axis; on a circular axis the short way round, in (-n/2, n/2]."""
    if not periods:
        return tuple(y - x for x, y in zip(a, b, strict=True))
    return tuple(_signed_circ(y - x, n) for x, y, n in zip(a, b, periods, strict=True))


def _signed_circ(d: int, n: int) -> int:
    """A difference d on an axis of period n (0: a line) as the short way round, in (-n/2, n/2]."""
    if not n:
        return d
    r = d % n
    return r - n if r > n // 2 else r


def _round_half_away(x: float) -> int:
    return math.floor(abs(x) + 0.5) * (1 if x >= 0 else -1)


def segment_cells(p: Cell, g: Cell, k: int, periods: Periods = ()) -> list[Cell]:
    """The next k cells of the digital segment from p toward g (fewer if g comes first)."""
    out: list[Cell] = []
    c = p
    for _ in range(k):
        if c == g:
            break
        c = segment_step(c, g, periods)
        out.append(c)
    return out


def in_grid(c: Sequence[int], shape: Sequence[int]) -> bool:
    """Whether cell c lies inside a grid of the given shape."""
    return all(0 <= x < n for x, n in zip(c, shape, strict=True))


def box_cells(a: Cell, b: Cell) -> Iterator[Cell]:
    """Cells of the axis-aligned box spanned by neighbours a and b, other than a and b.

    Across the seam of a circular axis too: each box cell takes a's or b's index
    on each axis, and those are wrapped when a and b are.
    """
    axes = [i for i, (x, y) in enumerate(zip(a, b, strict=True)) if x != y]
    for choice in itertools.product((0, 1), repeat=len(axes)):
        if 0 < sum(choice) < len(axes):
            c = list(a)
            for i, bit in zip(axes, choice, strict=True):
                if bit:
                    c[i] = b[i]
            yield tuple(c)


# The largest stride of a grid: cells are addressed by 64-bit integers, and the
# cells of one slice across the first axis (the stride of that axis) must count below
# this (hdplan.sensing).
MAX_GRID_STRIDE = 1 << 62


def check_grid_size(shape: Sequence[int], hint: str = "") -> None:
    """Raise for a grid too large to address: more than :data:`MAX_GRID_STRIDE` cells
    in a slice across its first axis (a 30-joint arm at l = 7: 128^29 cells).

    Args:
      shape: The grid's shape.
      hint: How to make it smaller, for the message.
    """
    from hdplan.errors import InvalidProblem

    stride = math.prod(int(n) for n in shape[1:])
    if stride > MAX_GRID_STRIDE:
        cells = stride * int(shape[0])
        sizes = sorted(set(int(n) for n in shape))
        size = f"{sizes[0]}^{len(shape)}" if len(sizes) == 1 else "x".join(map(str, shape))
        raise InvalidProblem(
            f"the grid {size} has 2^{math.log2(cells):.0f} cells, too many to address "
            f"with 64-bit integers{'; ' + hint if hint else ''}"
        )


def validate_cell(cell: Sequence[int], shape: Sequence[int], what: str) -> Cell:
    """Return cell as a tuple of ints, or raise if it has the wrong length or lies outside."""
    from hdplan.errors import InvalidProblem

    try:
        c = tuple(operator.index(x) for x in cell)
    except TypeError:
        raise InvalidProblem(f"{what} must be a sequence of integers, got {cell!r}") from None
    if len(c) != len(shape):
        raise InvalidProblem(
            f"{what} {c} has {len(c)} coordinates but the map has {len(shape)} dimensions "
            f"(shape {tuple(shape)})"
        )
    if not in_grid(c, shape):
        raise InvalidProblem(
            f"{what} {c} lies outside the grid of shape {tuple(shape)}; "
            f"each index must satisfy 0 <= index < size"
        )
    return c


def metric_lengths(offsets: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """The piecewise L2 metric of real-valued offsets [cells]: :func:`distance` off the grid.

    A straight joint-space motion of (d1, ..., dm) cells (not rounded) measures
    sum_k sqrt(k) * (dk - d(k+1)) over |d| sorted decreasing, the same rule as
    :func:`distance`, so that a continuous path's length compares with P.

    Args:
      offsets: (n, m) float, one motion per row [cells].

    Returns:
      (n,) float [cells].
    """
    d = np.sort(np.abs(np.asarray(offsets, dtype=np.float64)), axis=1)[:, ::-1]
    m = d.shape[1]
    nxt = np.concatenate([d[:, 1:], np.zeros((d.shape[0], 1))], axis=1)
    return np.asarray(((d - nxt) * np.sqrt(np.arange(1, m + 1))).sum(axis=1), dtype=np.float64)
