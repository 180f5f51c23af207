"""Geometry of the digital map: neighbourhoods, move costs, the piecewise L2 metric,
the digital segment toward a goal, and the two movement rules.

Cells are tuples of ints, one per axis. Everything here works for any dimension
m >= 2 and any number of cells per axis.
"""

from __future__ import annotations

import itertools
import math
import operator
from collections.abc import Iterator, Sequence
from functools import cache

import numpy as np
import numpy.typing as npt

Cell = tuple[int, ...]

# Two path lengths closer than this are equal (sums of 1, sqrt(2), sqrt(3)).
LENGTH_TOL = 1e-6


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


def move_cost(a: Cell, b: Cell) -> float:
    """Cost of a move between neighbouring cells: sqrt(number of axes that change)."""
    return _SQRT[sum(1 for x, y in zip(a, b, strict=True) if x != y)]


def distance(a: Sequence[int], b: Sequence[int]) -> float:
    """The piecewise L2 metric: the length of a shortest path from a to b on the empty grid.

    With |a - b| sorted so that d1 >= d2 >= ... >= dm and d(m+1) = 0,
    d = sum_k sqrt(k) * (dk - d(k+1)).
    """
    if len(a) == 2:  # the common cases, without sorting
        dx, dy = abs(a[0] - b[0]), abs(a[1] - b[1])
        lo, hi = (dx, dy) if dx < dy else (dy, dx)
        return (hi - lo) + _SQRT[2] * lo
    ds = sorted((abs(x - y) for x, y in zip(a, b, strict=True)), reverse=True)
    total = 0.0
    for k in range(len(ds)):
        nxt = ds[k + 1] if k + 1 < len(ds) else 0
        total += _SQRT[k + 1] * (ds[k] - nxt)
    return total


def distances(cells: npt.ArrayLike, goal: Sequence[int]) -> npt.NDArray[np.float64]:
    """Vectorised :func:`distance` from many cells to one goal.

    Args:
      cells: (n, m) int.
      goal: (m,) int.

    Returns:
      (n,) float.
    """
    arr = np.asarray(cells, dtype=np.int64)
    d = np.sort(np.abs(arr - np.asarray(goal, dtype=np.int64)), axis=1)[:, ::-1]
    m = d.shape[1]
    nxt = np.concatenate([d[:, 1:], np.zeros((d.shape[0], 1), dtype=d.dtype)], axis=1)
    return ((d - nxt) * np.sqrt(np.arange(1, m + 1, dtype=np.float64))).sum(axis=1)


def path_length(cells: Sequence[Cell]) -> float:
    """Sum of move costs along a sequence of neighbouring cells."""
    return math.fsum(move_cost(a, b) for a, b in itertools.pairwise(cells))


def segment_step(p: Cell, g: Cell) -> Cell:
    """The next cell of the digital segment from p toward g (p itself when p == g).

    p + round(delta / max|delta|) per axis, delta = g - p. The step lowers
    distance(., g) by exactly its own cost.
    """
    delta = [y - x for x, y in zip(p, g, strict=True)]
    big = max(abs(d) for d in delta)
    if big == 0:
        return p
    # Round half away from zero so that the step is symmetric in the axes' signs.
    return tuple(x + _round_half_away(d / big) for x, d in zip(p, delta, strict=True))


def _round_half_away(x: float) -> int:
    return math.floor(abs(x) + 0.5) * (1 if x >= 0 else -1)


def segment_cells(p: Cell, g: Cell, k: int) -> list[Cell]:
    """The next k cells of the digital segment from p toward g (fewer if g comes first)."""
    out: list[Cell] = []
    c = p
    for _ in range(k):
        if c == g:
            break
        c = segment_step(c, g)
        out.append(c)
    return out


def in_grid(c: Sequence[int], shape: Sequence[int]) -> bool:
    """Whether cell c lies inside a grid of the given shape."""
    return all(0 <= x < n for x, n in zip(c, shape, strict=True))


def box_cells(a: Cell, b: Cell) -> Iterator[Cell]:
    """Cells of the axis-aligned box spanned by neighbours a and b, other than a and b."""
    axes = [i for i, (x, y) in enumerate(zip(a, b, strict=True)) if x != y]
    for choice in itertools.product((0, 1), repeat=len(axes)):
        if 0 < sum(choice) < len(axes):
            c = list(a)
            for i, bit in zip(axes, choice, strict=True):
                if bit:
                    c[i] = b[i]
            yield tuple(c)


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
